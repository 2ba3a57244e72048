// The compression of a small sample (box 0.5, about 10 fibres, elements of 0.05) between four
// rigid lateral walls in place of the periodic conditions: the fibres and the walls in
// equilibrium (the walls' friction carrying the difference of the top and bottom loads, the
// x and y walls balancing up to the other planes' friction), the ends on the walls staying on
// them, no periodic tie left, the fibres inside the box, and the energy balance closed but for
// what snaps release.
#include <tangle/experiment/compression.hpp>
#include <tangle/experiment/tension.hpp>

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <support/meshed_sample.hpp>
#include <support/sliced_run.hpp>
#include <vector>

namespace TANGLE_TEST_UNIT {

namespace {

using namespace tangle;
namespace ex = tangle::experiment;

/// The compression between walls, keeping at every increment the forces of the fibres on each
/// plane (bottom, top, x = 0, x = L, y = 0, y = L) that the rows do not hold.
struct LoggedWalls {
    ex::Compression c;
    std::shared_ptr<std::vector<std::vector<Vec3<double>>>> plane_forces =
        std::make_shared<std::vector<std::vector<Vec3<double>>>>();

    static constexpr std::string_view name() noexcept { return "compression"; }
    double target() const noexcept { return c.target(); }
    sample::RandomSample loaded_sample(const sample::RandomSample& smp) const {
        return c.loaded_sample(smp);
    }
    geometry::PeriodicCell cell(double lambda) const { return c.cell(lambda); }
    std::vector<contact::RigidPlane> planes() const { return c.planes(); }
    template<class Element>
    void prescribe(
        assembly::DofMap& dofs,
        const assembly::ElasticFibres<Element>& fibres,
        const Vector& reference,
        const sample::RandomSample& smp) {
        c.prescribe(dofs, fibres, reference, smp);
    }
    void affine(const Vector& qn, double ln, double l, Vector& qref) const {
        c.affine(qn, ln, l, qref);
    }
    void measure(const ex::LoadProbe& p, ex::IncrementRow& row) const {
        c.measure(p, row);
        plane_forces->push_back(p.plane_forces);
    }
    std::vector<bc::Hold> friction_holds() const { return c.friction_holds(); }
};

} // namespace

TEST_SUITE("experiment") {
    TEST_CASE("Compression between rigid lateral walls to 70 %: the walls' friction carries the "
              "difference of the top and bottom loads, opposite walls balance, the ends stay on "
              "the walls, no periodic tie, energy is lost only in snaps") {
        ex::CompressionSettings s;
        s.sample.box = Vec3<double>::Constant(0.5);
        s.sample.seed = 2;
        s.element_length = 0.05;
        s.compression = 0.7;
        s.initial_step = 0.01;
        s.max_step = 0.005;
        s.output_every = 0;
        s.checkpoint_every = 0;
        s.lateral_walls = true;
        const LoggedWalls lc{ex::Compression(s.sample.box, s.compression, ex::Lateral::walls)};
        REQUIRE(lc.c.planes().size() == 6);
        CHECK(!lc.c.cell(0.5).periodic(0));
        CHECK(!lc.c.cell(0.5).periodic(1));
        const auto r = ex::run_with_durville_laws<
            beam::QuadraticBeam, solver::SymmetricPatternLu, search::CellSweep>(
            lc, s, nullptr, false, {});
        INFO(r.message);
        REQUIRE(r.completed);
        const auto& forces = *lc.plane_forces;
        REQUIRE(forces.size() == r.rows.size());

        double peak = 0;
        double peak_wall = 0;
        double work = 0;
        for (const auto& row : r.rows) {
            peak = std::max(peak, std::abs(row.load));
            peak_wall = std::max(
                {peak_wall, std::abs(row.wall_x0), std::abs(row.wall_x1), std::abs(row.wall_y0),
                 std::abs(row.wall_y1)});
            work = std::max(work, row.external_work);
        }
        REQUIRE(peak > 0);
        REQUIRE(peak_wall > 0);
        double wall_friction = 0;
        double stored_before = 0;
        double lost = 0; // the stored energy released so far
        for (std::size_t k = 0; k < r.rows.size(); ++k) {
            const auto& row = r.rows[k];
            const auto& f = forces[k];
            CAPTURE(row.increment);
            REQUIRE(f.size() == 6);
            // The fibres' equilibrium along z: top load = bottom load + what the walls' friction
            // holds (the force of the fibres on the walls, downwards: their contact and the
            // friction of the ends held on them), to the Newton tolerance (2e-5 of the peak).
            const double walls_z = f[2].z() + f[3].z() + f[4].z() + f[5].z();
            CHECK(std::abs(row.load - row.load_bottom + walls_z) <= 1e-3 * peak);
            wall_friction = std::max(wall_friction, std::abs(walls_z));
            // Along x and y: the two walls balance up to the friction of the other planes.
            const double other_x = f[0].x() + f[1].x() + f[4].x() + f[5].x();
            const double other_y = f[0].y() + f[1].y() + f[2].y() + f[3].y();
            CHECK(std::abs(row.wall_x0 - row.wall_x1 - other_x) <= 1e-3 * peak_wall);
            CHECK(std::abs(row.wall_y0 - row.wall_y1 - other_y) <= 1e-3 * peak_wall);
            // The energy balance over the path: within 1 % of the work, besides what snaps lose
            // (a fibre slipping off a crossing, a wall or a face releases stored energy, which
            // the quasi-static path does not keep). In the build of the tests, the snap at
            // 68.9 % releases 4.7e-9, 4.2 % of the work, and the balance ends at 4.2 %.
            const double stored = row.elastic_energy + row.contact_energy;
            lost += std::max(0.0, stored_before - stored);
            stored_before = stored;
            CHECK(row.energy_balance >= -0.01 * work);
            CHECK(row.energy_balance <= 0.01 * work + lost);
            // Every overlap beyond twice the penetration target has a loaded element beside it:
            // between walls each fibre is a line of its own, and pieces that meet are in contact
            // even where the periodic line would join them.
            CHECK(row.closest_missed >= 1 - s.penetration_target);
        }
        const auto& last = r.rows.back();
        // Compressed, the sample pushes on the walls, and the walls' friction holds some of the
        // load.
        CHECK(last.wall_x0 + last.wall_x1 + last.wall_y0 + last.wall_y1 > 0);
        CHECK(wall_friction > 0);
        MESSAGE(
            r.rows.size(), " increments; at 70 %: top load ", last.load, ", bottom ",
            last.load_bottom, ", walls x ", last.wall_x0, " / ", last.wall_x1, ", y ", last.wall_y0,
            " / ", last.wall_y1, "; balance ", last.energy_balance, " of work ",
            last.external_work);

        // The ends on the walls stay on them, the links' two ends move apart (no tie), and
        // every node's centre stays inside the box up to the penetration target.
        const test::MeshedSample meshed(s, lc);
        const auto& smp = meshed.smp;
        const auto& fibres = meshed.fibres;
        const Vector& ref = meshed.ref;
        const Vector& q = r.configuration;
        REQUIRE(q.size() == ref.size());
        ex::for_each_end(fibres, smp, [&](std::size_t f, int node, const sample::Face& face) {
            if (face.axis < 2) {
                const Index i = fibres.dof(f, node, face.axis);
                CHECK(q[i] == ref[i]);
            }
        });
        const double untied = meshed.largest_tie_gap(q, 3);
        CHECK(untied > 1e-3 * s.sample.radius);
        const double tol = s.penetration_target * s.sample.radius;
        for (Index i = 0; i < q.size(); i += 9) {
            CHECK(q[i] >= -tol);
            CHECK(q[i] <= s.sample.box.x() + tol);
            CHECK(q[i + 1] >= -tol);
            CHECK(q[i + 1] <= s.sample.box.y() + tol);
        }
    }

    TEST_CASE("Between walls, resumed from every checkpoint, the curve is the uninterrupted "
              "run's bit for bit: the held ends' friction history is in the checkpoint") {
        auto settings = [](const std::string& folder) {
            ex::CompressionSettings s;
            s.sample.box = Vec3<double>::Constant(0.5);
            s.sample.seed = 2;
            s.element_length = 0.05;
            s.compression = 0.4;
            s.initial_step = 0.05;
            s.max_step = 0.1;
            s.output_every = 0;
            s.checkpoint_every = 1;
            s.lateral_walls = true;
            s.output = std::filesystem::path(TANGLE_TEST_OUTPUT_DIR) / folder;
            std::filesystem::remove_all(s.output);
            return s;
        };
        const auto whole = settings("walls-exact-whole");
        const auto a = ex::run_compression(whole);
        REQUIRE(a.completed);
        test::check_sliced_run(settings("walls-exact-sliced"), whole, a);
    }

    TEST_CASE("Between walls the corner cuts shorter than a fibre diameter are left out of the "
              "sample, with periodic conditions every fibre is kept") {
        ex::CompressionSettings s; // the paper's sample of seed 4: cuts of 0.43 r and 0.59 r
        s.sample.seed = 4;
        const sample::RandomSample gen = sample::generate_sample(s.sample);
        const auto periodic = ex::Compression(s.sample.box, 0.9).loaded_sample(gen);
        const auto walls =
            ex::Compression(s.sample.box, 0.9, ex::Lateral::walls).loaded_sample(gen);
        CHECK(periodic.size() == gen.size());
        CHECK(periodic.links.size() == gen.links.size());
        CHECK(walls.size() + 2 == gen.size());
        for (const auto& f : walls.fibres) {
            CHECK(f.length() >= 2 * s.sample.radius);
        }
        CHECK(walls.volume_fraction < gen.volume_fraction);
        CHECK(walls.volume_fraction > 0.999 * gen.volume_fraction);
    }

    TEST_CASE("The chains of the self-exclusion follow the ties: with periodic conditions the "
              "line is one chain through its junctions, between walls each fibre is its own") {
        sample::SampleParameters p;
        p.box = Vec3<double>::Constant(0.5);
        p.seed = 2;
        const sample::RandomSample smp = sample::generate_sample(p);
        REQUIRE(smp.links.size() >= 3);
        const assembly::ElasticFibres<beam::QuadraticBeam> fibres(
            sample::mesh_sample<beam::QuadraticBeam>(
                smp, 0.05, beam::TwoLawKirchhoff<double>(1.0, 0.3)));
        const Vector ref = fibres.reference();
        for (const auto lateral : {ex::Lateral::periodic, ex::Lateral::walls}) {
            CAPTURE(lateral == ex::Lateral::walls);
            ex::Compression c(p.box, 0.5, lateral);
            assembly::DofMap dofs(fibres.dofs());
            c.prescribe(dofs, fibres, ref, smp);
            const auto chains = sample::line_chains(smp, fibres, dofs);
            REQUIRE(chains.size() == smp.fibres.size());
            for (std::size_t f = 0; f < chains.size(); ++f) {
                CAPTURE(f);
                if (lateral == ex::Lateral::periodic) {
                    // Every fibre of the generated line is linked to the next.
                    CHECK(chains[f].first == 0);
                    CHECK(chains[f].second == smp.fibres[f].line_offset);
                } else {
                    CHECK(chains[f].first == static_cast<int>(f));
                    CHECK(chains[f].second == 0.0);
                }
            }
        }
    }

    TEST_CASE("Rigid lateral walls: the shear and the tension, which need the periodic cell, are "
              "refused") {
        ex::CompressionSettings s;
        s.lateral_walls = true;
        s.shear = 0.1;
        CHECK_THROWS_WITH_AS(
            s.check(), doctest::Contains("compression: shear = 0.1"), InvalidArgument);
        s.shear = 0;
        CHECK_THROWS_WITH_AS(
            ex::run_tension(0.1, s), doctest::Contains("run_tension: rigid lateral walls"),
            InvalidArgument);
    }
}

} // namespace TANGLE_TEST_UNIT
