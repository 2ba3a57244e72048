// Adaptive viscosity through a snap: a slider pulled by a spring over a periodic energy
// landscape (a Prandtl-Tomlinson slider) has a limit point where the quasi-static path ends.
// The quasi-static stepper stops there, at the analytic fold; with the adaptive viscosity the
// run passes it, the slider lands on the next branch, the coefficient goes back to its base,
// and the work dissipated is the energy the snap releases.
#include <tangle/assembly/model.hpp>
#include <tangle/assembly/viscous_regularization.hpp>
#include <tangle/solver/adaptive_viscosity.hpp>
#include <tangle/solver/load_stepping.hpp>

#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

// The unity build puts several test files in one translation unit: each file's names stay in
// its own namespace.
namespace TANGLE_TEST_UNIT {

using namespace tangle;
using assembly::ViscousRegularization;

namespace {

// Energy k/2 (x - u)^2 + a (1 - cos(w x)) of the slider x (full DOF 1) pulled through a spring
// by the driver u (full DOF 0).
class Slider {
  public:
    Slider(double k, double a, double w) : m_k(k), m_a(a), m_w(w) {}
    void declare(assembly::SparseSystem& sys) {
        const std::array<Index, 2> d{0, 1};
        m_block = sys.add_block(d);
    }
    void add_to(const Vector& q, double /*lambda*/, assembly::SparseSystem& sys) const {
        const double u = q[0];
        const double x = q[1];
        Eigen::Vector2d f;
        Eigen::Matrix2d kk;
        const double fx = m_k * (x - u) + m_a * m_w * std::sin(m_w * x);
        f << -m_k * (x - u), fx;
        const double kxx = m_k + m_a * m_w * m_w * std::cos(m_w * x);
        kk << m_k, -m_k, -m_k, kxx;
        sys.add(m_block, f, kk);
    }
    double energy(const Vector& q, double /*lambda*/) const { return energy(q[0], q[1]); }
    double energy(double u, double x) const {
        return 0.5 * m_k * (x - u) * (x - u) + m_a * (1 - std::cos(m_w * x));
    }
    /// Driver position in equilibrium with the slider at x: u = x + a w / k sin(w x).
    double driver(double x) const { return x + m_a * m_w / m_k * std::sin(m_w * x); }

