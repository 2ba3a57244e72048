#pragma once
/// @file
/// @brief Newton-Raphson with a line search on the directional derivative of the residual.

#include <tangle/core/error.hpp>
#include <tangle/solver/concepts.hpp>
#include <tangle/solver/linear_solvers.hpp>

#include <algorithm>
#include <cmath>
#include <functional>
#include <iostream>
#include <limits>
#include <ostream>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace tangle::solver {

/// Version of the problem's sparsity pattern (0 if it does not say).
template<class P>
std::size_t problem_pattern_version(const P& p) {
    if constexpr (requires { p.system().pattern_version(); }) {
        return p.system().pattern_version();
    } else {
        return 0;
    }
}

/// Settings of newton_solve().
struct NewtonOptions {
    int max_iterations = 30;
    /// The equilibrium criterion, the one every solver level measures against (newton_solve,
    /// solve_contact_step, solve_incremental_with). With F the force scale of the iterate:
    ///
    ///     F = max(force_scale, problem.force_scale())      (solver::ForceScaledProblem)
    ///
    /// the forces present at that state (reactions at prescribed DOFs, applied loads, contact
    /// forces; assembly::Model::force_scale()), never the out-of-balance the solve started
    /// from, an iterate has converged when
    ///  - residual: ||r|| <= residual_tolerance * F, or ||r|| is below the round-off floor
    ///    roundoff_factor * eps * max|K_ii| * max(1, ||q_0||_inf);
    ///  - energy of the correction: |du . r| <= energy_tolerance * F * L, du the last step
    ///    and L = length_scale (0: the largest |q_i| of the start, the size of the structure):
    ///    the last correction does less work than a force of residual_tolerance F would over
    ///    energy_tolerance / residual_tolerance of the size.
    /// So an increment that starts far from equilibrium (a large step, a change of direction of
    /// the drive) is solved as accurately as one that starts close. A problem that does not
    /// know its forces (not ForceScaledProblem), or knows none (F = 0: no support reacts, no
    /// load, no contact), is measured against the larger of force_scale and ||r_0||.
    double residual_tolerance = 1e-9;
    /// Floor of the force scale F (an absolute force: e.g. a small fraction of E r^2 for
    /// fibres of radius r), below which forces are not resolved.
    double force_scale = 0.0;
    double energy_tolerance = 1e-16;
    double length_scale = 0.0;
    double roundoff_factor = 1e3;
    /// Line search (Crisfield / Matthies-Strang): accept a step length alpha when
    /// |du . r(q + alpha du)| <= line_search_ratio |du . r(q)|; otherwise regula falsi on alpha.
    bool line_search = true;
    double line_search_ratio = 0.8;
    int line_search_max = 6;
    double min_step = 0.05;
    /// Levenberg-Marquardt damping (pseudo-transient continuation): the step solves
    /// (K + mu diag|K|) du = -r, mu starting at this value and following the residual
    /// (mu_{k+1} = mu_k min((||r_{k+1}|| / ||r_k||)^2, 0.3) when it falls, times the ratio (at
    /// most 4) when it grows; switched off below 1e-10), so the converged state
    /// is the undamped equilibrium. It keeps a nearly singular tangent (slender fibres held by
    /// few supports, whose softest modes are a million times softer than their stretching) from
    /// throwing the iterate along those modes. The damping also acts as a trust region on the
    /// energy, so that the solve ends at a stable equilibrium, never at an unstable one that
    /// plain Newton would jump to where the tangent has a negative mode (a fibre squeezed out
    /// sideways, a section rolling on a face):
    ///  - a step that climbs (du . r > 0), or a damped tangent that is singular, is not taken:
    ///    mu grows tenfold (at least to this value) and the step is solved again;
    ///  - a step along which du . r keeps its sign and does not shrink (by line_search_ratio)
    ///    lowers the energy all along it: taken in full, and mu lowered tenfold, so that the
    ///    solve follows the mode as far as the force that drives it is unresisted (a snap);
    ///  - a step along which the line search finds no length that lowers |du . r| below its
    ///    value at the iterate is not taken either (mu tenfold): the linear model does not hold
    ///    along it.
    /// Each rejection counts as an iteration (NewtonReport::rejected_steps, descent_steps).
    /// 0: plain Newton, every step taken.
    double damping = 0;
    /// Largest travel of the iterate from the start of the solve, measured by `travel`: each
    /// step is shortened to at most max_travel, and the solve stops (NewtonReport::travelled,
    /// not converged) once the iterate has travelled further, at that iterate. A term whose
    /// quantities hold only near the configuration they were built at (contact elements built
    /// from a detection whose reach is a fraction of a radius) is then rebuilt by the caller
    /// (solve_contact_step) before Newton goes on: a fibre that slides or rolls a long way in
    /// one increment (a snap) does not pass through fibres the contact set does not hold.
    /// 0: no limit.
    double max_travel = 0;
    /// Measure of a change of q for max_travel (empty: the largest |dq_i|).
    std::function<double(const Vector&)> travel;
    /// Give up when ||r|| exceeds this factor times ||r_0||.
    double divergence_factor = 1e8;
    /// Print one line per iteration (residual, energy ratio, step length) to std::clog.
    bool verbose = false;
};

