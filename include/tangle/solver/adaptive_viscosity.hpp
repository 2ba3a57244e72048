#pragma once
/// @file
/// @brief Adaptive viscous regularisation of a quasi-static path: an increment that fails at
/// the smallest step is retried with a stiffer dashpot, which is lowered again once the path
/// is smooth.
///
/// Past a limit point (a snap: a fibre sliding off another, a buckling) the quasi-static path
/// has no equilibrium near the last one and the stepper cuts its step down to the minimum in
/// vain. The viscous forces c m (q - q_ref) / dt of assembly::ViscousRegularization add
/// c m / dt to the tangent's diagonal: with c large enough it is positive definite whatever the
/// negative stiffness of the snap, and the increment is one backward-Euler step of a gradient
/// flow, which always has a solution near the last state. The snap then runs over a few
/// increments and its released energy goes into the dissipated work (reported by the term).
/// AdaptiveViscosity raises c by a factor (10) only when an increment fails at the smallest
/// step, and lowers it by the same factor after `hold` converged increments in a row without a
/// cut of the step (a cut restarts the count: the path is not smooth yet at that level), back
/// to the base value: the path stays quasi-static (viscous forces small against the loads) away
/// from snaps. Counting every converged increment instead lowered the level in the middle of
/// a run of snaps: past 87 % compression of the paper sample, increments fell back to the
/// smallest step within a few increments of every lowering.
///
/// A driver may also lower the level at once when the viscous forces grow too large against its
/// loads (lower_for_imbalance). In a run of snaps that rule and the raises can alternate at
/// every increment: the lowered level fails at the smallest step, the raised one converges over
/// the limit again, and every increment pays for a failed attempt. Where a level left by
/// lower_for_imbalance fails at the smallest step on the very next increment, that rule is
/// suspended for `hold` converged increments (the raised level's increments are over the limit
/// either way). Where that comes back after every suspension (seed 2 of the paper sample past
/// 84 %: 71 lowerings to 1e-7 in 600 increments, each failing at the smallest step on the next
/// increment, about a fifth of the wall time), the suspension doubles at each failure in a row,
/// `backoff` times at most; a lowering whose level converges resets the count.

#include <tangle/assembly/viscous_regularization.hpp>
#include <tangle/core/error.hpp>
#include <tangle/solver/load_stepping.hpp>
#include <tangle/solver/newton.hpp>

#include <algorithm>
#include <cmath>
#include <functional>
#include <string>
#include <utility>

namespace tangle::solver {

struct AdaptiveViscosityOptions {
    int raises = 2; ///< most raises above the base coefficient (0: never raised)
    /// Converged increments in a row at a raised level, without a failed attempt (a cut of the
    /// step) between them, before the level is lowered.
    int hold = 10;
    double factor = 10; ///< each raise multiplies c by it, each lowering divides
    /// The k-th failure in a row of a level left by lower_for_imbalance() suspends the rule for
    /// hold 2^min(k - 1, backoff) converged increments (0: always hold).
    int backoff = 0;
};

/// Drives the coefficient of a ViscousRegularization term that lives in the solved problem.
/// Use solve() as the increment solver of solve_incremental_with() around any other one
/// (solve_contact_step, newton_solve), and record level() in the increment callback.
class AdaptiveViscosity {
  public:
    /// Called when the level changes: (lambda of the increment, new coefficient, why).
    using Notify = std::function<void(double lambda, double coefficient, const std::string& why)>;

    /// @p term the problem's viscous term, built with its base coefficient (> 0).
    AdaptiveViscosity(
        assembly::ViscousRegularization& term,
        AdaptiveViscosityOptions opt = {},
        Notify notify = {})
        : m_term(&term), m_opt(opt), m_base(term.coefficient()), m_notify(std::move(notify)) {
        require(
            m_base > 0, "AdaptiveViscosity: base coefficient of the term", m_base,
            "> 0 (a term built with c = 0 has nothing to adapt)");
        require(opt.raises >= 0, "AdaptiveViscosity: raises", opt.raises, ">= 0");
        require(opt.hold >= 1, "AdaptiveViscosity: hold", opt.hold, ">= 1");
        require(
            std::isfinite(opt.factor) && opt.factor > 1, "AdaptiveViscosity: factor", opt.factor,
            "> 1");
        require(
            opt.backoff >= 0 && opt.backoff <= 20, "AdaptiveViscosity: backoff (doublings)",
            opt.backoff, "in [0, 20]");
    }

    double base() const noexcept { return m_base; }
    /// The coefficient of the increment being (or last) solved.
    double level() const noexcept { return m_term->coefficient(); }
    /// Raises in effect (0: the base level).
    int raised() const noexcept { return m_raised; }
    /// Converged increments in a row, without a cut, at the current raised level.
    int at_level() const noexcept { return m_at_level; }
    /// Converged increments left during which lower_for_imbalance() does not lower.
    int suspended() const noexcept { return m_suspended; }
    /// The last increment's level was left by lower_for_imbalance().
    bool lowered_for_imbalance() const noexcept { return m_imbalance_lowered; }
    /// Levels left by lower_for_imbalance() that failed at once, in a row (the doublings of the
    /// next suspension, up to options.backoff).
    int failed_lowerings() const noexcept { return m_failed_lowerings; }
    /// The suspension the next failure of a lowered level would start.
    int next_suspension() const noexcept {
        return m_opt.hold << std::min(m_failed_lowerings, m_opt.backoff);
    }

