// Compression-unloading cycles of a small sample (box 0.5, about 10 fibres, elements of 0.05,
// to 30 %): the energy balance (external work = strain energy + penalty potentials + friction
// dissipation) at every increment and over the cycle, a frictionless cycle that comes back along
// its loading curve, the turns of a path of two cycles landed on exactly, the cycles' summaries,
// exact resume across a turn, bad input refused.
#include <tangle/experiment/compression.hpp>

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <support/curves.hpp>
#include <vector>

namespace TANGLE_TEST_UNIT {

namespace {

using namespace tangle;
namespace ex = tangle::experiment;
using test::curve_without_time;

ex::CompressionSettings cycle_sample(const std::string& folder, double friction) {
    ex::CompressionSettings s;
    s.sample.box = Vec3<double>::Constant(0.5);
    s.sample.seed = 2;
    s.element_length = 0.05;
    s.friction = friction;
    s.compression = 0.3;
    s.cycles = 1;
    s.initial_step = 0.01;
    s.max_step = 0.01;
    s.output_every = 0;
    s.checkpoint_every = 1;
    s.output = folder.empty() ? std::filesystem::path{}
                              : std::filesystem::path(TANGLE_TEST_OUTPUT_DIR) / folder;
    if (!folder.empty()) {
        std::filesystem::remove_all(s.output);
    }
    return s;
}

// A quantity of the loading branch at compression c, linear between its rows.
template<class F>
double on_loading(const std::vector<ex::IncrementRow>& rows, double c, F&& value) {
    double c0 = 0;
    double f0 = 0;
    for (const auto& r : rows) {
        if (r.unloading) {
            break;
        }
        if (r.compression >= c) {
            return f0 + (value(r) - f0) * (c - c0) / (r.compression - c0);
        }
        c0 = r.compression;
        f0 = value(r);
    }
    return f0;
}

} // namespace

TEST_SUITE("experiment") {
    TEST_CASE("Cycle to 30 % with friction: the external work is the strain energy, the penalty "
              "potentials and the friction dissipation within 1 % at every increment and over "
              "the cycle") {
        const auto s = cycle_sample("cycle-friction", 0.2);
        const auto r = ex::run_compression(s);
        INFO(r.message);
        REQUIRE(r.completed);
        const auto& last = r.rows.back();
        CHECK(last.compression == doctest::Approx(0.0).scale(1.0).epsilon(1e-12));
        double top = 0;
        for (const auto& row : r.rows) {
            top = std::max(top, row.external_work);
        }
        double peak_work = 0;
        double worst = 0;
        for (const auto& row : r.rows) {
            CAPTURE(row.increment);
            peak_work = std::max(peak_work, row.external_work);
            // Against the largest work done so far (the energy in play), and, before any
            // contact carries the load (the loads of ends alone are at the level of the
            // out-of-balance allowed, 1e-4 of E r^2 / 1000; the work of the increment in which
            // the first contact takes the load is integrated across its kink), against 1e-4 of
            // the cycle's largest work.
            CHECK(std::abs(row.energy_balance) <= std::max(0.01 * peak_work, 1e-4 * top));
            if (peak_work >= 0.01 * top) {
                worst = std::max(worst, std::abs(row.energy_balance) / peak_work);
            }
            CHECK(row.viscous_work == 0.0);
        }
        // Over the whole cycle: the sample back at its start holds no energy, and the net work
        // of the face is what the friction dissipated.
        const double net = last.external_work;
        MESSAGE(
            r.rows.size(), " increments; peak work ", peak_work, ", net work of the cycle ", net,
            ", friction dissipation ", last.friction_dissipation, ", balance ", last.energy_balance,
            " (largest during the cycle ", worst, " of the work)");
        CHECK(net > 0.05 * peak_work); // friction holds a real share: the loop is open
        CHECK(std::abs(last.energy_balance) <= 0.01 * net);
        CHECK(std::abs(last.elastic_energy + last.contact_energy) <= 0.01 * net);
        CHECK(last.friction_dissipation == doctest::Approx(net).epsilon(0.01));

        const auto cycles = ex::cycle_summaries(r.rows);
        REQUIRE(cycles.size() == 1);
        const auto& c = cycles.front();
        CHECK(c.complete);
        CHECK(c.peak_compression == doctest::Approx(0.3).epsilon(1e-12));
        CHECK(c.peak_load > 0);
        CHECK(c.peak_elements > 0);
        CHECK(c.dissipation == doctest::Approx(last.friction_dissipation));
        // The load vanishes on the way up before the face is back (friction holds the fibres
        // where the compression put them).
        REQUIRE(std::isfinite(c.residual_compression));
        CHECK(c.residual_compression > 0);
        CHECK(c.residual_compression < 0.3);
        MESSAGE(
            "peak load ", c.peak_load, " with ", c.peak_elements,
            " loaded elements; residual "
            "compression ",
            c.residual_compression, "; ", c.end_elements, " elements at the end");
        // summary.json has the cycle.
        std::ifstream in(s.output / "summary.json");
        const std::string json(
            (std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        CHECK(json.find("\"residual_compression\"") != std::string::npos);
        CHECK(json.find("\"energy_balance\"") != std::string::npos);
    }

    TEST_CASE("Frictionless cycle to 30 %: the unloading retraces the loading curve and the "
              "sample returns with no energy left") {
        const auto r = ex::run_compression(cycle_sample("", 0.0));
        INFO(r.message);
        REQUIRE(r.completed);
        const auto stored = [](const ex::IncrementRow& row) {
            return row.elastic_energy + row.contact_energy;
        };
        double peak_load = 0;
        double peak_work = 0;
        double peak_stored = 0;
        for (const auto& row : r.rows) {
            peak_load = std::max(peak_load, row.load);
            peak_work = std::max(peak_work, row.external_work);
            peak_stored = std::max(peak_stored, stored(row));
            CHECK(row.friction_dissipation == 0.0);
        }
        double worst_load = 0;
        double worst_stored = 0;
        for (const auto& row : r.rows) {
            if (!row.unloading) {
                continue;
            }
            CAPTURE(row.compression);
            // The stored energy, a smooth function of the compression, within 1 % of its peak;
            // the load within 2 % of its peak: the rows of the two branches fall at different
            // compressions, and the loading curve interpolated between its rows is itself off
            // by over 1 % where a contact comes in (the curve turns up within one increment).
            const double e_up = on_loading(r.rows, row.compression, stored);
            CHECK(std::abs(stored(row) - e_up) <= 0.01 * peak_stored);
            worst_stored = std::max(worst_stored, std::abs(stored(row) - e_up) / peak_stored);
            const double f_up =
                on_loading(r.rows, row.compression, [](const auto& x) { return x.load; });
            CHECK(std::abs(row.load - f_up) <= 0.02 * peak_load);
            worst_load = std::max(worst_load, std::abs(row.load - f_up) / peak_load);
            CHECK(std::abs(row.energy_balance) <= 0.01 * peak_work);
        }
        const auto& last = r.rows.back();
        MESSAGE(
            "largest gap between the unloading and the loading branch: stored energy ",
            worst_stored, " of its peak, load ", worst_load, " of its peak; work left at the end ",
            last.external_work / peak_work, " of the peak work (the loop's area)");
        // The loop encloses no area: the net work of the cycle, within 1 % of the peak work.
        CHECK(std::abs(last.external_work) <= 0.01 * peak_work);
        CHECK(std::abs(stored(last)) <= 0.01 * peak_stored);
    }

    TEST_CASE("Two cycles (peaks 15 % and 30 %): every turn is an increment's end, the rows "
              "know their cycle and branch, and a run resumed across a turn is the "
              "uninterrupted run") {
        auto s = cycle_sample("cycles-two", 0.2);
        s.cycles = 2;
        s.first_peak = 0.15;
        s.max_step = 0.02;
        s.initial_step = 0.02;
        const auto a = ex::run_compression(s);
        INFO(a.message);
        REQUIRE(a.completed);
        std::vector<double> turns;
        for (std::size_t i = 1; i + 1 < a.rows.size(); ++i) {
            const auto& p = a.rows[i - 1];
            const auto& c = a.rows[i];
            const auto& n = a.rows[i + 1];
            if ((c.compression - p.compression) * (n.compression - c.compression) < 0) {
                turns.push_back(c.compression);
            }
        }
        REQUIRE(turns.size() == 3);
        CHECK(turns[0] == doctest::Approx(0.15).epsilon(1e-12));
        CHECK(turns[1] == doctest::Approx(0.0).scale(1.0).epsilon(1e-12));
        CHECK(turns[2] == doctest::Approx(0.3).epsilon(1e-12));
        for (std::size_t i = 1; i < a.rows.size(); ++i) {
            const auto& row = a.rows[i];
            CAPTURE(row.increment);
            CHECK(row.unloading == (row.compression < a.rows[i - 1].compression));
            CHECK(row.cycle == (row.lambda <= 0.3 / 0.9 + 1e-12 ? 1 : 2));
        }
        const auto cycles = ex::cycle_summaries(a.rows);
        REQUIRE(cycles.size() == 2);
        CHECK(cycles[0].peak_compression == doctest::Approx(0.15).epsilon(1e-12));
        CHECK(cycles[1].peak_compression == doctest::Approx(0.3).epsilon(1e-12));
        CHECK(cycles[1].peak_load > cycles[0].peak_load);
        CHECK(
            cycles[0].dissipation + cycles[1].dissipation
            == doctest::Approx(a.rows.back().friction_dissipation));
        // Stopped at the first turn (the increment that lands on 15 %), resumed from there.
        int first_turn = 0;
        while (a.rows[static_cast<std::size_t>(first_turn)].compression < 0.15 - 1e-12) {
            ++first_turn;
        }
        auto sliced = cycle_sample("cycles-two-sliced", 0.2);
        sliced.cycles = 2;
        sliced.first_peak = 0.15;
        sliced.max_step = 0.02;
        sliced.initial_step = 0.02;
        sliced.stop_after = first_turn + 1;
        const auto b = ex::run_compression(sliced);
        REQUIRE_FALSE(b.completed);
        std::ifstream in(sliced.output / "settings.txt");
        REQUIRE(in);
        auto back = ex::read_settings(in);
        CHECK(back.cycles == 2);
        CHECK(back.first_peak == 0.15);
        back.output = sliced.output;
        const auto c = ex::run_compression(back, nullptr, true);
        REQUIRE(c.completed);
        CHECK(
            curve_without_time(sliced.output / "curves.csv")
            == curve_without_time(s.output / "curves.csv"));
    }

    TEST_CASE("Cycles: messages name the compression the path reaches, on its way back too") {
        const Vec3<double> box = Vec3<double>::Constant(1.0);
        // Down to 0.3 and back: the path's length 0.6, lambda 0.75 on the way back at 0.15.
        const ex::Compression one(box, std::vector<double>{0.3});
        CHECK(ex::case_value(one, 0.25) == doctest::Approx(0.15));
        CHECK(ex::case_value(one, 0.75) == doctest::Approx(0.15));
        CHECK(ex::case_value(one, 1.0) == doctest::Approx(0.0).epsilon(1e-12));
        // Peaks 0.15 and 0.3 (length 0.9): lambda 0.5 is 0.15 into the second loading.
        const ex::Compression two(box, std::vector<double>{0.15, 0.3});
        CHECK(ex::case_value(two, 0.5) == doctest::Approx(0.15));
        CHECK(ex::case_value(two, 0.9) == doctest::Approx(0.09));
        // A monotonic compression: the target times lambda.
        const ex::Compression straight(box, 0.5);
        CHECK(ex::case_value(straight, 0.4) == doctest::Approx(0.2));
    }

    TEST_CASE("Cycles: bad input is refused before any work, naming the value") {
        auto s = cycle_sample("", 0.2);
        s.cycles = -1;
        CHECK_THROWS_WITH_AS(ex::run_compression(s), doctest::Contains("cycles"), InvalidArgument);
        s.cycles = 3;
        s.first_peak = 0.5; // above the target compression 0.3
        CHECK_THROWS_WITH_AS(
            ex::run_compression(s), doctest::Contains("first peak compression = 0.5"),
            InvalidArgument);
        CHECK_THROWS_WITH_AS(
            ex::Compression(Vec3<double>::Constant(1.0), std::vector<double>{0.3, 1.2}),
            doctest::Contains("peak compression = 1.2"), InvalidArgument);
    }
}

} // namespace TANGLE_TEST_UNIT
