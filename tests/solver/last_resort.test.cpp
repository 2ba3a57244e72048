// LastResort: the fallback solves only what the primary fails at the smallest step, and keeps
// the increments after one it resolved for `hold` converged increments. Scripted increment
// solvers (each call converges or not as told) on a problem that counts its reverts.
#include <tangle/core/error.hpp>
#include <tangle/solver/concepts.hpp>
#include <tangle/solver/last_resort.hpp>
#include <tangle/solver/load_stepping.hpp>

#include <doctest/doctest.h>

#include <cstddef>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

// The unity build puts several test files in one translation unit: each file's names stay in
// its own namespace.
namespace TANGLE_TEST_UNIT {

using namespace tangle;

namespace {

/// The stepper's view of a problem (solver::StaticProblem), of no mechanics: the scripted
/// solvers below never assemble it. It counts its reverts.
struct Counting {
    int reverts = 0;
    Vector r = Vector::Zero(1);
    solver::SparseMatrix k = solver::SparseMatrix(1, 1);
    Index size() const { return 1; }
    void assemble(const Vector&, double, bool) {}
    const Vector& residual() const { return r; }
    const solver::SparseMatrix& matrix() const { return k; }
    void commit(const Vector&, double) {}
    void revert() { ++reverts; }
};

enum class Outcome { converges, fails, singular };

/// An increment solver that plays a script: each call takes the next outcome, moves q to
/// lambda when it converges (and to garbage when it fails), and reports 3 iterations;
/// `engaged` outcomes set blended_sets as the compression driver's blend does.
struct Scripted {
    std::vector<std::pair<Outcome, bool>> script;
    std::size_t next = 0;
    std::vector<double> calls;
    solver::NewtonReport operator()(Counting& /*problem*/, Vector& q, double lambda) {
        calls.push_back(lambda);
        const auto [outcome, engaged] = script.at(next++);
        if (outcome == Outcome::singular) {
            throw SingularSystem("scripted singular tangent");
        }
        solver::NewtonReport nr;
        nr.iterations = 3;
        nr.converged = outcome == Outcome::converges;
        nr.blended_sets = engaged ? 1 : 0;
        nr.message = nr.converged ? "" : "scripted failure";
        q.setConstant(nr.converged ? lambda : -1.0);
        return nr;
    }
};

} // namespace

TEST_SUITE_BEGIN("solver");

TEST_CASE("LastResort: the fallback takes only the increments the primary fails at the "
          "smallest step, and holds the next `hold` after one it resolved") {
    Scripted primary;
    Scripted fallback;
    std::vector<std::string> notes;
    const auto engaged = [](const solver::NewtonReport& nr) { return nr.blended_sets > 0; };
    // The solvers by reference, so that the test scripts them between increments.
    auto p = [&](Counting& c, Vector& q, double l) { return primary(c, q, l); };
    auto f = [&](Counting& c, Vector& q, double l) { return fallback(c, q, l); };
    solver::LastResort lr(
        p, f, 0.0, solver::LastResortOptions{2}, engaged,
        [&](double, const std::string& why) { notes.push_back(why); });
    solver::SteppingOptions so;
    so.min_step = 1e-4;
    so.cut = 0.5; // a failure at a step below 2e-4 is final
    Counting problem;
    Vector q = Vector::Zero(1);
    auto increment = [&](double lambda, std::vector<std::pair<Outcome, bool>> p_script,
                         std::vector<std::pair<Outcome, bool>> f_script) {
        primary.script = std::move(p_script);
        primary.next = 0;
        fallback.script = std::move(f_script);
        fallback.next = 0;
        const Vector start = q;
        const solver::NewtonReport nr = lr.solve(problem, q, lambda, so);
        CHECK(primary.next == primary.script.size());
        CHECK(fallback.next == fallback.script.size());
        if (!nr.converged) {
            q = start; // the stepper restarts from the last converged state
        }
        return nr;
    };
    // A converged increment: the primary alone.
    CHECK(increment(0.01, {{Outcome::converges, false}}, {}).converged);
    CHECK(lr.committed() == 0.01);
    // A failure at a step the stepper can still cut (0.01): left to the stepper.
    CHECK_FALSE(increment(0.02, {{Outcome::fails, false}}, {}).converged);
    CHECK(problem.reverts == 0);
    CHECK(notes.empty());
    // At the smallest step (1.5e-4 from the commit): reverted, the fallback solves it from the
    // same start, the iterations of both counted, and the note says why.
    auto nr = increment(0.01015, {{Outcome::fails, false}}, {{Outcome::converges, true}});
    CHECK(nr.converged);
    CHECK(nr.iterations == 6);
    CHECK(problem.reverts == 1);
    REQUIRE(notes.size() == 1);
    CHECK(notes[0] == "scripted failure");
    CHECK(q[0] == doctest::Approx(0.01015));
    CHECK(lr.hold_left() == 2);
    // The hold: the next increments go to the fallback directly, at any step.
    CHECK(increment(0.02, {}, {{Outcome::converges, false}}).converged);
    CHECK(lr.hold_left() == 1);
    // A failed one counts nothing (the stepper cuts and comes back).
    CHECK_FALSE(increment(0.03, {}, {{Outcome::fails, false}}).converged);
    CHECK(lr.hold_left() == 1);
    // One the fallback resolves within the hold starts the count again.
    CHECK(increment(0.025, {}, {{Outcome::converges, true}}).converged);
    CHECK(lr.hold_left() == 2);
    CHECK(increment(0.03, {}, {{Outcome::converges, false}}).converged);
    CHECK(increment(0.04, {}, {{Outcome::converges, false}}).converged);
    CHECK(lr.hold_left() == 0);
    // Over: the primary again; a singular tangent at the smallest step is a failure like any.
    CHECK(increment(0.05, {{Outcome::converges, false}}, {}).converged);
    nr = increment(0.05005, {{Outcome::singular, false}}, {{Outcome::converges, false}});
    CHECK(nr.converged);
    CHECK(nr.iterations == 3); // the singular attempt reports none
    REQUIRE(notes.size() == 2);
    CHECK(notes[1].find("singular") != std::string::npos);
    // Resolved without the remedy (engaged false): no hold.
    CHECK(lr.hold_left() == 0);
    // Both failing at the smallest step: the failure goes back to the stepper, which ends the
    // run there.
    nr = increment(0.0501, {{Outcome::fails, false}}, {{Outcome::fails, false}});
    CHECK_FALSE(nr.converged);
    CHECK(nr.iterations == 6);
    CHECK(lr.committed() == 0.05005);
}

TEST_CASE("LastResort: inside the stepper, a run that the primary would end at the smallest "
          "step goes on; resumed from its count, the hold goes on") {
    // The primary fails at every increment past lambda = 0.3, whatever the step; the fallback
    // converges and is engaged once, at the first.
    int fallback_calls = 0;
    int engaged_calls = 0;
    auto primary = [&](Counting&, Vector& q, double l) {
        solver::NewtonReport nr;
        nr.iterations = 2;
        nr.converged = l <= 0.3 + 1e-12;
        if (nr.converged) {
            q.setConstant(l);
        }
        nr.message = nr.converged ? "" : "cycles past 0.3";
        return nr;
    };
    auto fallback = [&](Counting&, Vector& q, double l) {
        ++fallback_calls;
        solver::NewtonReport nr;
        nr.iterations = 5;
        nr.converged = true;
        nr.blended_sets = engaged_calls++ == 0 ? 1 : 0;
        q.setConstant(l);
        return nr;
    };
    const auto engaged = [](const solver::NewtonReport& nr) { return nr.blended_sets > 0; };
    solver::SteppingOptions so;
    so.lambda_end = 1.0;
    so.initial_step = 0.1;
    so.max_step = 0.1;
    so.min_step = 0.01;
    so.cut = 0.5;
    Counting problem;
    Vector q = Vector::Zero(1);
    // Without the last resort the run ends at 0.3.
    {
        Vector q0 = q;
        const auto rep = solver::solve_incremental_with(
            problem, q0, 0.0, so, primary, [](const auto&, const Vector&) {});
        CHECK_FALSE(rep.completed);
        CHECK(rep.lambda == doctest::Approx(0.3));
    }
    solver::LastResort lr(primary, fallback, 0.0, solver::LastResortOptions{3}, engaged);
    auto step = [&](Counting& c, Vector& x, double l) { return lr.solve(c, x, l, so); };
    std::vector<int> holds;
    const auto rep = solver::solve_incremental_with(
        problem, q, 0.0, so, step,
        [&](const solver::IncrementRecord&, const Vector&) { holds.push_back(lr.hold_left()); });
    CHECK(rep.completed);
    CHECK(q[0] == doctest::Approx(1.0));
    // Past 0.3 the primary fails down to the smallest step once, the fallback resolves that
    // increment (engaged: hold 3), then takes the next three directly; after them the primary
    // fails to the smallest step at each increment and the fallback takes each, not engaged.
    REQUIRE(holds.size() >= 5);
    CHECK(holds[0] == 0);
    CHECK(holds[2] == 0);
    CHECK(holds[3] == 3);
    CHECK(holds[4] == 2);
    CHECK(fallback_calls >= 4);
    // A resumed run restores its count; a count above the hold is named.
    solver::LastResort resumed(primary, fallback, 0.5, solver::LastResortOptions{3}, engaged);
    resumed.restore(2);
    CHECK(resumed.hold_left() == 2);
    CHECK_THROWS_WITH_AS(resumed.restore(4), doctest::Contains("restored hold"), InvalidArgument);
    CHECK_THROWS_WITH_AS(
        (solver::LastResort(primary, fallback, 0.0, solver::LastResortOptions{-1}, engaged)),
        doctest::Contains("hold"), InvalidArgument);
}

TEST_SUITE_END();

} // namespace TANGLE_TEST_UNIT
