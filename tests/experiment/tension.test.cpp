// In-plane tension of a small sample (box 0.5, about 10 fibres, elements of 0.05): the cell
// stretched along x by 20 %. The tensions on the faces x = L and x = 0 balance, the periodic
// ties hold, the ends on the face x = L follow it, and the energy balance closes.
#include <tangle/experiment/tension.hpp>

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <support/meshed_sample.hpp>

namespace TANGLE_TEST_UNIT {

using namespace tangle;
namespace ex = tangle::experiment;

TEST_SUITE("experiment") {
    TEST_CASE("Tension of a small sample to a stretch of 20 %: the two faces x = 0, L carry the "
              "same tension, periodic ties hold, the energy balance closes") {
        ex::CompressionSettings s;
        s.sample.box = Vec3<double>::Constant(0.5);
        s.sample.seed = 2;
        s.element_length = 0.05;
        s.initial_step = 0.01;
        s.max_step = 0.01;
        s.output_every = 0;
        s.checkpoint_every = 0;
        const double stretch = 0.2;
        const auto r = ex::run_tension(stretch, s);
        INFO(r.message);
        REQUIRE(r.completed);
        const auto& last = r.rows.back();
        CHECK(last.stretch == doctest::Approx(stretch).epsilon(1e-12));
        CHECK(
            last.volume_fraction
            == doctest::Approx(r.initial_volume_fraction / (1 + stretch)).epsilon(1e-12));
        double peak = 0;
        double top = 0;
        for (const auto& row : r.rows) {
            peak = std::max(peak, std::abs(row.load));
            top = std::max(top, row.external_work);
        }
        REQUIRE(peak > 0);
        double so_far = 0;
        for (const auto& row : r.rows) {
            CAPTURE(row.increment);
            CHECK(std::abs(row.load - row.load_bottom) <= 0.01 * peak);
            so_far = std::max(so_far, row.external_work);
            CHECK(std::abs(row.energy_balance) <= std::max(0.01 * so_far, 1e-3 * top));
            CHECK(row.compression == 0.0);
        }
        // Stretched, the sample pulls back: the tension is positive and has grown.
        CHECK(last.load > 0);
        CHECK(last.load >= 0.5 * peak);
        MESSAGE(
            r.rows.size(), " increments; at a stretch of 0.2: tension ", last.load, " (face x = 0 ",
            last.load_bottom, "), ", last.active_elements,
            " loaded contact elements; external work ", last.external_work, ", strain energy ",
            last.elastic_energy, ", friction dissipation ", last.friction_dissipation, ", balance ",
            last.energy_balance);

        const test::MeshedSample meshed(s, ex::Tension(s.sample.box, stretch));
        const auto& smp = meshed.smp;
        const auto& fibres = meshed.fibres;
        const Vector& ref = meshed.ref;
        const Vector& q = r.configuration;
        REQUIRE(q.size() == ref.size());
        for (const auto& link : smp.links) {
            const int lastn = fibres.fibre(link.previous).nodes() - 1;
            for (int c = 0; c < 9; ++c) {
                if (c == link.face.axis) {
                    continue;
                }
                const Index m = fibres.dof(link.previous, lastn, c);
                const Index sl = fibres.dof(link.next, 0, c);
                CHECK(std::abs((q[sl] - q[m]) - (ref[sl] - ref[m])) <= 1e-10);
            }
            if (link.face.axis == 0) {
                // The crossing points on the faces x = 0 and x = L: on their faces.
                const Index m = fibres.dof(link.previous, lastn, 0);
                const Index sl = fibres.dof(link.next, 0, 0);
                const double l = s.sample.box.x() * (1 + stretch);
                CHECK(q[link.face.side == 1 ? m : sl] == doctest::Approx(l).epsilon(1e-12));
                CHECK(std::abs(q[link.face.side == 1 ? sl : m]) <= 1e-12);
            }
        }
    }

    TEST_CASE("Tension: bad input is refused, naming the value") {
        CHECK_THROWS_WITH_AS(
            ex::Tension(Vec3<double>::Constant(1.0), 0.0),
            doctest::Contains("Tension: stretch = 0"), InvalidArgument);
    }
}

} // namespace TANGLE_TEST_UNIT
