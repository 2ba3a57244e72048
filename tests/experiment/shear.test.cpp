// Simple shear of a small sample (box 0.5, about 10 fibres, elements of 0.05): compressed to 30 %,
// then the top face moved along x by 0.2 of the height. The faces' normal and shear loads
// balance, the periodic ties hold, the held ends follow the faces, and the energy balance
// closes.
#include <tangle/experiment/shear.hpp>

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <support/meshed_sample.hpp>

namespace TANGLE_TEST_UNIT {

namespace {

using namespace tangle;
namespace ex = tangle::experiment;

ex::CompressionSettings shear_sample() {
    ex::CompressionSettings s;
    s.sample.box = Vec3<double>::Constant(0.5);
    s.sample.seed = 2;
    s.element_length = 0.05;
    s.compression = 0.3;
    s.shear = 0.2;
    s.initial_step = 0.01;
    s.max_step = 0.01;
    s.output_every = 0;
    s.checkpoint_every = 0;
    return s;
}

} // namespace

TEST_SUITE("experiment") {
    TEST_CASE("Shear of a small sample compressed to 30 %: normal and shear loads balance "
              "between the faces, periodic ties hold, the energy balance closes") {
        const auto s = shear_sample();
        const auto r = ex::run_shear(s);
        INFO(r.message);
        REQUIRE(r.completed);
        const auto& last = r.rows.back();
        CHECK(last.compression == doctest::Approx(0.3).epsilon(1e-12));
        CHECK(last.shear == doctest::Approx(0.2).epsilon(1e-12));
        double peak_shear = 0;
        double peak_load = 0;
        double top = 0;
        for (const auto& row : r.rows) {
            peak_shear = std::max(peak_shear, std::abs(row.shear_load));
            peak_load = std::max(peak_load, std::abs(row.load));
            top = std::max(top, row.external_work);
        }
        REQUIRE(peak_shear > 0);
        bool sheared = false;
        double compressed_shear = 0;
        double so_far = 0;
        for (const auto& row : r.rows) {
            CAPTURE(row.increment);
            // The two faces carry the same loads, within 1 % of the largest.
            CHECK(std::abs(row.load - row.load_bottom) <= 0.01 * peak_load);
            CHECK(std::abs(row.shear_load - row.shear_load_bottom) <= 0.01 * peak_shear);
            // The energy balance within 1 % of the largest work done so far, and 0.1 % of the
            // largest work while almost none is done (the work across the kink of the load
            // where the first contact takes it, trapezoidal over the increment).
            so_far = std::max(so_far, row.external_work);
            CHECK(std::abs(row.energy_balance) <= std::max(0.01 * so_far, 1e-3 * top));
            if (row.shear > 0) {
                sheared = true;
                CHECK(row.compression == doctest::Approx(0.3).epsilon(1e-12));
            } else {
                // Compressed, the random sample already pushes the faces sideways (the held
                // ends resist it): far less than the shear will.
                compressed_shear = std::max(compressed_shear, std::abs(row.shear_load));
            }
        }
        CHECK(sheared);
        // Sheared along +x, the sample resists along +x, twice as much as compressed or more.
        CHECK(last.shear_load > 2 * compressed_shear);
        MESSAGE(
            r.rows.size(), " increments; at shear 0.2: shear load ", last.shear_load, " (bottom ",
            last.shear_load_bottom, "), normal load ", last.load, "; external work ",
            last.external_work, ", friction dissipation ", last.friction_dissipation, ", balance ",
            last.energy_balance);

        // The configuration: ties across the periodic faces to 1e-10, ends on the faces where
        // the faces hold them.
        const ex::Shear sc(s.sample.box, s.compression, s.shear);
        const test::MeshedSample meshed(s, sc);
        const auto& smp = meshed.smp;
        const auto& fibres = meshed.fibres;
        const Vector& ref = meshed.ref;
        const Vector& q = r.configuration;
        REQUIRE(q.size() == ref.size());
        const double h = s.sample.box.z() * (1 - s.compression);
        const double u = sc.displacement(1.0);
        CHECK(u == doctest::Approx(0.2 * h).epsilon(1e-12));
        int through_z = 0;
        for (const auto& link : smp.links) {
            const int lastn = fibres.fibre(link.previous).nodes() - 1;
            for (int c = 0; c < 9; ++c) {
                if (link.face.axis == 2 && c == 2) {
                    continue; // held by the faces
                }
                const Index m = fibres.dof(link.previous, lastn, c);
                const Index sl = fibres.dof(link.next, 0, c);
                // Through the faces z = 0 and h, the continuation of the line is shifted along
                // x by the shear's displacement (Lees and Edwards).
                const double shift =
                    link.face.axis == 2 && c == 0 ? (link.face.side == 1 ? -u : u) : 0.0;
                CHECK(std::abs((q[sl] - q[m]) - (ref[sl] - ref[m]) - shift) <= 1e-10);
            }
            through_z += link.face.axis == 2 ? 1 : 0;
        }
        CHECK(through_z > 0);
        for (std::size_t f = 0; f < smp.fibres.size(); ++f) {
            const int lastn = fibres.fibre(f).nodes() - 1;
            for (const auto& [face, node] :
                 {std::pair{smp.fibres[f].start_face, 0},
                  std::pair{smp.fibres[f].end_face, lastn}}) {
                if (face.axis != 2) {
                    continue;
                }
                const Index x = fibres.dof(f, node, 0);
                const Index z = fibres.dof(f, node, 2);
                const double dz = face.side == 0 ? 0.0 : h - s.sample.box.z();
                CHECK(q[z] - ref[z] == doctest::Approx(dz).scale(1.0).epsilon(1e-12));
                CHECK(
                    q[x] - ref[x]
                    == doctest::Approx(face.side == 0 ? 0.0 : u).scale(1.0).epsilon(1e-12));
            }
        }
    }

    TEST_CASE("Shear: bad input is refused before any work, naming the value") {
        auto s = shear_sample();
        s.cycles = 2;
        CHECK_THROWS_WITH_AS(
            ex::run_shear(s), doctest::Contains("compression: shear"), InvalidArgument);
        CHECK_THROWS_WITH_AS(
            ex::Shear(Vec3<double>::Constant(1.0), 0.3, -0.1),
            doctest::Contains("Shear: shear = -0.1"), InvalidArgument);
        CHECK_THROWS_WITH_AS(
            ex::Shear(Vec3<double>::Constant(1.0), 1.0, 0.1),
            doctest::Contains("compression before the shear = 1"), InvalidArgument);
    }
}

} // namespace TANGLE_TEST_UNIT