    /// Restores a saved state (a resumed run): the level as a number of raises, the count, and
    /// the state of the imbalance rule.
    void restore(
        int raised,
        int at_level,
        int suspended = 0,
        bool lowered_for_imbalance = false,
        int failed_lowerings = 0) {
        require(
            raised >= 0 && raised <= m_opt.raises, "AdaptiveViscosity: restored raises", raised,
            "in [0, options.raises]");
        require(at_level >= 0, "AdaptiveViscosity: restored count", at_level, ">= 0");
        require(
            suspended >= 0 && suspended <= (m_opt.hold << m_opt.backoff),
            "AdaptiveViscosity: restored suspension", suspended,
            "in [0, options.hold 2^options.backoff]");
        require(
            failed_lowerings >= 0, "AdaptiveViscosity: restored failed lowerings", failed_lowerings,
            ">= 0");
        m_failed_lowerings = failed_lowerings;
        m_raised = raised;
        m_at_level = at_level;
        m_suspended = suspended;
        m_imbalance_lowered = lowered_for_imbalance;
        m_term->set_coefficient(m_base * std::pow(m_opt.factor, raised));
    }

    /// Lowers a raised level by one factor now (between increments: a driver that finds the
    /// viscous forces too large against its loads), restarting the count; false at the base.
    bool lower(double lambda, const std::string& why) {
        if (m_raised == 0) {
            return false;
        }
        --m_raised;
        m_at_level = 0;
        m_term->set_coefficient(m_base * std::pow(m_opt.factor, m_raised));
        if (m_notify) {
            m_notify(lambda, level(), why);
        }
        return true;
    }

    /// lower() for a driver's imbalance rule (its viscous forces too large against its loads),
    /// between increments, unless the rule is suspended (suspended() > 0). false: not lowered.
    bool lower_for_imbalance(double lambda, const std::string& why) {
        if (m_suspended > 0 || !lower(lambda, why)) {
            return false;
        }
        m_imbalance_lowered = true;
        return true;
    }

    /// Solves the increment to @p lambda with @p step (an IncrementSolver); where it fails and
    /// the stepper's next cut would be below opt.min_step, raises the coefficient and solves
    /// again from the same start, while raises are left. A level due to be lowered is lowered
    /// first (after the last increment's commit, which dissipated at the old one).
    template<class Problem, class Step>
        requires IncrementSolver<Step, Problem>
    NewtonReport
    solve(Step& step, Problem& problem, Vector& q, double lambda, const SteppingOptions& opt) {
        if (m_raised > 0 && m_at_level >= m_opt.hold) {
            lower(
                lambda,
                tangle::detail::concat(m_opt.hold, " converged increments at the level above"));
        }
        const double h = lambda - m_term->committed_lambda();
        const Vector start = q;
        int failed_iterations = 0;
        // The first increment at a level the imbalance rule left (retries after a cut of the
        // step included, until one converges).
        const bool after_imbalance = m_imbalance_lowered;
        bool suspended_here = false;
        for (;;) {
            NewtonReport nr;
            try {
                nr = step(problem, q, lambda);
            } catch (const SingularSystem& e) {
                nr = NewtonReport{};
                nr.message = e.what();
            }
            if (nr.converged) {
                nr.iterations += failed_iterations;
                if (m_raised > 0) {
                    ++m_at_level;
                }
                m_imbalance_lowered = false;
                if (after_imbalance && !suspended_here) {
                    m_failed_lowerings = 0;
                }
                if (m_suspended > 0 && !suspended_here) {
                    --m_suspended;
                }
                return nr;
            }
            if (!opt.final_failure(h) || m_raised >= m_opt.raises) {
                // The stepper cuts: the path is not smooth yet at this level, which is held
                // for `hold` converged increments from here.
                m_at_level = 0;
                return nr;
            }
            failed_iterations += nr.iterations;
            problem.revert();
            ++m_raised;
            m_at_level = 0;
            m_term->set_coefficient(m_base * std::pow(m_opt.factor, m_raised));
            const bool suspend = after_imbalance && !suspended_here;
            if (suspend) {
                m_suspended = next_suspension();
                ++m_failed_lowerings;
                suspended_here = true;
            }
            if (m_notify) {
                m_notify(
                    lambda, level(),
                    tangle::detail::concat(
                        "failed at the smallest step: ", nr.message,
                        suspend ? tangle::detail::concat(
                            "; the imbalance rule, which lowered it on the increment "
                            "before, is suspended for ",
                            m_suspended, " increments")
                                : std::string()));
            }
            q = start;
        }
    }

  private:
    assembly::ViscousRegularization* m_term;
    AdaptiveViscosityOptions m_opt;
    double m_base;
    Notify m_notify;
    int m_raised = 0;
    int m_at_level = 0;
    int m_suspended = 0;
    int m_failed_lowerings = 0;
    bool m_imbalance_lowered = false;
};

} // namespace tangle::solver
