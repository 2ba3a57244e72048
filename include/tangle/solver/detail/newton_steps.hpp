#pragma once
/// @file
/// @brief The steps of newton_solve(): the damped solve, the line search, the damping rule,
/// the convergence and stop tests.

#include <tangle/core/error.hpp>
#include <tangle/solver/concepts.hpp>
#include <tangle/solver/linear_solvers.hpp>
#include <tangle/solver/newton_options.hpp>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <limits>
#include <optional>
#include <ostream>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace tangle::solver {

namespace detail {

/// The largest |K_ii|.
inline double largest_diagonal(const SparseMatrix& k) {
    double kmax = 0;
    for (Index i = 0; i < k.outerSize(); ++i) {
        kmax = std::max(kmax, std::abs(k.coeff(i, i)));
    }
    return kmax;
}

/// The damped tangent of damped_solve(): a copy of K whose diagonal is damped, kept with the
/// pattern version it was copied at and the positions of its diagonal entries, so that later
/// iterates on the same pattern copy only the values.
struct DampedTangent {
    SparseMatrix matrix;
    std::size_t version = 0;     ///< the pattern the copy holds (0: none, or an untracked one)
    std::vector<Index> diagonal; ///< positions of (i, i) in matrix's values
};

/// The position of (i, i) in the values of the compressed matrix @p a, if it is in its pattern.
inline std::optional<Index> diagonal_position(const SparseMatrix& a, Index i) {
    const int* first = a.innerIndexPtr() + a.outerIndexPtr()[i];
    const int* last = a.innerIndexPtr() + a.outerIndexPtr()[i + 1];
    const int* at = std::lower_bound(first, last, static_cast<int>(i));
    if (at == last || *at != i) {
        return std::nullopt;
    }
    return static_cast<Index>(at - a.innerIndexPtr());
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
    DampedTangent& damped,
    Vector& du) {
    try {
        if (mu > 1e-10) {
            SparseMatrix& d = damped.matrix;
            const bool same = pattern_version != 0 && damped.version == pattern_version
                              && k.isCompressed() && d.nonZeros() == k.nonZeros()
                              && d.rows() == k.rows();
            if (same) {
                std::copy(k.valuePtr(), k.valuePtr() + k.nonZeros(), d.valuePtr());
            } else {
                d = k;
                d.makeCompressed();
                // Every diagonal entry in K's pattern (a SparseSystem's blocks hold them) lets
                // later copies keep the pattern; a missing one is inserted, and the copy's
                // pattern, no longer K's, is fingerprinted by the factorisation.
                damped.version = pattern_version;
                damped.diagonal.resize(static_cast<std::size_t>(d.outerSize()));
                for (Index i = 0; i < d.outerSize(); ++i) {
                    const std::optional<Index> at = diagonal_position(d, i);
                    if (!at) {
                        damped.version = 0;
                        break;
                    }
                    damped.diagonal[static_cast<std::size_t>(i)] = *at;
                }
                if (damped.version == 0) {
                    for (Index i = 0; i < d.outerSize(); ++i) {
                        d.coeffRef(i, i);
                    }
                    d.makeCompressed();
                    for (Index i = 0; i < d.outerSize(); ++i) {
                        damped.diagonal[static_cast<std::size_t>(i)] = *diagonal_position(d, i);
                    }
                }
            }
            double* v = d.valuePtr();
            for (const Index at : damped.diagonal) {
                double& kii = v[at];
                kii += mu * std::max(std::abs(kii), 1e-300);
            }
            linear.factorize(d, damped.version);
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

} // namespace tangle::solver