  private:
    double m_k;
    double m_a;
    double m_w;
    assembly::BlockId m_block{};
};

// Root of f on [lo, hi] (f(lo), f(hi) of opposite signs) by bisection: the oracle.
template<class F>
double bisect(F&& f, double lo, double hi) {
    const bool rising = f(hi) > f(lo);
    for (int i = 0; i < 200; ++i) {
        const double mid = 0.5 * (lo + hi);
        ((f(mid) > 0) == rising ? hi : lo) = mid;
    }
    return 0.5 * (lo + hi);
}

struct Run {
    solver::SteppingReport report;
    std::vector<double> lambda, x, level;
    std::vector<std::string> changes;
    double dissipated = 0;
};

Run pull(int raises, double base) {
    const double pi = std::numbers::pi;
    const double k = 1.0;
    const double w = 2 * pi;
    const double a = 2 * k / (w * w); // a w^2 / k = 2: folds where cos(w x) = -1/2
    assembly::DofMap dofs(2);
    dofs.fix(0, 0.0, 1.0); // u = lambda
    Vector mass(2);
    mass << 0.0, 1.0;
    assembly::Model<Slider, ViscousRegularization> model(
        std::move(dofs), Vector::Zero(2), Slider(k, a, w), ViscousRegularization(mass, base));
    solver::Factorization<solver::Lu> lin;
    solver::SteppingOptions so;
    so.lambda_end = 0.8;
    so.initial_step = 0.01;
    so.max_step = 0.01;
    so.min_step = 1e-4;
    solver::NewtonOptions no;
    no.max_iterations = 12;
    no.force_scale = k;
    no.residual_tolerance = 1e-12;
    Run run;
    solver::AdaptiveViscosityOptions ao;
    ao.raises = raises;
    ao.hold = 5;
    solver::AdaptiveViscosity adaptive(
        model.term<ViscousRegularization>(), ao, [&](double l, double c, const std::string& why) {
            run.changes.push_back(tangle::detail::concat(l, ": ", c, " (", why, ")"));
        });
    auto newton = [&](auto& p, Vector& x, double l) {
        return solver::newton_solve(p, x, l, lin, no);
    };
    auto step = [&](auto& p, Vector& x, double l) { return adaptive.solve(newton, p, x, l, so); };
    Vector q = model.initial_guess();
    solver::SteppingState state;
    run.report = solver::solve_incremental_with(
        model, q, 0.0, so, step,
        [&](const solver::IncrementRecord& rec, const Vector& qr) {
            run.lambda.push_back(rec.lambda);
            run.x.push_back(qr[model.dofs().reduced(1)]);
            run.level.push_back(adaptive.level());
        },
        state);
    run.dissipated = model.term<ViscousRegularization>().dissipated_work();
    return run;
}

} // namespace

TEST_SUITE_BEGIN("solver");

TEST_CASE("AdaptiveViscosity: the quasi-static path of a slider stops at its analytic fold; "
          "the adaptive viscosity passes the snap, lands on the next branch, returns to its "
          "base and dissipates the energy the snap releases") {
    const double pi = std::numbers::pi;
    const double k = 1.0;
    const double w = 2 * pi;
    const double a = 2 * k / (w * w);
    const Slider slider(k, a, w);
    // The fold: du/dx = 1 + (a w^2 / k) cos(w x) = 0 at w x = 2 pi / 3.
    const double x_fold = 1.0 / 3.0;
    const double u_fold = slider.driver(x_fold);
    // Where the slider lands at that driver position: the next stable branch (cos(w x) > -1/2).
    const double x_land =
        bisect([&](double x) { return slider.driver(x) - u_fold; }, 2.0 / 3.0, 1.0);
    const double released = slider.energy(u_fold, x_fold) - slider.energy(u_fold, x_land);
    MESSAGE(
        "fold at u = ", u_fold, ", x = ", x_fold, "; lands at x = ", x_land, ", releasing ",
        released);
    REQUIRE(released > 0);

    SUBCASE("without raises the run stops at the fold") {
        const Run run = pull(0, 1e-6);
        CHECK_FALSE(run.report.completed);
        MESSAGE(run.report.message);
        REQUIRE_FALSE(run.lambda.empty());
        CHECK(run.changes.empty());
        // The last converged increment is just before the fold (the stepper resolves it to a
        // few of its smallest steps), on the first branch.
        CHECK(run.lambda.back() <= u_fold);
        CHECK(run.lambda.back() >= u_fold - 4e-3);
        CHECK(run.x.back() <= x_fold);
    }
    SUBCASE("with three raises it passes the snap") {
        const Run run = pull(3, 1e-5);
        for (const auto& c : run.changes) {
            MESSAGE(c);
        }
        REQUIRE(run.report.completed);
        REQUIRE(run.changes.size() >= 2);
        // Raised at the fold (first change), back to the base at the end.
        CHECK(run.changes.front().find("smallest step") != std::string::npos);
        CHECK(run.level.back() == doctest::Approx(1e-5));
        CHECK(*std::max_element(run.level.begin(), run.level.end()) > 1e-5);
        // On the next branch, in equilibrium (the base viscosity's lag is negligible).
        const double u = run.lambda.back();
        const double x = run.x.back();
        const double x_static =
            bisect([&](double s) { return slider.driver(s) - u; }, 2.0 / 3.0, 1.2);
        CHECK(x == doctest::Approx(x_static).epsilon(1e-4));
        // The dashpot dissipates what the snap releases (the driver barely moves during it).
        MESSAGE("dissipated ", run.dissipated, " against ", released, " released");
        CHECK(run.dissipated == doctest::Approx(released).epsilon(0.1));
    }
}

TEST_CASE("AdaptiveViscosity: a raised level is lowered after `hold` increments in a row without "
          "a cut; a cut restarts the count") {
    // A scripted increment solver (each call converges or not as told) on the slider's model:
    // the driver's steps decide only whether a failure raises (a step below the smallest the
    // stepper may cut to) or leaves the cut to the stepper.
    assembly::DofMap dofs(2);
    dofs.fix(0, 0.0, 1.0);
    Vector mass(2);
    mass << 0.0, 1.0;
    const double pi = std::numbers::pi;
    assembly::Model<Slider, ViscousRegularization> model(
        std::move(dofs), Vector::Zero(2), Slider(1.0, 2 / (4 * pi * pi), 2 * pi),
        ViscousRegularization(mass, 1e-6));
    solver::AdaptiveViscosityOptions ao;
    ao.raises = 2;
    ao.hold = 3;
    solver::AdaptiveViscosity adaptive(model.term<ViscousRegularization>(), ao);
    solver::SteppingOptions so;
    so.min_step = 1e-4; // with the default cut of 0.5: steps below 2e-4 raise on failure
    std::vector<bool> script;
    std::size_t next = 0;
    auto scripted = [&](auto& /*problem*/, Vector& /*q*/, double /*lambda*/) {
        solver::NewtonReport nr;
        nr.converged = script.at(next++);
        nr.iterations = 1;
        return nr;
    };
    Vector q = model.initial_guess();
    // One increment solved by @p av on the scripted attempts.
    auto increment_with = [&](solver::AdaptiveViscosity& av, double step,
                              std::vector<bool> attempts) {
        script = std::move(attempts);
        next = 0;
        const solver::NewtonReport nr = av.solve(scripted, model, q, step, so);
        CHECK(next == script.size());
        return nr.converged;
    };
    auto increment = [&](double step, std::vector<bool> attempts) {
        return increment_with(adaptive, step, std::move(attempts));
    };
    // A failure at the smallest step: raised once, the retry converges.
    CHECK(increment(1e-4, {false, true}));
    CHECK(adaptive.raised() == 1);
    CHECK(adaptive.at_level() == 1);
    CHECK(adaptive.level() == doctest::Approx(1e-5));
    CHECK(increment(1e-2, {true}));
    CHECK(adaptive.at_level() == 2);
    // A failure at a step the stepper can still cut: no raise, but the count restarts.
    CHECK_FALSE(increment(1e-2, {false}));
    CHECK(adaptive.raised() == 1);
    CHECK(adaptive.at_level() == 0);
    for (int k = 1; k <= 3; ++k) {
        CHECK(increment(5e-3, {true}));
        CHECK(adaptive.raised() == 1);
        CHECK(adaptive.at_level() == k);
    }
    // Three in a row: the next increment starts at the base level.
    CHECK(increment(5e-3, {true}));
    CHECK(adaptive.raised() == 0);
    CHECK(adaptive.level() == doctest::Approx(1e-6));
    // lower(): at once, from a raised level only.
    CHECK_FALSE(adaptive.lower(0.1, "at the base"));
    CHECK(increment(1e-4, {false, true}));
    CHECK(adaptive.raised() == 1);
    CHECK(adaptive.lower(0.1, "viscous force too large"));
    CHECK(adaptive.raised() == 0);
    CHECK(adaptive.at_level() == 0);
    CHECK(adaptive.level() == doctest::Approx(1e-6));

    SUBCASE("the imbalance rule is suspended where the level it left fails at once") {
        CHECK(increment(1e-4, {false, true}));
        CHECK(adaptive.lower_for_imbalance(0.1, "viscous force too large"));
        CHECK(adaptive.lowered_for_imbalance());
        // The lowered level fails at the smallest step on the next increment (after a cut
        // the stepper still could make): raised again, and the rule suspended for `hold`.
        CHECK_FALSE(increment(1e-2, {false}));
        CHECK(adaptive.suspended() == 0);
        CHECK(increment(1e-4, {false, true}));
        CHECK(adaptive.raised() == 1);
        CHECK(adaptive.suspended() == ao.hold);
        CHECK_FALSE(adaptive.lowered_for_imbalance());
        for (int k = 1; k <= ao.hold; ++k) {
            CHECK_FALSE(adaptive.lower_for_imbalance(0.1, "suspended"));
            CHECK(adaptive.raised() == 1);
            // A cut counts no increment of the suspension.
            CHECK_FALSE(increment(1e-2, {false}));
            CHECK(increment(1e-4, {true}));
            CHECK(adaptive.suspended() == ao.hold - k);
        }
        // Over: the rule lowers again. The level it left converges on the next increment, so a
        // later raise suspends nothing.
        CHECK(adaptive.lower_for_imbalance(0.1, "viscous force too large"));
        CHECK(adaptive.raised() == 0);
        CHECK(increment(5e-3, {true}));
        CHECK_FALSE(adaptive.lowered_for_imbalance());
        CHECK(increment(1e-4, {false, true}));
        CHECK(adaptive.raised() == 1);
        CHECK(adaptive.suspended() == 0);
        // lower() (the driver's other uses) never suspends either.
        CHECK(adaptive.lower(0.1, "at once"));
        CHECK(increment(1e-4, {false, true}));
        CHECK(adaptive.suspended() == 0);
    }

    SUBCASE("with a backoff the suspension doubles at each failure in a row, up to backoff "
            "times, and a lowering that holds resets it") {
        ao.backoff = 2;
        solver::AdaptiveViscosity backing(model.term<ViscousRegularization>(), ao);
        auto inc = [&](double step, std::vector<bool> attempts) {
            return increment_with(backing, step, std::move(attempts));
        };
        CHECK(inc(1e-4, {false, true}));
        CHECK(backing.raised() == 1);
        // Lowered for imbalance, failed at once, suspended: hold, 2 hold, 4 hold, 4 hold.
        for (const int expected : {ao.hold, 2 * ao.hold, 4 * ao.hold, 4 * ao.hold}) {
            CHECK(backing.lower_for_imbalance(0.1, "viscous force too large"));
            CHECK(inc(1e-4, {false, true}));
            CHECK(backing.suspended() == expected);
            for (int k = 0; k < expected; ++k) {
                CHECK_FALSE(backing.lower_for_imbalance(0.1, "suspended"));
                CHECK(inc(1e-4, {true}));
            }
            CHECK(backing.suspended() == 0);
            // The level is still raised: `hold` converged increments lowered it no further
            // than the base after the first, so raise it again where it dropped.
            if (backing.raised() == 0) {
                CHECK(inc(1e-4, {false, true}));
            }
        }
        CHECK(backing.failed_lowerings() == 4);
        // A lowered level that converges resets the count: the next failure suspends for hold.
        CHECK(backing.lower_for_imbalance(0.1, "viscous force too large"));
        CHECK(inc(5e-3, {true}));
        CHECK(backing.failed_lowerings() == 0);
        CHECK(inc(1e-4, {false, true}));
        CHECK(backing.lower_for_imbalance(0.1, "viscous force too large"));
        CHECK(inc(1e-4, {false, true}));
        CHECK(backing.suspended() == ao.hold);
        CHECK(backing.failed_lowerings() == 1);
        // Restored with its count (a resumed run), the next suspension is 2 hold.
        solver::AdaptiveViscosity resumed(model.term<ViscousRegularization>(), ao);
        resumed.restore(1, 0, 0, false, backing.failed_lowerings());
        CHECK(resumed.next_suspension() == 2 * ao.hold);
        CHECK_THROWS_WITH_AS(
            resumed.restore(1, 0, 4 * ao.hold + 1), doctest::Contains("suspension"),
            InvalidArgument);
    }
}

TEST_CASE("AdaptiveViscosity: bad input is named") {
    ViscousRegularization zero(Vector::Ones(1), 0.0);
    CHECK_THROWS_WITH_AS(
        solver::AdaptiveViscosity{zero}, doctest::Contains("base coefficient"), InvalidArgument);
    ViscousRegularization term(Vector::Ones(1), 1e-3);
    solver::AdaptiveViscosityOptions bad;
    bad.factor = 1.0;
    CHECK_THROWS_WITH_AS(
        (solver::AdaptiveViscosity{term, bad}), doctest::Contains("factor"), InvalidArgument);
    bad = {};
    bad.hold = 0;
    CHECK_THROWS_WITH_AS(
        (solver::AdaptiveViscosity{term, bad}), doctest::Contains("hold"), InvalidArgument);
    solver::AdaptiveViscosity adaptive(term);
    CHECK_THROWS_WITH_AS(adaptive.restore(3, 0), doctest::Contains("raises"), InvalidArgument);
    adaptive.restore(2, 4);
    CHECK(term.coefficient() == doctest::Approx(1e-1));
    CHECK(adaptive.at_level() == 4);
    CHECK_THROWS_WITH_AS(
        adaptive.restore(1, 0, 11), doctest::Contains("suspension"), InvalidArgument);
    adaptive.restore(1, 2, 7, true);
    CHECK(adaptive.suspended() == 7);
    CHECK(adaptive.lowered_for_imbalance());
    CHECK_THROWS_WITH_AS(
        term.set_coefficient(0.0), doctest::Contains("coefficient"), InvalidArgument);
    CHECK_THROWS_WITH_AS(
        zero.set_coefficient(1.0), doctest::Contains("coefficient"), InvalidArgument);
}

} // namespace TANGLE_TEST_UNIT