/// Travel measure for NewtonOptions::travel: the largest w_i |dq_i| over a set of unknowns,
/// w_i = weights[i] (all 1 when weights is empty). With the position DOFs of the fibres at
/// weight 1 and their section vectors at the fibre radius (assembly::ElasticFibres::
/// surface_travel), it bounds how far a point of a section outline moved, component by
/// component.
struct MaxAbsOver {
    std::vector<Index> indices;
    std::vector<double> weights;
    double operator()(const Vector& dq) const {
        double m = 0;
        if (weights.empty()) {
            for (const Index i : indices) {
                m = std::max(m, std::abs(dq[i]));
            }
        } else {
            for (std::size_t k = 0; k < indices.size(); ++k) {
                m = std::max(m, weights[k] * std::abs(dq[indices[k]]));
            }
        }
        return m;
    }
};

/// Why a solve (newton_solve, solve_contact_step) or an increment did not converge.
enum class Failure : unsigned char {
    none,               ///< converged
    not_converged,      ///< Newton's iterations ran out
    non_finite,         ///< a residual was not finite
    diverged,           ///< the residual exceeded NewtonOptions::divergence_factor x its start
    singular,           ///< a tangent could not be factorised (SingularSystem)
    travelled,          ///< stopped at NewtonOptions::max_travel (the caller rebuilds, goes on)
    travel_budget,      ///< more than ContactLoopOptions::max_travel_updates travels
    normals_unsettled,  ///< loop B spent its budget
    elements_unsettled, ///< loop A spent its budget
    refused,            ///< converged, but the caller refused the state (an audit failed)
    inverted,           ///< an element inverted (AdmissibleProblem) and no step avoided it
    out_of_balance,     ///< converged by the solver's criteria, but not by the stepper's
};

/// Name of a failure, for messages and records.
constexpr const char* failure_name(Failure f) noexcept {
    switch (f) {
    case Failure::none:
        return "none";
    case Failure::not_converged:
        return "not converged";
    case Failure::non_finite:
        return "non-finite residual";
    case Failure::diverged:
        return "diverged";
    case Failure::singular:
        return "singular tangent";
    case Failure::travelled:
        return "travelled";
    case Failure::travel_budget:
        return "travel budget spent";
    case Failure::normals_unsettled:
        return "normals unsettled";
    case Failure::elements_unsettled:
        return "contact elements unsettled";
    case Failure::refused:
        return "state refused";
    case Failure::inverted:
        return "inverted element";
    case Failure::out_of_balance:
        return "out of balance";
    }
    return "unknown";
}

/// Outcome of newton_solve().
struct NewtonReport {
    bool converged = false;
    int iterations = 0;
    double residual = 0;          ///< final ||r||
    double residual0 = 0;         ///< initial ||r||
    double correction_energy = 0; ///< final |du . r| (NewtonOptions::energy_tolerance)
    int line_searches = 0;        ///< iterations that shortened the step
    int rejected_steps = 0;       ///< damped steps not taken (NewtonOptions::damping)
    int descent_steps = 0; ///< damped steps taken in full along a descent (NewtonOptions::damping)
    /// The solve stopped at NewtonOptions::max_travel from its start (not converged).
    bool travelled = false;
    /// Contact sets rebuilt after a Newton solve travelled (solve_contact_step).
    int travel_updates = 0;
    double tolerance = 0;   ///< the residual threshold the solve converged to
    double force_scale = 0; ///< F of the final iterate (NewtonOptions)
    double roundoff = 0;    ///< the round-off floor of the residual
    // Levels of the contact loop (solve_contact_step), zero for a plain Newton solve.
    int contact_sets = 0;    ///< loop A: contact elements rebuilt
    int normal_updates = 0;  ///< loop B: normal directions recomputed
    int penalty_updates = 0; ///< zones whose penalty was raised
    int newton_solves = 0;   ///< Newton solves of the increment
    /// How the contact moved over the increment (contact::ContactMotion of every contact term
    /// that tells, the largest): slide in contact steps, share of the force in opened or
    /// closed pairs. SteppingOptions::max_slide and max_contact_change act on them.
    double contact_slide = 0;
    double contact_change = 0;
    Failure failure = Failure::none; ///< why it did not converge (none when it did)
    std::string message;
};

