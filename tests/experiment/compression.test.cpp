// The compression driver on a small sample (box 0.5, about 10 fibres, elements of 0.05) to 30 %:
// face force balance, periodic ties, fibres inside the box, penetration within the target,
// reproducibility, checkpoint/resume giving the uninterrupted curve, bad input refused early.
#include <tangle/experiment/compression.hpp>

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <support/curves.hpp>
#include <support/meshed_sample.hpp>
#include <support/sliced_run.hpp>
#include <vector>

// The unity build puts several test files in one translation unit: each file's names stay in
// its own namespace.
namespace TANGLE_TEST_UNIT {

namespace {

using namespace tangle;
namespace ex = tangle::experiment;
using test::curve_without_time;

ex::CompressionSettings small_sample(const std::string& folder) {
    ex::CompressionSettings s;
    s.sample.box = Vec3<double>::Constant(0.5);
    s.sample.seed = 2;
    s.element_length = 0.05;
    s.compression = 0.3;
    s.initial_step = 0.01;
    s.max_step = 0.02;
    s.output_every = 0;
    s.checkpoint_every = 1;
    s.output = folder.empty() ? std::filesystem::path{}
                              : std::filesystem::path(TANGLE_TEST_OUTPUT_DIR) / folder;
    if (!folder.empty()) {
        std::filesystem::remove_all(s.output);
    }
    return s;
}

} // namespace

TEST_SUITE("experiment") {
    TEST_CASE("Compression of a small random sample to 30 %: face balance, periodic ties, fibres "
              "inside the box, penetration within the target, reproducible") {
        const auto s = small_sample("compression-a");
        const auto r = ex::run_compression(s);
        INFO(r.message);
        REQUIRE(r.completed);
        REQUIRE(r.rows.size() >= 5);
        MESSAGE(
            r.fibres, " fibres, ", r.nodes, " nodes, ", r.dofs, " DOFs, ", r.rows.size(),
            " increments, ", r.iterations, " Newton iterations, final load ", r.rows.back().load,
            ", contact elements ", r.rows.back().active_elements);
        CHECK(r.fibres >= 6);
        CHECK(r.rows.back().compression == doctest::Approx(0.3).epsilon(1e-12));
        // Volume fraction: fibre volume over the shrinking box.
        CHECK(
            r.rows.back().volume_fraction
            == doctest::Approx(r.initial_volume_fraction / 0.7).epsilon(1e-12));
        const double er2 = s.young * s.sample.radius * s.sample.radius;
        for (const auto& row : r.rows) {
            CAPTURE(row.increment);
            // The adaptive penalty keeps every zone within its target.
            CHECK(row.max_penetration <= s.penetration_target * (1 + 1e-9));
            // The recorded out-of-balance is the residual over the forces present (at least
            // E r^2 / 1000); the contact loop accepts states within loop_tolerance of it, the
            // stepper none beyond 1e-4.
            CHECK(row.force_scale >= 1e-3 * er2);
            CHECK(row.force_scale >= std::abs(row.load));
            CHECK(row.out_of_balance <= 1.01 * s.loop_tolerance);
            CHECK(row.out_of_balance <= 1e-4);
            // No viscous term by default.
            CHECK(row.viscous_force == 0.0);
        }
        CHECK(r.rows.back().viscous_work == 0.0);
        // The faces carry the load and balance each other (no other support in z) at every
        // increment whose load is well above the equilibrium tolerance.
        const auto& end = r.rows.back();
        CHECK(end.load > r.rows.front().load);
        const double resolved = std::max(1e-3 * end.load, 100 * s.loop_tolerance * 1e-3 * er2);
        int loaded = 0;
        for (const auto& row : r.rows) {
            CHECK(row.load >= -1e-12 * end.load);
            if (row.load > resolved) {
                CAPTURE(row.increment);
                ++loaded;
                CHECK(std::abs(row.load - row.load_bottom) <= 0.01 * row.load);
            }
        }
        CHECK(loaded >= 5);
        // With the opt-in viscous dashpot the faces balance with the net viscous force.
        {
            auto damped = s;
            damped.viscosity = 1e-8;
            damped.output.clear();
            const auto p = ex::run_compression(damped);
            REQUIRE(p.completed);
            double viscous = 0;
            for (const auto& row : p.rows) {
                if (row.load > resolved) {
                    CAPTURE(row.increment);
                    CHECK(
                        std::abs(row.load - row.load_bottom + row.viscous_force)
                        <= 0.01 * row.load);
                    viscous = std::max(viscous, std::abs(row.viscous_force) / row.load);
                }
            }
            CHECK(p.rows.back().viscous_work > 0);
            MESSAGE(
                "dashpot 1e-8 E: viscous work ", p.rows.back().viscous_work,
                " of an external work ", p.rows.back().external_work, ", net viscous force up to ",
                viscous, " of the load; final load ", p.rows.back().load, " against ", end.load,
                " without");
            CHECK(end.load == doctest::Approx(p.rows.back().load).epsilon(0.05));
        }

        // Periodic ties and face conditions on the final configuration.
        const test::MeshedSample meshed(s, ex::Compression(s.sample.box, s.compression));
        const auto& smp = meshed.smp;
        const auto& fibres = meshed.fibres;
        const Vector& ref = meshed.ref;
        const Vector& q = r.configuration;
        REQUIRE(q.size() == ref.size());
        const double worst_tie = meshed.largest_tie_gap(q, 9);
        CHECK(worst_tie <= 1e-10);
        const double height = s.sample.box.z() * (1 - s.compression);
        double lowest = 1e300;
        double highest = -1e300;
        for (std::size_t f = 0; f < fibres.fibres(); ++f) {
            for (int n = 0; n < fibres.fibre(f).nodes(); ++n) {
                lowest = std::min(lowest, q[fibres.dof(f, n, 2)]);
                highest = std::max(highest, q[fibres.dof(f, n, 2)]);
            }
        }
        MESSAGE(
            "centre lines between z = ", lowest, " and ", highest, " (box height ", height, ")");
        CHECK(lowest >= -1e-12);

        // A brute-force oracle, independent of the contact detection: no two fibres come closer
        // than the penetration target allows (centre lines sampled 8 times per element, every
        // periodic image in x and y), nor two parts of the line farther apart along it than
        // the detector's self-exclusion length (the fibres are pieces of one line joined
        // through the periodic faces). A missed contact lets one fibre pass into another.
        {
            const std::size_t nf = fibres.fibres();
            std::vector<long> next(nf, -1);
            std::vector<char> has_previous(nf, 0);
            for (const auto& link : smp.links) {
                next[link.previous] = static_cast<long>(link.next);
                has_previous[link.next] = 1;
            }
            std::vector<double> offset(nf, 0.0);
            double along = 0;
            for (std::size_t f = 0; f < nf; ++f) {
                if (has_previous[f] != 0) {
                    continue;
                }
                for (long g = static_cast<long>(f); g >= 0; g = next[static_cast<std::size_t>(g)]) {
                    const contact::CentrelineView<beam::QuadraticBeam> v(
                        fibres, static_cast<std::size_t>(g), q);
                    offset[static_cast<std::size_t>(g)] = along;
                    along += v.length();
                }
            }
            struct Point {
                Vec3<double> x;
                double s; // abscissa along the line
                std::size_t fibre;
            };
            std::vector<Point> points;
            for (std::size_t f = 0; f < nf; ++f) {
                const contact::CentrelineView<beam::QuadraticBeam> v(fibres, f, q);
                const int n = 8 * v.elements();
                for (int k = 0; k <= n; ++k) {
                    const double sf = v.length() * k / n;
                    points.push_back({v.position(sf), offset[f] + sf, f});
                }
            }
            const double r0 = s.sample.radius;
            const double exclusion = contact::DetectionSettings{}.self_exclusion_radii * r0;
            double closest = 1e300;
            for (int ix = -1; ix <= 1; ++ix) {
                for (int iy = -1; iy <= 1; ++iy) {
                    const Vec3<double> t(ix * s.sample.box.x(), iy * s.sample.box.y(), 0);
                    for (const auto& a : points) {
                        for (const auto& b : points) {
                            if (std::abs(a.s - b.s) < exclusion) {
                                continue; // neighbours along the line, also across a face
                            }
                            closest = std::min(closest, (a.x - b.x - t).norm());
                        }
                    }
                }
            }
            MESSAGE("closest approach of two centre lines: ", closest / r0, " radii");
            CHECK(closest >= (2 - 1.5 * s.penetration_target) * r0);
            // The driver's own audit (contact::closest_approach on a grid) finds the same with
            // the nominal radii.
            CHECK(
                r.rows.back().closest_nominal
                == doctest::Approx(std::min(1.0, closest / (2 * r0))).epsilon(1e-3));
            for (const auto& row : r.rows) {
                CHECK(row.closest_approach >= 1 - 0.75 * s.penetration_target);
            }
        }

        // The same seed gives the same curve.
        const auto again = ex::run_compression(small_sample("compression-b"));
        REQUIRE(again.completed);
        CHECK(
            curve_without_time(s.output / "curves.csv")
            == curve_without_time(
                std::filesystem::path(TANGLE_TEST_OUTPUT_DIR) / "compression-b" / "curves.csv"));
        // summary.json is there and says what the run did.
        std::ifstream summary(s.output / "summary.json");
        REQUIRE(summary);
        const std::string text((std::istreambuf_iterator<char>(summary)), {});
        CHECK(text.find("\"completed\": true") != std::string::npos);
        CHECK(text.find("\"fibres\": " + std::to_string(r.fibres)) != std::string::npos);
        CHECK(text.find("\"closest_approach\": ") != std::string::npos);
    }

    TEST_CASE("Compression: the curve does not depend on the linear solver (SymmetricPatternLu "
              "against SparseLU with row exchanges)") {
        auto s = small_sample("");
        // The increment hook sees every row, with the tangent of its last Newton step.
        std::vector<int> seen;
        solver::SparseMatrix last;
        ex::RunHooks hooks;
        hooks.increment = [&](const ex::IncrementRow& row, const solver::SparseMatrix& k) {
            seen.push_back(row.increment);
            last = k;
        };
        const auto a = ex::run_compression(s, nullptr, false, hooks);
        const auto b = ex::run_compression<beam::QuadraticBeam, solver::Lu>(s);
        INFO(a.message);
        INFO(b.message);
        REQUIRE(a.completed);
        REQUIRE(b.completed);
        // Same equilibrium path to the loop's tolerance: the same increments, loads and contact
        // sets (the solvers differ by round-off, far below the tolerance).
        REQUIRE(a.rows.size() == b.rows.size());
        double worst = 0;
        for (std::size_t i = 0; i < a.rows.size(); ++i) {
            CHECK(a.rows[i].compression == doctest::Approx(b.rows[i].compression).epsilon(1e-12));
            CHECK(a.rows[i].active_elements == b.rows[i].active_elements);
            worst = std::max(worst, std::abs(a.rows[i].load - b.rows[i].load));
        }
        const double final_load = std::abs(b.rows.back().load);
        MESSAGE("largest load difference ", worst, " (final load ", final_load, ")");
        CHECK(worst <= 1e-8 * final_load);
        REQUIRE(seen.size() == a.rows.size());
        for (std::size_t i = 0; i < seen.size(); ++i) {
            CHECK(seen[i] == a.rows[i].increment);
        }
        CHECK(last.rows() == a.dofs);
        CHECK(last.cols() == a.dofs);
        CHECK(last.nonZeros() > last.rows()); // the fibres' blocks, not a diagonal
    }

    TEST_CASE("Compression with loop B inside Newton: the faces balance, and the load curve is "
              "that of Durville's loop B to the loop's tolerance, in fewer Newton iterations") {
        // Loop B concerns fixed particles (the normals of moving ones follow their points).
        auto classic = small_sample("");
        classic.normals_in_newton = false;
        classic.moving_points = false;
        const auto a = ex::run_compression(classic);
        auto s = small_sample("compression-nin");
        CHECK(s.normals_in_newton); // the driver's default
        s.moving_points = false;
        const auto b = ex::run_compression(s);
        INFO(a.message);
        INFO(b.message);
        REQUIRE(a.completed);
        REQUIRE(b.completed);
        // The loads at the compressions both runs reached (the steppers may split an
        // increment differently: a slide beyond SteppingOptions::max_slide is redone shorter).
        double worst = 0;
        std::size_t common = 0;
        for (const auto& row : a.rows) {
            const auto same = std::find_if(b.rows.begin(), b.rows.end(), [&](const auto& x) {
                return std::abs(x.compression - row.compression) < 1e-12;
            });
            if (same != b.rows.end()) {
                worst = std::max(worst, std::abs(same->load - row.load));
                ++common;
            }
        }
        CHECK(2 * common >= a.rows.size());
        const double final_load = a.rows.back().load;
        for (const auto& row : b.rows) {
            CHECK(row.load == doctest::Approx(row.load_bottom).epsilon(0.01));
            CHECK(row.max_penetration <= s.penetration_target * (1 + 1e-9));
        }
        MESSAGE(
            "loop B inside Newton: ", b.rows.size(), " increments, ", b.iterations,
            " Newton iterations (loop B outside: ", a.rows.size(), ", ", a.iterations,
            "); largest load difference ", worst, " (final load ", final_load, ")");
        CHECK(worst <= 2e-3 * final_load);
        CHECK(b.iterations < a.iterations);
        // The choice is a setting of the run, kept for --resume.
        std::ifstream in(s.output / "settings.txt");
        REQUIRE(in);
        CHECK(ex::read_settings(in).normals_in_newton);
    }

    // Built without OpenMP there is one thread only: skipped.
    TEST_CASE(
        "Compression: the same curve, bit for bit, on one thread and on two"
        * doctest::skip(!parallel::available)) {
        // Compressed to 60 %, for more contact elements.
        auto s1 = small_sample("compression-one-thread");
        auto s2 = small_sample("compression-two-threads");
        s1.compression = s2.compression = 0.6;
        ex::CompressionResult one;
        ex::CompressionResult two;
        {
            const parallel::ScopedThreads threads(1);
            one = ex::run_compression(s1);
        }
        {
            const parallel::ScopedThreads threads(2);
            two = ex::run_compression(s2);
        }
        INFO(one.message);
        INFO(two.message);
        REQUIRE(one.completed);
        REQUIRE(two.completed);
        CHECK(one.phases.threads == 1);
        CHECK(two.phases.threads == 2);
        // Large enough for the threaded loops (16 fibre elements, 4 contact elements) to run.
        MESSAGE(one.nodes, " nodes, ", one.rows.back().active_elements, " loaded contact elements");
        CHECK(one.nodes >= 33);
        CHECK(one.rows.back().active_elements >= 4);
        CHECK(
            curve_without_time(s2.output / "curves.csv")
            == curve_without_time(s1.output / "curves.csv"));
        REQUIRE(one.configuration.size() == two.configuration.size());
        CHECK(one.configuration == two.configuration);
    }

    TEST_CASE("Compression: a run stopped after a few increments and resumed from its checkpoint "
              "gives the curve of the uninterrupted run") {
        auto whole = small_sample("compression-whole");
        const auto a = ex::run_compression(whole);
        REQUIRE(a.completed);
        auto sliced = small_sample("compression-sliced");
        sliced.stop_after = 3;
        sliced.output_every = 2;
        const auto b = ex::run_compression(sliced);
        CHECK_FALSE(b.completed);
        CHECK(b.rows.size() == 3);
        std::ifstream in(sliced.output / "settings.txt");
        REQUIRE(in);
        auto back = ex::read_settings(in);
        CHECK(back.viscosity == sliced.viscosity);
        CHECK(back.keep_reach == sliced.keep_reach);
        CHECK(back.moving_points == sliced.moving_points);
        back.output = sliced.output;
        const auto c = ex::run_compression(back, nullptr, true);
        INFO(c.message);
        REQUIRE(c.completed);
        CHECK(c.resumed);
        REQUIRE(c.rows.size() == a.rows.size());
        double worst = 0;
        for (std::size_t i = 0; i < a.rows.size(); ++i) {
            CHECK(c.rows[i].increment == a.rows[i].increment);
            CHECK(c.rows[i].compression == a.rows[i].compression);
            CHECK(c.rows[i].active_elements == a.rows[i].active_elements);
            worst = std::max(
                worst,
                std::abs(c.rows[i].load - a.rows[i].load) / std::max(a.rows[i].load, 1e-300));
        }
        MESSAGE("largest relative load difference, resumed vs uninterrupted: ", worst);
        CHECK(worst <= 1e-9);
        // curves.csv of the resumed run (rows before the checkpoint rewritten from it) is the
        // uninterrupted run's, wall time aside.
        CHECK(
            curve_without_time(sliced.output / "curves.csv")
            == curve_without_time(whole.output / "curves.csv"));
        // A finished run resumed again adds nothing: no increment, no second frame of its last
        // state.
        const auto frames = [&] {
            std::ifstream pvd(sliced.output / "fibres.pvd");
            const std::string text(
                (std::istreambuf_iterator<char>(pvd)), std::istreambuf_iterator<char>());
            std::size_t n = 0;
            for (auto at = text.find("<DataSet"); at != std::string::npos;
                 at = text.find("<DataSet", at + 1)) {
                ++n;
            }
            return n;
        };
        const std::size_t before = frames();
        CHECK(before >= 2);
        const auto d = ex::run_compression(back, nullptr, true);
        REQUIRE(d.completed);
        CHECK(d.rows.size() == c.rows.size());
        CHECK(frames() == before);
    }

    TEST_CASE("Compression: resumed from every checkpoint of a run with step cuts and contact "
              "set changes, the curve is the uninterrupted run's, bit for bit") {
        // The small sample with the default elements, compressed further in larger steps.
        auto settings = [](const std::string& folder) {
            ex::CompressionSettings s = small_sample(folder);
            s.element_length = ex::CompressionSettings{}.element_length;
            s.compression = 0.6;
            s.initial_step = 0.05;
            s.max_step = 0.1;
            return s;
        };
        const auto whole = settings("compression-exact-whole");
        const auto a = ex::run_compression(whole);
        REQUIRE(a.completed);
        int cuts = 0;
        int changes = 0;
        for (std::size_t i = 0; i < a.rows.size(); ++i) {
            cuts += a.rows[i].cuts;
            changes += i > 0 && a.rows[i].active_elements != a.rows[i - 1].active_elements ? 1 : 0;
        }
        MESSAGE(
            a.rows.size(), " increments, ", cuts, " step cuts, ", changes,
            " changes of the loaded contact elements");
        REQUIRE(cuts >= 2);
        REQUIRE(changes >= 5);
        // One increment per run, each resumed from the checkpoint the last one left.
        test::check_sliced_run(settings("compression-exact-sliced"), whole, a);
    }

    TEST_CASE("Compression: bad input is refused before any work, naming the value") {
        auto expect = [](ex::CompressionSettings s, const char* what) {
            CAPTURE(what);
            CHECK_THROWS_WITH_AS(ex::run_compression(s), doctest::Contains(what), InvalidArgument);
        };
        auto s = small_sample("");
        auto t = s;
        t.sample.volume_fraction = 0;
        expect(t, "volume fraction");
        t = s;
        t.sample.volume_fraction = 0.6;
        expect(t, "volume fraction");
        t = s;
        t.sample.radius = 0.5;
        expect(t, "fibre radius");
        t = s;
        t.sample.curvature_radius = 0;
        expect(t, "radius of curvature");
        t = s;
        t.compression = 1;
        expect(t, "target compression");
        t = s;
        t.sample.radius = std::nan("");
        expect(t, "fibre radius");
        t = s;
        t.loop_tolerance = 0;
        expect(t, "contact loop tolerance");
        t = s;
        t.keep_reach = -0.5;
        expect(t, "keep reach");
        t = s;
        t.keep_angle = std::nan("");
        expect(t, "keep angle");
        t = s;
        t.viscosity = -1e-8;
        expect(t, "viscosity");
        // An output folder under a regular file cannot be created.
        const auto file = std::filesystem::path(TANGLE_TEST_OUTPUT_DIR) / "not-a-folder";
        std::filesystem::create_directories(file.parent_path());
        std::ofstream(file) << "x";
        t = s;
        t.output = file / "run";
        expect(t, "output folder");
        t = s;
        t.output = std::filesystem::path(TANGLE_TEST_OUTPUT_DIR) / "no-checkpoint-here";
        std::filesystem::remove_all(t.output);
        CHECK_THROWS_WITH_AS(
            ex::run_compression(t, nullptr, true), doctest::Contains("checkpoint"),
            InvalidArgument);
        // The flags are stored as 0 or 1 and read back; another value is named.
        t = s;
        t.moving_points = false;
        std::stringstream file_text;
        ex::write_settings(file_text, t);
        CHECK(file_text.str().find("moving_points 0") != std::string::npos);
        CHECK_FALSE(ex::read_settings(file_text).moving_points);
        std::string bad_text = file_text.str();
        bad_text.replace(bad_text.find("moving_points 0"), 15, "moving_points 2");
        std::istringstream bad_file(bad_text);
        CHECK_THROWS_WITH_AS(
            ex::read_settings(bad_file), doctest::Contains("moving_points"), InvalidArgument);
        // A settings file of an earlier release (version 1, whose solver differs) is named.
        std::string old_text = file_text.str();
        old_text.replace(
            old_text.find("tangle_compression_settings 2"), 29, "tangle_compression_settings 1");
        std::istringstream old_file(old_text);
        CHECK_THROWS_WITH_AS(
            ex::read_settings(old_file), doctest::Contains("tangle_compression_settings 1"),
            InvalidArgument);
    }
}

} // namespace TANGLE_TEST_UNIT
