#pragma once
/// @file
/// @brief Incremental loading with adaptive increments: cut on failure, grow when easy.

#include <tangle/core/error.hpp>
#include <tangle/solver/concepts.hpp>
#include <tangle/solver/newton.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <concepts>
#include <string>
#include <utility>
#include <vector>

namespace tangle::solver {

/// Settings of solve_incremental().
struct SteppingOptions {
    double lambda_end = 1.0;
    double initial_step = 0.1;
    double min_step = 1e-6;
    double max_step = 1.0;
    /// Step growth after an increment that took at most easy_iterations Newton iterations.
    double growth = 1.5;
    int easy_iterations = 5;
    /// Step cut after a failed increment.
    double cut = 0.5;
    int max_increments = 100000;
    /// Start each increment from the secant extrapolation of the last two converged states
    /// (from the last converged state where that extrapolation inverts an element,
    /// AdmissibleProblem, and after a snap, max_slide).
    bool extrapolate = true;
    /// A converged increment is accepted only when, assembled afresh, its out-of-balance
    /// ||r|| is at most equilibrium_tolerance x its force scale F (NewtonOptions; the larger of
    /// the solver's F and the problem's at that state), or within the solver's round-off floor,
    /// and no element of it is inverted (AdmissibleProblem); otherwise it is cut. The solvers'
    /// own criteria are tighter: this is what the stepper guarantees of every accepted state.
    double equilibrium_tolerance = 1e-4;
    /// Contact-aware steps (solvers that report NewtonReport::contact_slide, contact_change):
    ///  - an increment along which a loaded contact slid by more than max_slide contact steps
    ///    is redone with a cut step (unless that would go below min_step): the friction
    ///    history follows the material only within a few contact steps, and the path of the
    ///    friction forces is resolved only by increments that slide less than a contact step.
    ///    A slide that does not shrink with the cut step (a snap: a fibre squeezed out or
    ///    rolled, as far at any step) is accepted at the second attempt, one at a step that
    ///    cannot be cut at the first, and the next increment starts from the state after it
    ///    (IncrementRecord::snap);
    ///  - after an increment in which pairs that carry more than max_contact_change of the
    ///    contact force opened or closed, the step is cut;
    ///  - the step grows only when both stayed below half their bound.
    double max_slide = 1.0;
    double max_contact_change = 0.25;
    /// Set (from a signal handler, another thread) to end the run after the next converged
    /// increment, as after max_increments: the state and SteppingState are those of that
    /// increment, from which a resumed run continues (SteppingReport::interrupted). Null: never.
    const std::atomic<bool>* stop = nullptr;
    /// Load factors where the path of the loading turns (a face that stops and comes back):
    /// no increment steps over one (the step is shortened to land on it), and the increment
    /// that leaves one starts from the converged state, not from the secant through the turn.
    std::vector<double> breakpoints;