/// The default after-step hook of newton_solve(): nothing changes between iterations.
struct NoAfterStep {
    void operator()(const Vector& /*q*/) const noexcept {}
};

namespace detail {

/// The largest |K_ii|.
inline double largest_diagonal(const SparseMatrix& k) {
    double kmax = 0;
    for (Index i = 0; i < k.outerSize(); ++i) {
        kmax = std::max(kmax, std::abs(k.coeff(i, i)));
    }
    return kmax;
}

/// du = -K^-1 r, K damped by mu diag|K| (NewtonOptions::damping) when mu > 1e-10. False when the
/// damped tangent is singular and a stiffer damping may help; a singular tangent without
/// damping, or at the largest damping, throws SingularSystem.
template<LinearSolver L>
bool damped_solve(
    Factorization<L>& linear,
    const SparseMatrix& k,
    double mu,
    const NewtonOptions& opt,
    std::size_t pattern_version,
    const Vector& r,
    SparseMatrix& damped,
    Vector& du) {
    try {
        if (mu > 1e-10) {
            damped = k;
            for (Index i = 0; i < damped.outerSize(); ++i) {
                double& kii = damped.coeffRef(i, i);
                kii += mu * std::max(std::abs(kii), 1e-300);
            }
            linear.factorize(damped, pattern_version);
        } else {
            linear.factorize(k, pattern_version);
        }
        linear.solve(-r, du);
    } catch (const SingularSystem&) {
        // With damping, a tangent made singular by a damping that just cancels its negative
        // mode: a stiffer damping. Without, or at the largest damping, the system is singular.
        if (!(opt.damping > 0) || mu >= 1e6) {
            throw;
        }
        return false;
    }
    return true;
}

/// Regula falsi on g(alpha) = du . r(q + alpha du), g(0) = g0 < 0 for a descent step, g(1) = g1:
/// the step length of the smallest |g| found and that |g| (trial: the buffer of the trial
/// iterates; the problem is left assembled at the last of them).
template<StaticProblem Problem>
std::pair<double, double> regula_falsi(
    Problem& problem,
    const Vector& q,
    const Vector& du,
    double lambda,
    double g0,
    double g1,
    const NewtonOptions& opt,
    Vector& trial) {
    double a_lo = 0.0;
    double g_lo = g0;
    double a_hi = 1.0;
    double g_hi = g1;
    double best_a = 1.0;
    double best_g = std::abs(g1);
    for (int ls = 0; ls < opt.line_search_max; ++ls) {
        double a = (g_lo * g_hi < 0) ? a_lo - g_lo * (a_hi - a_lo) / (g_hi - g_lo) : 0.5 * a_hi;
        a = std::clamp(a, opt.min_step, 1.0);
        trial = q + a * du;
        problem.assemble(trial, lambda, false);
        const double ga = du.dot(problem.residual());
        if (!std::isfinite(ga)) {
            a_hi = a;
            g_hi = ga;
            continue;
        }
        if (std::abs(ga) < best_g) {
            best_g = std::abs(ga);
            best_a = a;
        }
        if (std::abs(ga) <= opt.line_search_ratio * std::abs(g0)) {
            break;
        }
        if (ga * g_lo < 0) {
            a_hi = a;
            g_hi = ga;
        } else {
            a_lo = a;
            g_lo = ga;
        }
    }
    return {best_a, best_g};
}

/// The damping after a step taken: a tenth after a descent step; otherwise times the square of
/// the residual ratio when the residual fell (at most 0.3: once the iterate is in Newton's basin
/// the damping vanishes quadratically, so the slowest modes are resolved by plain Newton steps,
/// and a strong damping, slow and steady, still lets go), times the ratio (at most 4) when it
/// rose; at most 1e6.
inline double next_damping(double mu, bool descends, double previous, double residual) {
    if (descends) {
        return mu * 0.1;
    }
    if (mu > 0 && previous > 0) {
        const double ratio = residual / previous;
        mu *= ratio < 1 ? std::min(ratio * ratio, 0.3) : std::min(ratio, 4.0);
        return std::min(mu, 1e6);
    }
    return mu;
}

/// The force scale F of an iterate (NewtonOptions::residual_tolerance): the problem's, or the
/// starting residual where it has none, at least opt.force_scale.
template<StaticProblem Problem>
double newton_force_scale(const Problem& problem, double residual0, const NewtonOptions& opt) {
    double f = 0;
    if constexpr (ForceScaledProblem<Problem>) {
        f = problem.force_scale();
    }
    if (!(f > 0)) {
        f = residual0;
    }
    return std::max(f, opt.force_scale);
}

/// Why x is inadmissible (an inverted element), empty when it is admissible.
template<StaticProblem Problem>
std::string inadmissibility(Problem& problem, const Vector& x, double lambda) {
    if constexpr (AdmissibleProblem<Problem>) {
        return problem.inadmissibility(x, lambda);
    } else {
        return {};
    }
}

/// How far a step moves the configuration (NewtonOptions::travel, or its largest component).
inline double travel(const NewtonOptions& opt, const Vector& dq) {
    if (opt.travel) {
        return opt.travel(dq);
    }
    return dq.size() ? dq.cwiseAbs().maxCoeff() : 0.0;
}

/// du halved until q + du is admissible, at most ten times: why the last is not (empty: it is).
template<StaticProblem Problem>
std::string halve_until_admissible(
    Problem& problem, const Vector& q, double lambda, Vector& du, std::string why) {
    for (int halvings = 0; !why.empty() && halvings < 10; ++halvings) {
        du *= 0.5;
        why = inadmissibility(problem, q + du, lambda);
    }
    return why;
}

/// The line of NewtonOptions::verbose after a step taken.
inline void print_iteration(
    int it, const NewtonReport& rep, double alpha, const Vector& du, double mu, bool descends) {
    std::clog << "  newton " << it + 1 << ": |r| = " << rep.residual
              << ", |du . r| = " << rep.correction_energy << ", step = " << alpha
              << ", |du| = " << du.norm() << ", max |du_i| = " << du.cwiseAbs().maxCoeff()
              << ", damping = " << mu << (descends ? " (descent)" : "") << '\n';
}

/// Whether the solve ends after the step of iteration it (a non-finite or diverged residual,
/// the iterate @p travelled beyond NewtonOptions::max_travel from the start), with why in rep.
inline bool stops_after_step(
    NewtonReport& rep, const NewtonOptions& opt, double ref, double travelled, int it) {
    if (!std::isfinite(rep.residual)) {
        rep.failure = Failure::non_finite;
        rep.message = "non-finite residual";
        return true;
    }
    if (rep.residual > opt.divergence_factor * std::max(ref, 1e-300)) {
        rep.failure = Failure::diverged;
        rep.message = "residual diverged";
        return true;
    }
    if (opt.max_travel > 0 && travelled > opt.max_travel) {
        rep.travelled = true;
        rep.failure = Failure::travelled;
        rep.message = tangle::detail::concat(
            "travelled beyond ", opt.max_travel, " in ", it + 1,
            " iterations (|r| = ", rep.residual, ")");
        return true;
    }
    return false;
}

/// Whether the iterate it has converged (NewtonOptions: the residual and energy criteria, or the
/// round-off floor at the scale q_scale of the starting configuration, which a diverging
/// iterate must not lift); sets rep's tolerance, force scale, floor and converged.
inline bool converged(
    NewtonReport& rep,
    const NewtonOptions& opt,
    const SparseMatrix& k,
    double ref,
    double q_scale,
    double length,
    int it) {
    const double floor = opt.roundoff_factor * std::numeric_limits<double>::epsilon()
                         * largest_diagonal(k) * q_scale;
    const double tol = std::max(opt.residual_tolerance * ref, floor);
    rep.tolerance = tol;
    rep.force_scale = ref;
    rep.roundoff = floor;
    rep.converged = (it > 0 && rep.residual <= tol
                     && rep.correction_energy <= opt.energy_tolerance * ref * length)
                    || rep.residual <= floor;
    return rep.converged;
}

/// The problem assembled with its tangent at q after a step, the after-step hook first; with
/// no hook, a configuration already @p assembled with its tangent stands.
template<StaticProblem Problem, class AfterStep>
void reassemble(
    Problem& problem, const Vector& q, double lambda, AfterStep& after_step, bool assembled) {
    if constexpr (std::is_same_v<std::decay_t<AfterStep>, NoAfterStep>) {
        if (!assembled) {
            problem.assemble(q, lambda, true);
        }
    } else {
        after_step(q);
        problem.assemble(q, lambda, true);
    }
}

/// A damped step not taken: counted, the damping ten times stiffer (at least its start). With
/// opt.verbose, the line says why (reason writes it to the stream).
template<class Reason>
void reject_step(NewtonReport& rep, double& mu, const NewtonOptions& opt, int it, Reason&& reason) {
    ++rep.rejected_steps;
    mu = std::min(std::max(10 * mu, opt.damping), 1e6);
    if (opt.verbose) {
        std::clog << "  newton " << it + 1 << ": ";
        reason(std::clog);
        std::clog << ", step rejected, damping " << mu << '\n';
    }
}

} // namespace detail

