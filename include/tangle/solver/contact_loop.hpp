#pragma once
/// @file
/// @brief The two-level solution loop of Durville (2004) around Newton: contact elements
/// (loop A) and normal directions (loop B) are fixed while Newton solves the rest.

#include <tangle/core/error.hpp>
#include <tangle/solver/concepts.hpp>
#include <tangle/solver/load_stepping.hpp>
#include <tangle/solver/newton.hpp>

#include <algorithm>
#include <cmath>
#include <concepts>
#include <iostream>
#include <limits>
#include <vector>

namespace tangle::solver {

/// A term with the levels of the contact loop (models: contact::FibreContact,
/// contact::PlaneContact). All take the full configuration.
///  - refresh_elements(q, lambda): loop A, new contact elements from the configuration;
///  - refresh_normals(q, lambda): loop B, new normals for the same particles, returns the
///    largest change of direction (radians);
///  - adapt_penalty(q, lambda): raises the penalty of zones that penetrate too much, returns how
///    many;
///  - force_scale(): total magnitude of its contact forces at the last assembly.
template<class T>
concept ContactLevels = requires(T& t, const T& ct, const Vector& q, double lambda) {
    t.refresh_elements(q, lambda);
    { t.refresh_normals(q, lambda) } -> std::convertible_to<double>;
    { t.adapt_penalty(q, lambda) } -> std::convertible_to<int>;
    { ct.force_scale() } -> std::convertible_to<double>;
};

/// A contact term whose last two contact sets can be blended (model: contact::FibreContact):
/// blend_previous_elements() replaces the current contact elements by the union of them and the
/// elements before the last refresh_elements(), every weight halved, and returns the number of
/// elements of the union (0, nothing changed, when there is no earlier set to blend with).
template<class T>
concept BlendableLevels = ContactLevels<T> && requires(T& t) {
    { t.blend_previous_elements() } -> std::convertible_to<std::size_t>;
};

/// Settings of solve_contact_step().
struct ContactLoopOptions {
    /// Loop A: contact-element rebuilds per increment before giving up.
    int max_element_updates = 10;
    /// Loop B: normal updates per set of contact elements before giving up.
    int max_normal_updates = 8;
    /// A level has converged when refreshing its quantities at Newton's converged state leaves
    /// the residual below tolerance x the force scale (the largest of NewtonOptions::force_scale,
    /// the out-of-balance at the start of the increment and the total magnitude of the contact
    /// forces), or below Newton's own threshold. The contact forces are then consistent with
    /// the contact elements to about that fraction (the travelling-contact test measures
    /// 1.2e-4 at 1e-4 and 1.4e-6 at 1e-6), far below the discretisation error of the contact.
    double tolerance = 1e-4;
    /// Loop B also stops at once when no normal turned by more than this (radians).
    double normal_tolerance = 1e-9;
    /// The Newton solves inside the loop stop once the residual is below inner_tolerance x
    /// tolerance x the force scale (or below Newton's own criteria, if looser): a level accepts
    /// a state by the residual its refresh leaves, tolerance x the force scale, so solving
    /// each pass to Newton's round-off is work the next refresh undoes. 0: Newton's own
    /// criteria (residual and energy) for every solve.
    double inner_tolerance = 0.1;
    /// A level that has spent its budget (max_element_updates, max_normal_updates) with its
    /// residual still above tolerance but below stall_tolerance x the force scale is accepted
    /// (NewtonReport::stalled_levels counts it), and the rest of the increment's levels accept
    /// at stall_tolerance too: a contact whose normal or particles keep moving by a little at
    /// every refresh (a crossing sliding along a nearly parallel fibre) otherwise ends the run
    /// for an out-of-balance far below the loads. 0: never (a level fails when its budget is
    /// spent). Must be 0 or >= tolerance.
    double stall_tolerance = 0;
    /// A Newton solve of the loop that runs out of iterations ends at its best iterate
    /// (NewtonOptions::keep_best) and is accepted when that iterate's residual is within the
    /// level's tolerance (tolerance, or stall_tolerance once a level has stalled, x the force
    /// scale): the level's refresh then judges it as it judges a converged solve. The inner
    /// solves aim ten times lower (inner_tolerance), and one that cycles between a few
    /// iterates across a kink of a law (stick and slip of a contact) at residuals between the
    /// two otherwise fails the increment. NewtonReport::kept_best counts them. false: a solve
    /// that runs out of iterations fails the increment.
    bool accept_best = false;
    /// With accept_best: such a solve stops once its best iterate is within the level's
    /// tolerance and has not been improved on for this many iterations
    /// (NewtonOptions::stagnation; 0: it runs to its iteration limit).
    int stagnation = 6;
    /// Loop B inside Newton: the normals are recomputed after every Newton step (for the same
    /// particles), so that each iterate is judged with the normals of its own configuration,
    /// and the loop-B check after the solve (the residual with refreshed normals) usually
    /// passes at once. The change of the normals is not in the tangent (an inexact Newton), but
    /// one pass of loop B then costs one Newton iteration instead of a whole solve: on the
    /// paper sample at 70 % a contact set took six to eight passes of three to nineteen
    /// iterations each. false: Durville's loop B, the normals fixed during each solve.
    bool normals_in_newton = false;
    /// Loop A gives up early when its last `stagnant_sets` sets have not brought the residual
    /// with new elements below half the smallest of the sets before them: the contact sets
    /// cycle (on the paper sample at 88 %, two sets alternating with residuals 1.3e-4 and 1.6e-4
    /// for all ten updates, a third of the load; the same increment with a quarter of the step
    /// settled at once), and spending the rest of the budget only delays the cut. 0: loop A
    /// always spends max_element_updates.
    int stagnant_sets = 0;
    /// When loop A gives up on a cycle (stagnant_sets) or spends its budget, the contact terms
    /// that can (BlendableLevels) replace their elements by the union of the last two sets at
    /// half weights, and the loop solves that set (loops B and the penalty raises as usual, no
    /// new detection) and accepts it (NewtonReport::blended_sets). In a period-2 cycle each of
    /// the two sets is a discretisation of the same contacts that the other's equilibrium
    /// rejects (an element at a zone's end present in one and not in the other, particles
    /// placed a fraction of a step apart); their union at half weights is their average, whose
    /// contact forces differ from either's by at most half the difference of the two, the
    /// cycle's amplitude, which the verbose log prints (the residual with new elements of the
    /// last sets). Once per increment. false: the increment fails there (and is cut).
    bool blend_cycles = false;
    /// Newton solves that stop at NewtonOptions::max_travel (the contact set rebuilt where
    /// they stopped, Newton going on from there) allowed per increment before it fails.
    int max_travel_updates = 50;
    /// One line per level to std::clog.
    bool verbose = false;
};

namespace detail {

template<class P, class F>
void for_each_contact_term(P& problem, F&& f) {
    problem.for_each_term([&](auto& t) {
        if constexpr (ContactLevels<std::decay_t<decltype(t)>>) {
            f(t);
        }
    });
}

/// Blends the last two contact sets of every term that can (BlendableLevels); returns how
/// many did.
template<class P>
int blend_contact_sets(P& problem) {
    int blended = 0;
    for_each_contact_term(problem, [&](auto& t) {
        if constexpr (BlendableLevels<std::decay_t<decltype(t)>>) {
            blended += t.blend_previous_elements() > 0 ? 1 : 0;
        }
    });
    return blended;
}

/// The largest of @p floor and the contact terms' force scales at the last assembly.
template<class P>
double contact_force_scale(P& problem, double floor) {
    for_each_contact_term(problem, [&](const auto& t) {
        floor = std::max(floor, static_cast<double>(t.force_scale()));
    });
    return floor;
}

} // namespace detail

/// Solves one increment at load factor lambda with the contact loop:
///
///     A: contact elements from the current configuration (zones, particles, normals)
///       B: Newton with elements and normals fixed; new normals for the same particles;
///          until the residual with the new normals is within tolerance
///       zone penalties raised where a zone penetrates beyond its target;
///       new contact elements from the converged configuration;
///     until the residual with the new elements is within tolerance and no penalty was raised.
///
/// Newton runs with elements and normals fixed, so it sees a smooth problem (the laws' kinks
/// aside); each level is a fixed-point iteration that converges as the contact set stops
/// changing. Returns converged = false (and why) when Newton fails or a level does not settle
/// within its budget; the caller (solve_incremental_with) then cuts the increment.
template<StaticProblem Problem, LinearSolver L>
NewtonReport solve_contact_step(
    Problem& problem,
    Vector& q,
    double lambda,
    Factorization<L>& linear,
    const NewtonOptions& newton,
    const ContactLoopOptions& loop = {}) {
    require(
        loop.max_element_updates >= 1, "solve_contact_step: element updates",
        loop.max_element_updates, ">= 1");
    require(
        loop.max_normal_updates >= 1, "solve_contact_step: normal updates", loop.max_normal_updates,
        ">= 1");
    require(
        std::isfinite(loop.inner_tolerance) && loop.inner_tolerance >= 0
            && loop.inner_tolerance <= 1,
        "solve_contact_step: inner tolerance", loop.inner_tolerance, "in [0, 1]");
    require(loop.stagnation >= 0, "solve_contact_step: stagnation window", loop.stagnation, ">= 0");
    require(
        loop.stall_tolerance == 0 || loop.stall_tolerance >= loop.tolerance,
        "solve_contact_step: stall tolerance", loop.stall_tolerance, "0 or >= the tolerance");
    NewtonReport total;
    total.newton_solves = 0;
    Vector qf;
    problem.expand(q, lambda, qf);
    detail::for_each_contact_term(problem, [&](auto& t) { t.refresh_elements(qf, lambda); });
    NewtonOptions opt = newton;
    opt.keep_best = opt.keep_best || loop.accept_best;
    if (loop.inner_tolerance > 0) {
        // Newton's tolerance is relative to the largest of its own initial residual and
        // opt.force_scale, which follows the increment's force scale below.
        opt.residual_tolerance =
            std::max(newton.residual_tolerance, loop.inner_tolerance * loop.tolerance);
        opt.energy_tolerance = std::numeric_limits<double>::infinity();
    }
    double ref = newton.force_scale;
    bool first = true;
    std::vector<double> with_new_elements; // loop A: the residual after each set
    // Loop A passes on the blend of the last two sets (blend_cycles), 0 before the blend.
    int blended_passes = 0;
    // The loop gives up on the set; with blend_cycles the last two sets are blended instead
    // (once), and the loop goes on with their union. Returns whether it did.
    auto try_blend = [&](double ra) {
        if (!loop.blend_cycles || blended_passes > 0 || detail::blend_contact_sets(problem) == 0) {
            return false;
        }
        blended_passes = 1;
        ++total.blended_sets;
        if (loop.verbose) {
            std::clog << "  contact sets cycle (|r| with new elements = " << ra
                      << "): the last two sets blended at half weights\n";
        }
        return true;
    };
    for (int a = 0;; ++a) {
        double newton_tol = 0;
        bool travelled = false;
        for (int b = 0;; ++b) {
            if (loop.accept_best) {
                // The level's threshold, from the force scales known before the solve.
                const double scale = detail::contact_force_scale(problem, ref);
                opt.stagnation = loop.stagnation;
                opt.accept_residual =
                    (total.stalled_levels > 0 ? loop.stall_tolerance : loop.tolerance) * scale;
            }
            NewtonReport nr;
            if (loop.normals_in_newton) {
                Vector qs;
                nr = newton_solve(problem, q, lambda, linear, opt, [&](const Vector& x) {
                    problem.expand(x, lambda, qs);
                    detail::for_each_contact_term(
                        problem, [&](auto& t) { t.refresh_normals(qs, lambda); });
                });
            } else {
                nr = newton_solve(problem, q, lambda, linear, opt);
            }
            ++total.newton_solves;
            total.iterations += nr.iterations;
            total.line_searches += nr.line_searches;
            total.rejected_steps += nr.rejected_steps;
            total.residual = nr.residual;
            total.energy_ratio = nr.energy_ratio;
            if (first) {
                total.residual0 = nr.residual0;
                first = false;
            }
            newton_tol = nr.tolerance;
            if (nr.travelled) {
                // The iterate left the reach of the contact set's detection: a new set from
                // here, and Newton goes on (not a pass of loop A: nothing has converged).
                if (++total.travel_updates > loop.max_travel_updates) {
                    total.message = tangle::detail::concat(
                        "Newton travelled beyond the detection's reach ", loop.max_travel_updates,
                        " times in one increment (|r| = ", nr.residual, ")");
                    return total;
                }
                problem.expand(q, lambda, qf);
                detail::for_each_contact_term(
                    problem, [&](auto& t) { t.refresh_elements(qf, lambda); });
                if (loop.verbose) {
                    problem.assemble(q, lambda, false);
                    std::clog << "  contact set " << a + 1 << ": Newton travelled (" << nr.message
                              << "), new elements, |r| = " << problem.residual().norm() << '\n';
                }
                travelled = true;
                break;
            }
            bool accepted = nr.converged;
            if (!accepted && loop.accept_best && nr.kept_best > 0) {
                const double scale =
                    detail::contact_force_scale(problem, std::max(ref, nr.residual0));
                const double level =
                    total.stalled_levels > 0 ? loop.stall_tolerance : loop.tolerance;
                accepted = nr.residual <= level * scale;
                if (accepted) {
                    ++total.kept_best;
                    if (loop.verbose) {
                        std::clog << "  contact set " << a + 1 << ", normals " << b + 1
                                  << ": Newton ran out of iterations, best iterate |r| = "
                                  << nr.residual << " within " << level * scale << ", accepted\n";
                    }
                }
            }
            if (!accepted) {
                total.message = tangle::detail::concat(
                    "Newton: ", nr.message, " (contact set ", a + 1, ", normals ", b + 1, ")");
                return total;
            }
            // Later solves of the increment start near equilibrium: their tolerance is relative
            // to the increment's force scale, not to their own small initial residual.
            ref = std::max(ref, nr.residual0);
            opt.force_scale = ref;
            ref = detail::contact_force_scale(problem, ref);
            problem.expand(q, lambda, qf);
            double change = 0;
            detail::for_each_contact_term(problem, [&](auto& t) {
                change = std::max(change, static_cast<double>(t.refresh_normals(qf, lambda)));
            });
            ++total.normal_updates;
            if (change <= loop.normal_tolerance) {
                break;
            }
            problem.assemble(q, lambda, false);
            const double rb = problem.residual().norm();
            if (loop.verbose) {
                std::clog << "  contact set " << a + 1 << ", normals " << b + 1 << ": largest turn "
                          << change << " rad, |r| = " << rb << '\n';
            }
            const double tol_b = total.stalled_levels > 0 ? loop.stall_tolerance : loop.tolerance;
            if (rb <= std::max(tol_b * ref, newton_tol)) {
                break;
            }
            if (b + 1 >= loop.max_normal_updates) {
                if (loop.stall_tolerance > 0
                    && rb <= std::max(loop.stall_tolerance * ref, newton_tol)) {
                    ++total.stalled_levels;
                    if (loop.verbose) {
                        std::clog << "  contact set " << a + 1
                                  << ": normals stalled at |r| = " << rb
                                  << ", accepted (stall tolerance)\n";
                    }
                    break;
                }
                total.message = tangle::detail::concat(
                    "normal directions did not settle in ", loop.max_normal_updates,
                    " updates (|r| = ", rb, " > ", loop.tolerance * ref, ")");
                return total;
            }
        }
        if (travelled) {
            --a; // the set was rebuilt mid-solve, not after a converged one
            continue;
        }
        int raised = 0;
        detail::for_each_contact_term(
            problem, [&](auto& t) { raised += static_cast<int>(t.adapt_penalty(qf, lambda)); });
        total.penalty_updates += raised;
        if (blended_passes > 0) {
            // The union of two sets: accepted once its penalties hold (a new detection would
            // return one of the two sets of the cycle).
            ++total.contact_sets;
            problem.assemble(q, lambda, false);
            const double rb = problem.residual().norm();
            if (raised == 0) {
                total.converged = true;
                total.residual = rb;
                return total;
            }
            if (blended_passes++ >= loop.max_element_updates) {
                total.message = tangle::detail::concat(
                    "the blend of two contact sets: penalties still raised after ",
                    loop.max_element_updates, " solves (", raised, " zones)");
                return total;
            }
            continue;
        }
        if (loop.verbose) {
            int index = 0;
            detail::for_each_contact_term(problem, [&](auto& t) {
                t.refresh_elements(qf, lambda);
                problem.assemble(q, lambda, false);
                std::clog << "    term " << index++
                          << " refreshed: |r| = " << problem.residual().norm() << '\n';
            });
        } else {
            detail::for_each_contact_term(
                problem, [&](auto& t) { t.refresh_elements(qf, lambda); });
        }
        ++total.contact_sets;
        problem.assemble(q, lambda, false);
        const double ra = problem.residual().norm();
        if (loop.verbose) {
            std::clog << "  contact set " << a + 1 << ": " << raised
                      << " penalties raised, |r| with new elements = " << ra << '\n';
        }
        // Once a level of the increment has stalled, the others accept at the stall tolerance.
        const double tol = total.stalled_levels > 0 ? loop.stall_tolerance : loop.tolerance;
        if (raised == 0 && ra <= std::max(tol * ref, newton_tol)) {
            total.converged = true;
            total.residual = ra;
            return total;
        }
        with_new_elements.push_back(raised == 0 ? ra : std::numeric_limits<double>::infinity());
        if (loop.stagnant_sets > 0 && a + 1 > loop.stagnant_sets
            && a + 1 < loop.max_element_updates) {
            const auto split = with_new_elements.end() - loop.stagnant_sets;
            const double before = *std::min_element(with_new_elements.begin(), split);
            const double last = *std::min_element(split, with_new_elements.end());
            if (!(last < 0.5 * before)) {
                if (try_blend(ra)) {
                    continue;
                }
                total.message = tangle::detail::concat(
                    "contact elements cycle: the last ", loop.stagnant_sets,
                    " sets left the residual with new elements at ", last, ", not below half of ",
                    before, " before them (", a + 1, " sets)");
                return total;
            }
        }
        if (a + 1 >= loop.max_element_updates) {
            if (raised == 0 && loop.stall_tolerance > 0
                && ra <= std::max(loop.stall_tolerance * ref, newton_tol)) {
                ++total.stalled_levels;
                total.converged = true;
                total.residual = ra;
                return total;
            }
            if (try_blend(ra)) {
                continue;
            }
            total.message = tangle::detail::concat(
                "contact elements did not settle in ", loop.max_element_updates,
                " updates (|r| with new elements = ", ra, ", tolerance ",
                std::max(loop.tolerance * ref, newton_tol), ", ", raised, " penalties raised)");
            return total;
        }
    }
}

/// solve_incremental_with() with each increment solved by the contact loop.
template<StaticProblem Problem, LinearSolver L, class OnIncrement>
SteppingReport solve_contact_incremental(
    Problem& problem,
    Vector& q,
    double lambda0,
    Factorization<L>& linear,
    const SteppingOptions& opt,
    const NewtonOptions& newton,
    const ContactLoopOptions& loop,
    OnIncrement&& on_increment,
    SteppingState& state) {
    return solve_incremental_with(
        problem, q, lambda0, opt,
        [&](Problem& p, Vector& x, double l) {
            return solve_contact_step(p, x, l, linear, newton, loop);
        },
        std::forward<OnIncrement>(on_increment), state);
}

/// solve_contact_incremental() from a fresh start.
template<StaticProblem Problem, LinearSolver L, class OnIncrement>
SteppingReport solve_contact_incremental(
    Problem& problem,
    Vector& q,
    double lambda0,
    Factorization<L>& linear,
    const SteppingOptions& opt,
    const NewtonOptions& newton,
    const ContactLoopOptions& loop,
    OnIncrement&& on_increment) {
    SteppingState state;
    return solve_contact_incremental(
        problem, q, lambda0, linear, opt, newton, loop, std::forward<OnIncrement>(on_increment),
        state);
}

} // namespace tangle::solver