    /// A failure of an increment of size h is final: the cut step would be below min_step
    /// (solve_incremental_with ends the run there).
    bool final_failure(double h) const noexcept { return h * cut < min_step; }
};

/// One converged increment.
struct IncrementRecord {
    int index = 0;
    double lambda = 0;
    double step = 0;
    int iterations = 0;
    int cuts = 0;            ///< failed attempts before this one converged
    int contact_sets = 0;    ///< contact loop A iterations (0 without contact)
    int normal_updates = 0;  ///< contact loop B iterations
    int penalty_updates = 0; ///< zone penalties raised
    int newton_solves = 0;
    int travel_updates = 0; ///< contact sets rebuilt where Newton travelled (max_travel)
    double residual = 0;
    double force_scale = 0;    ///< F of the accepted state (SteppingOptions)
    double out_of_balance = 0; ///< residual / force_scale
    double contact_slide = 0;  ///< NewtonReport::contact_slide
    double contact_change = 0; ///< NewtonReport::contact_change
    /// A snap: a slide beyond max_slide that did not shrink with a cut step, or at a step that
    /// cannot be cut (SteppingOptions::final_failure()), accepted; the next increment starts
    /// from this state, not from the secant through the jump.
    bool snap = false;
    double seconds = 0; ///< wall time of the increment, failed attempts included
};

/// Outcome of solve_incremental().
struct SteppingReport {
    bool completed = false;
    bool interrupted = false; ///< ended by SteppingOptions::stop after a converged increment
    double lambda = 0;
    int total_iterations = 0; ///< over the accepted attempts
    /// Newton iterations of the attempts that were cut and redone (not in total_iterations).
    int discarded_iterations = 0;
    int snaps = 0; ///< accepted increments that were snaps (IncrementRecord::snap)
    double largest_out_of_balance = 0; ///< over the accepted increments
    std::vector<IncrementRecord> increments;
    /// Why the last attempt of the increment that ended the run failed (none when completed or
    /// stopped at max_increments).
    Failure failure = Failure::none;
    std::string message;
    /// The increment that ended the run (not completed, not stopped): its target lambda, its
    /// last step, and why its last attempt failed (the solver's words).
    double failed_target = 0;
    double failed_step = 0;
    std::string failed_reason;
};

/// Where an incremental run stands between two increments: enough to continue it exactly
/// (checkpoints). solve_incremental_with() updates it after every converged increment.
struct SteppingState {
    double step = 0;   ///< next step (0: SteppingOptions::initial_step)
    Vector q_previous; ///< converged state before the last one (extrapolation)
    double lambda_previous = 0;
    bool have_previous = false;
    int increments = 0; ///< converged increments so far (the next one gets increments + 1)
    /// Commit the starting state before the first increment (false when the problem's history
    /// was restored from a checkpoint).
    bool commit_start = true;
};

/// A solver of one increment: step(problem, q, lambda) moves q to equilibrium at lambda and
/// says how it went. Models: newton_solve (solve_incremental below), solve_contact_step.
template<class S, class Problem>
concept IncrementSolver = requires(S& s, Problem& p, Vector& q, double lambda) {
    { s(p, q, lambda) } -> std::same_as<NewtonReport>;
};

namespace detail {

inline void check_stepping_options(const SteppingOptions& opt) {
    require(
        opt.initial_step > 0 && opt.min_step > 0 && opt.max_step >= opt.min_step,
        "solve_incremental: steps (initial, min, max)", opt.initial_step,
        "initial > 0, min > 0, max >= min");
    require(opt.cut > 0 && opt.cut < 1, "solve_incremental: cut factor", opt.cut, "in (0, 1)");
    require(
        opt.equilibrium_tolerance > 0, "solve_incremental: equilibrium tolerance",
        opt.equilibrium_tolerance, "> 0");
    require(
        opt.max_slide > 0 && opt.max_contact_change > 0,
        "solve_incremental: max_slide, max_contact_change",
        tangle::detail::concat(opt.max_slide, ", ", opt.max_contact_change), "> 0");
}

/// The next increment from lambda: its step (the planned one, shortened to land on the next
/// breakpoint), and whether lambda is on a breakpoint (a turn of the path).
struct PlannedIncrement {
    double planned = 0;
    double h = 0;
    bool at_turn = false;
};

inline PlannedIncrement plan_increment(const SteppingOptions& opt, double lambda, double step) {
    PlannedIncrement p;
    p.planned = std::min(step, opt.lambda_end - lambda);
    p.h = p.planned;
    const double at = 1e-12 * std::max(1.0, std::abs(opt.lambda_end));
    for (const double b : opt.breakpoints) {
        if (b > lambda + at && b < lambda + p.h) {
            p.h = b - lambda;
        }
        p.at_turn = p.at_turn || std::abs(b - lambda) <= at;
    }
    return p;
}

/// The step after a converged increment of step h: cut after a large change of the contact
/// force, grown after an easy one, kept otherwise; a step shortened only to land on a turn
/// goes back to the planned one.
inline double
next_step(const SteppingOptions& opt, const NewtonReport& nr, double h, double planned) {
    double step = h;
    if (nr.contact_change > opt.max_contact_change) {
        step = std::max(h * opt.cut, opt.min_step);
    } else if (
        nr.iterations <= opt.easy_iterations && nr.contact_slide <= 0.5 * opt.max_slide
        && nr.contact_change <= 0.5 * opt.max_contact_change) {
        step = std::min(h * opt.growth, opt.max_step);
    }
    if (h < planned && step >= h) {
        step = std::max(step, planned); // shortened to land on a turn, not for its difficulty
    }
    return step;
}

/// The record of a converged increment.
inline IncrementRecord increment_record(
    int index,
    double lambda,
    double h,
    int cuts,
    const NewtonReport& nr,
    double scale,
    double balance) {
    IncrementRecord rec;
    rec.index = index;
    rec.lambda = lambda;
    rec.step = h;
    rec.iterations = nr.iterations;
    rec.cuts = cuts;
    rec.residual = nr.residual;
    rec.contact_sets = nr.contact_sets;
    rec.normal_updates = nr.normal_updates;
    rec.penalty_updates = nr.penalty_updates;
    rec.newton_solves = nr.newton_solves;
    rec.travel_updates = nr.travel_updates;
    rec.force_scale = scale;
    rec.out_of_balance = balance;
    rec.contact_slide = nr.contact_slide;
    rec.contact_change = nr.contact_change;
    return rec;
}

/// Whether a converged solve is acceptable: the state assembled afresh, in balance against
/// the forces present there (scale, balance: the force scale and |r| / scale), no element
/// inverted. On refusal nr.failure and why say what failed.
template<StaticProblem Problem>
bool acceptable(
    Problem& problem,
    const Vector& trial,
    double target,
    const SteppingOptions& opt,
    NewtonReport& nr,
    std::string& why,
    double& scale,
    double& balance) {
    problem.assemble(trial, target, false);
    const double res = problem.residual().norm();
    scale = nr.force_scale;
    if constexpr (ForceScaledProblem<Problem>) {
        scale = std::max(scale, static_cast<double>(problem.force_scale()));
    }
    if (!(scale > 0)) {
        scale = std::max(res, 1e-300);
    }
    balance = res / scale;
    if (!(res <= std::max(opt.equilibrium_tolerance * scale, nr.roundoff))) {
        nr.failure = Failure::out_of_balance;
        why = tangle::detail::concat(
            "out of balance: |r| = ", res, " > ", opt.equilibrium_tolerance, " x the force scale ",
            scale);
        return false;
    }
    if constexpr (AdmissibleProblem<Problem>) {
        if (std::string bad = problem.inadmissibility(trial, target); !bad.empty()) {
            nr.failure = Failure::inverted;
            why = tangle::detail::concat("inverted element: ", bad);
            return false;
        }
    }
    return true;
}

} // namespace detail

/// Drives lambda from its current value to opt.lambda_end, each increment solved by @p step
/// (Newton, or the contact loop around it). After each converged increment the problem's
/// history is committed and on_increment(record, q) is called (progress lines, output written as
/// the run goes). A failed increment (no convergence, singular tangent) is retried from the last
/// converged state with a cut step; below opt.min_step the run stops cleanly with completed =
/// false, q and the problem at the last converged state.
template<StaticProblem Problem, class Step, class OnIncrement>
    requires IncrementSolver<Step, Problem>
SteppingReport solve_incremental_with(
    Problem& problem,
    Vector& q,
    double lambda0,
    const SteppingOptions& opt,
    Step&& solve_step,
    OnIncrement&& on_increment,
    SteppingState& state) {
    detail::check_stepping_options(opt);
    using clock = std::chrono::steady_clock;
    SteppingReport rep;
    double lambda = lambda0;
    double step = std::min(state.step > 0 ? state.step : opt.initial_step, opt.max_step);
    Vector& q_prev = state.q_previous;
    double& lambda_prev = state.lambda_previous;
    bool& have_prev = state.have_previous;
    if (!have_prev) {
        q_prev = q;
        lambda_prev = lambda;
    }
    int cuts = 0;
    double slide_redone = 0; // slide of the attempt last redone for max_slide (this increment)
    auto t_start = clock::now();
    Vector trial;
    // The start is a converged state: history terms measure their first increment from it.
    if (state.commit_start) {
        problem.commit(q, lambda);
    }
    while (lambda < opt.lambda_end - 1e-14 * std::max(1.0, std::abs(opt.lambda_end))) {
        if (static_cast<int>(rep.increments.size()) >= opt.max_increments) {
            rep.message = "maximum number of increments reached";
            break;
        }
        const detail::PlannedIncrement plan = detail::plan_increment(opt, lambda, step);
        const double h = plan.h;
        const double target = lambda + h;
        trial = q;
        if (opt.extrapolate && have_prev && lambda > lambda_prev && !plan.at_turn) {
            trial += (q - q_prev) * (h / (lambda - lambda_prev));
            // A predictor that inverts an element predicts nothing (the path turned, or stopped
            // at the boundary of admissibility, where a secant through the last two states
            // leaves it at any step): the increment starts from the converged state.
            if constexpr (AdmissibleProblem<Problem>) {
                if (!problem.inadmissibility(trial, target).empty()) {
                    trial = q;
                }
            }
        }
        NewtonReport nr;
        bool ok = false;
        std::string why;
        try {
            nr = solve_step(problem, trial, target);
            ok = nr.converged;
            why = nr.message;
        } catch (const SingularSystem& e) {
            ok = false;
            nr.failure = Failure::singular;
            why = e.what();
        }
        double scale = 0;
        double balance = 0;
        bool snapped = false;
        if (ok) {
            // The state as the stepper accepts it: assembled afresh, measured against the
            // forces present there, no element inverted.
            ok = detail::acceptable(problem, trial, target, opt, nr, why, scale, balance);
            // A slide beyond the bound that a shorter step would shorten: not a failure, the
            // increment is redone shorter. One that did not shrink with the last cut (to
            // 3/4 of it or less), or one at a step that cannot be cut, is a snap, whose slide
            // no step resolves: accepted.
            const bool snap = (slide_redone > 0 && nr.contact_slide > 0.75 * slide_redone)
                              || opt.final_failure(h);
            if (ok && nr.contact_slide > opt.max_slide && !snap) {
                problem.revert();
                rep.discarded_iterations += nr.iterations;
                ++cuts;
                slide_redone = nr.contact_slide;
                step = h * opt.cut;
                continue;
            }
            snapped = ok && snap && nr.contact_slide > opt.max_slide;
        }
        if (!ok) {
            problem.revert();
            rep.discarded_iterations += nr.iterations;
            ++cuts;
            step = h * opt.cut;
            if (opt.final_failure(h)) {
                rep.failure = nr.failure;
                rep.failed_target = target;
                rep.failed_step = h;
                rep.failed_reason = why;
                rep.message = tangle::detail::concat(
                    "increment to lambda = ", target, " failed (", why, ") with step ", h,
                    " and the next step would be below the minimum ", opt.min_step);
                break;
            }
            continue;
        }
        // After a snap the path jumped: a secant through the jump is no tangent of the path
        // and would predict the jump again at the next step. The next increment starts from
        // this state, as the one that leaves a turn (the checkpoint keeps it, resume is exact).
        q_prev = snapped ? trial : q;
        lambda_prev = snapped ? target : lambda;
        have_prev = true;
        q = trial;
        lambda = target;
        problem.commit(q, lambda);
        IncrementRecord rec =
            detail::increment_record(++state.increments, lambda, h, cuts, nr, scale, balance);
        rec.snap = snapped;
        rep.snaps += snapped ? 1 : 0;
        rep.largest_out_of_balance = std::max(rep.largest_out_of_balance, balance);
        const auto now = clock::now();
        rec.seconds = std::chrono::duration<double>(now - t_start).count();
        t_start = now;
        rep.total_iterations += nr.iterations;
        rep.increments.push_back(rec);
        cuts = 0;
        slide_redone = 0;
        step = detail::next_step(opt, nr, h, plan.planned);
        state.step = step;
        on_increment(rec, static_cast<const Vector&>(q));
        if (opt.stop != nullptr && opt.stop->load(std::memory_order_relaxed)
            && lambda < opt.lambda_end - 1e-14 * std::max(1.0, std::abs(opt.lambda_end))) {
            rep.interrupted = true;
            rep.message = "stopped on request";
            break;
        }
    }
    rep.lambda = lambda;
    rep.completed = lambda >= opt.lambda_end - 1e-14 * std::max(1.0, std::abs(opt.lambda_end));
    return rep;
}

/// solve_incremental_with() from a fresh start.
template<StaticProblem Problem, class Step, class OnIncrement>
    requires IncrementSolver<Step, Problem>
SteppingReport solve_incremental_with(
    Problem& problem,
    Vector& q,
    double lambda0,
    const SteppingOptions& opt,
    Step&& solve_step,
    OnIncrement&& on_increment) {
    SteppingState state;
    return solve_incremental_with(
        problem, q, lambda0, opt, std::forward<Step>(solve_step),
        std::forward<OnIncrement>(on_increment), state);
}

/// solve_incremental_with() with each increment solved by newton_solve().
template<StaticProblem Problem, LinearSolver L, class OnIncrement>
SteppingReport solve_incremental(
    Problem& problem,
    Vector& q,
    double lambda0,
    Factorization<L>& linear,
    const SteppingOptions& opt,
    const NewtonOptions& newton,
    OnIncrement&& on_increment) {
    return solve_incremental_with(
        problem, q, lambda0, opt,
        [&](Problem& p, Vector& x, double l) { return newton_solve(p, x, l, linear, newton); },
        std::forward<OnIncrement>(on_increment));
}

} // namespace tangle::solver