/// Solves r(q, lambda) = 0 for q at fixed lambda, starting from q (updated in place).
/// Convergence needs both the residual criterion and the energy criterion of NewtonOptions (a
/// first iteration with zero residual converges at once). Throws SingularSystem when a tangent
/// cannot be factorised; a non-finite residual or divergence ends with converged = false.
///
/// after_step(q) is called after each step has been taken (line search included), before the
/// problem is assembled at the new iterate: a hook that updates quantities the problem holds
/// fixed during one assembly (the contact normals of solve_contact_step with
/// ContactLoopOptions::normals_in_newton), so that the residual Newton judges is the one with
/// the updated quantities. Their change is not in the tangent: the solve is then an inexact
/// Newton whose rate is that of the hook's own fixed point near the solution.
template<StaticProblem Problem, LinearSolver L, class AfterStep = NoAfterStep>
NewtonReport newton_solve(
    Problem& problem,
    Vector& q,
    double lambda,
    Factorization<L>& linear,
    const NewtonOptions& opt = {},
    AfterStep&& after_step = {}) {
    NewtonReport rep;
    rep.newton_solves = 1;
    problem.assemble(q, lambda, true);
    Vector r = problem.residual();
    rep.residual0 = r.norm();
    rep.residual = rep.residual0;
    if (!std::isfinite(rep.residual0)) {
        rep.failure = Failure::non_finite;
        rep.message = "non-finite residual at the start";
        return rep;
    }
    auto force_scale = [&]() { return detail::newton_force_scale(problem, rep.residual0, opt); };
    auto inadmissible = [&](const Vector& x) {
        return detail::inadmissibility(problem, x, lambda);
    };
    if (std::string why = inadmissible(q); !why.empty()) {
        rep.failure = Failure::inverted;
        rep.message = tangle::detail::concat("inadmissible start: ", why);
        return rep;
    }
    double ref = force_scale();
    auto measure = [&opt](const Vector& dq) { return detail::travel(opt, dq); };
    const Vector q_start = opt.max_travel > 0 ? q : Vector();
    const double q_max = q.size() ? q.cwiseAbs().maxCoeff() : 0.0;
    const double q_scale = std::max(1.0, q_max);
    const double length = opt.length_scale > 0 ? opt.length_scale : (q_max > 0 ? q_max : 1.0);
    double mu = opt.damping;
    // A damped step not taken: counted, the damping ten times stiffer (at least its start).
    // With opt.verbose, the line says why (reason writes it to the stream).
    auto reject = [&](int it, auto&& reason) { detail::reject_step(rep, mu, opt, it, reason); };
    SparseMatrix damped;
    Vector du;
    Vector trial;
    for (int it = 0;; ++it) {
        rep.iterations = it;
        if (detail::converged(rep, opt, problem.matrix(), ref, q_scale, length, it)) {
            return rep;
        }
        if (it == opt.max_iterations) {
            break;
        }
        const bool singular = !detail::damped_solve(
            linear, problem.matrix(), mu, opt, problem_pattern_version(problem), r, damped, du);
        if (singular) {
            reject(it, [](std::ostream& o) { o << "singular damped tangent"; });
            continue;
        }
        if (opt.max_travel > 0) {
            const double m = measure(du);
            if (m > opt.max_travel) {
                du *= opt.max_travel / m;
            }
        }
        if (std::string why = inadmissible(q + du); !why.empty()) {
            // The step inverts an element: a stiffer damping (a shorter, better-turned step),
            // or without damping the step halved until it does not.
            if (opt.damping > 0 && mu < 1e6) {
                reject(
                    it, [&](std::ostream& o) { o << "step inverts an element (" << why << ")"; });
                continue;
            }
            // An admissible step shorter than 2^-10 of Newton's (at the largest damping, the
            // gradient's direction) means the iterate lies on the boundary of the admissible
            // configurations, the residual driving it through: no step makes progress (the
            // steps a millionth long that were taken, each lowering the damping again, only
            // went round until the iterations ran out).
            why = detail::halve_until_admissible(problem, q, lambda, du, std::move(why));
            if (!why.empty()) {
                rep.failure = Failure::inverted;
                rep.message = tangle::detail::concat(
                    "every step from iterate ", it, " inverts an element: ", why);
                return rep;
            }
        }
        const double g0 = du.dot(r);
        if (opt.damping > 0 && g0 > 0 && mu < 1e6) {
            // The damped tangent is not positive along its own step (a negative mode left
            // undamped): the step climbs the energy. Not taken; a tenfold damping turns it.
            reject(it, [&](std::ostream& o) { o << "du . r = " << g0 << " > 0"; });
            continue;
        }
        double alpha = 1.0;
        trial = q + du;
        problem.assemble(trial, lambda, !opt.line_search);
        double g1 = du.dot(problem.residual());
        // With damping, a step along which du . r keeps the sign of g0 < 0 and does not shrink
        // lowers the energy all along it (its derivative along du stays negative): the tangent
        // is soft or negative along du (a fibre slid or rolled by a force that nothing in reach
        // resists). The full step is taken and the damping lowered tenfold, so that the next
        // steps go further, up to the configuration where the force is resisted.
        const bool descends =
            opt.damping > 0 && std::isfinite(g1) && g0 < 0 && g1 <= opt.line_search_ratio * g0;
        if (descends) {
            ++rep.descent_steps;
        }
        if (!descends && opt.line_search && std::abs(g1) > opt.line_search_ratio * std::abs(g0)
            && std::isfinite(g1)) {
            const auto [best_a, best_g] =
                detail::regula_falsi(problem, q, du, lambda, g0, g1, opt, trial);
            alpha = best_a;
            if (alpha != 1.0 && !inadmissible(q + alpha * du).empty()) {
                alpha = 1.0; // q + du is admissible (checked above)
            }
            ++rep.line_searches;
            if (opt.damping > 0 && !(best_g < std::abs(g0))) {
                // No step length along du brings du . r below its value at q: the linear model
                // does not hold along this direction. Rejected: the iterate stays (its
                // quantities placed again), a stiffer damping gives a shorter, better-turned
                // step.
                reject(it, [&](std::ostream& o) {
                    o << "|du . r| = " << best_g << " at best along the step, above "
                      << std::abs(g0) << " at the iterate";
                });
                detail::reassemble(problem, q, lambda, after_step, false);
                r = problem.residual();
                rep.residual = r.norm();
                continue;
            }
        }
        q += alpha * du;
        // Without a line search the full step was already assembled with its tangent.
        detail::reassemble(problem, q, lambda, after_step, !opt.line_search);
        r = problem.residual();
        const double previous = rep.residual;
        rep.residual = r.norm();
        mu = detail::next_damping(mu, descends, previous, rep.residual);
        // Energy of the step: |du . r| at the new point (NewtonOptions::energy_tolerance), and
        // the force scale of the new iterate.
        rep.correction_energy = std::abs(alpha * du.dot(r));
        ref = force_scale();
        if (opt.verbose) {
            detail::print_iteration(it, rep, alpha, du, mu, descends);
        }
        const double travelled = opt.max_travel > 0 ? measure(q - q_start) : 0.0;
        if (detail::stops_after_step(rep, opt, ref, travelled, it)) {
            return rep;
        }
    }
    rep.failure = Failure::not_converged;
    rep.message = tangle::detail::concat(
        "no convergence in ", rep.iterations, " iterations (|r| = ", rep.residual,
        ", |r0| = ", rep.residual0, ")");
    return rep;
}

} // namespace tangle::solver
