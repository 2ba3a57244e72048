#pragma once
/// @file
/// @brief An increment solver with a last resort: where the primary solver fails at the
/// smallest step, the increment is solved again by a fallback, which then keeps the next
/// increments for a while.
///
/// The shape of a remedy for what a cut of the step cannot fix. The stepper
/// (solve_incremental_with) retries a failed increment with a smaller step, down to
/// SteppingOptions::min_step, where the run ends. Some failures are not about the step: a
/// contact loop that cycles between two sets (the paper sample past 85 % compression) cycles at
/// every step. There, and only there, LastResort reverts the problem and hands the same
/// increment to the fallback (in the compression driver, the contact loop that blends the two
/// sets of a cycle: ContactLoopOptions::blend_cycles). Such a failure tends to come back at the
/// next increments, each one then paying for a failed attempt at the smallest step first, and
/// the step never growing (seed 4 at 79 %: 108 of 183 increments blended, median step 1.6e-5).
/// So after an increment the fallback resolved (the `engaged` predicate on its report: the
/// blend was used, not only tried) the next `hold` increments go to the fallback directly; one
/// it resolves within them starts the count again. solver::AdaptiveViscosity is the other
/// remedy of this kind (a raise at the smallest step, held for its own `hold`); it nests inside
/// either solver.

#include <tangle/core/error.hpp>
#include <tangle/solver/load_stepping.hpp>
#include <tangle/solver/newton.hpp>

#include <functional>
#include <string>
#include <utility>

namespace tangle::solver {

struct LastResortOptions {
    /// Converged increments after one the fallback resolved that go to the fallback directly
    /// (0: every increment tries the primary solver first).
    int hold = 10;
};

/// Primary, Fallback: increment solvers, step(problem, q, lambda) -> NewtonReport. Use
/// solve() as the increment solver of solve_incremental_with(): it needs the stepper's options
/// to tell where a failure is final, and it tracks the converged increments itself (each
/// converged increment is committed by the stepper).
template<class Primary, class Fallback>
class LastResort {
  public:
    /// True where the fallback's report shows the remedy was used (not merely available).
    using Engaged = std::function<bool(const NewtonReport&)>;
    /// Called before the fallback solves an increment the primary failed: (lambda, why).
    using Notify = std::function<void(double lambda, const std::string& why)>;

    /// @p committed_lambda: the load factor of the state the run starts (or resumes) from.
    LastResort(
        Primary primary,
        Fallback fallback,
        double committed_lambda,
        LastResortOptions opt,
        Engaged engaged,
        Notify notify = {})
        : m_primary(std::move(primary)), m_fallback(std::move(fallback)),
          m_committed(committed_lambda), m_opt(opt), m_engaged(std::move(engaged)),
          m_notify(std::move(notify)) {
        require(opt.hold >= 0, "LastResort: hold", opt.hold, ">= 0");
        require(
            static_cast<bool>(m_engaged), "LastResort: engaged predicate", "empty", "a callable");
    }

    /// Converged increments left that go to the fallback directly.
    int hold_left() const noexcept { return m_hold_left; }
    /// The load factor of the last converged increment (or of the start).
    double committed() const noexcept { return m_committed; }

    /// Restores a saved count (a resumed run).
    void restore(int hold_left) {
        require(
            hold_left >= 0 && hold_left <= m_opt.hold, "LastResort: restored hold", hold_left,
            "in [0, options.hold]");
        m_hold_left = hold_left;
    }

    /// Solves the increment to @p lambda: with the fallback while a hold lasts; otherwise with
    /// the primary solver, and where it fails and the stepper's next cut would be below
    /// opt.min_step, again from the same start with the fallback (the iterations of both
    /// counted). A singular tangent counts as a failure.
    template<class Problem>
        requires IncrementSolver<Primary, Problem> && IncrementSolver<Fallback, Problem>
    NewtonReport solve(Problem& problem, Vector& q, double lambda, const SteppingOptions& opt) {
        NewtonReport nr;
        if (m_hold_left > 0) {
            nr = attempt(m_fallback, problem, q, lambda);
        } else {
            const Vector start = q;
            nr = attempt(m_primary, problem, q, lambda);
            if (!nr.converged && opt.final_failure(lambda - m_committed)) {
                if (m_notify) {
                    m_notify(lambda, nr.message);
                }
                problem.revert();
                q = start;
                const int before = nr.iterations;
                nr = attempt(m_fallback, problem, q, lambda);
                nr.iterations += before;
            }
        }
        if (nr.converged) {
            m_committed = lambda;
            if (m_engaged(nr)) {
                m_hold_left = m_opt.hold;
            } else if (m_hold_left > 0) {
                --m_hold_left;
            }
        }
        return nr;
    }

  private:
    template<class Step, class Problem>
    static NewtonReport attempt(Step& step, Problem& problem, Vector& q, double lambda) {
        try {
            return step(problem, q, lambda);
        } catch (const SingularSystem& e) {
            NewtonReport nr;
            nr.message = e.what();
            return nr;
        }
    }

    Primary m_primary;
    Fallback m_fallback;
    double m_committed;
    LastResortOptions m_opt;
    Engaged m_engaged;
    Notify m_notify;
    int m_hold_left = 0;
};

} // namespace tangle::solver
