#pragma once
/// @file
/// @brief Newton-Raphson with a line search on the directional derivative of the residual.

#include <tangle/core/error.hpp>
#include <tangle/solver/concepts.hpp>
#include <tangle/solver/detail/newton_steps.hpp>
#include <tangle/solver/linear_solvers.hpp>
#include <tangle/solver/newton_options.hpp>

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
    detail::DampedTangent damped;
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
