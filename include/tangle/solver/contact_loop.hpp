#pragma once
/// @file
/// @brief The two-level solution loop of Durville (2004) around Newton: contact elements
/// (loop A) and normal directions (loop B) are fixed while Newton solves the rest.

#include <tangle/assembly/concepts.hpp>
#include <tangle/core/error.hpp>
#include <tangle/solver/concepts.hpp>
#include <tangle/solver/load_stepping.hpp>
#include <tangle/solver/newton.hpp>

#include <algorithm>
#include <cmath>
#include <concepts>
#include <iostream>
#include <limits>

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

/// A contact term that tells how its contact moved over the increment (FibreContact):
/// contact_motion() with the members slide and changed (contact::ContactMotion).
template<class T>
concept ContactMotionTerm = requires(const T& t) {
    { t.contact_motion().slide } -> std::convertible_to<double>;
    { t.contact_motion().changed } -> std::convertible_to<double>;
};

/// Settings of solve_contact_step().
struct ContactLoopOptions {
    /// Loop A: contact-element rebuilds per increment before giving up.
    int max_element_updates = 10;
    /// Loop B: normal updates per set of contact elements before giving up.
    int max_normal_updates = 8;
    /// A level has converged when refreshing its quantities at Newton's converged state leaves
    /// the residual below tolerance x the force scale of that state (NewtonOptions: the forces
    /// present, at least NewtonOptions::force_scale), or below Newton's own threshold. The contact
    /// forces are then consistent with the contact elements to about that fraction (the
    /// travelling-contact test measures 1.2e-4 at 1e-4 and 1.4e-6 at 1e-6), far below the
    /// discretisation error of the contact.
    double tolerance = 1e-4;
    /// Loop B also stops at once when no normal turned by more than this (radians).
    double normal_tolerance = 1e-9;
    /// The Newton solves inside the loop stop once the residual is below inner_tolerance x
    /// tolerance x the force scale (or below Newton's own criteria, if looser): a level accepts
    /// a state by the residual its refresh leaves, tolerance x the force scale, so solving
    /// each pass to Newton's round-off is work the next refresh undoes. 0: Newton's own
    /// criteria (residual and energy) for every solve.
    double inner_tolerance = 0.1;
    /// Loop B inside Newton: the normals are recomputed after every Newton step (for the same
    /// particles), so that each iterate is judged with the normals of its own configuration,
    /// and the loop-B check after the solve (the residual with refreshed normals) usually
    /// passes at once. The change of the normals is not in the tangent (an inexact Newton), but
    /// one pass of loop B then costs one Newton iteration instead of a whole solve: on the
    /// paper sample at 70 % a contact set took six to eight passes of three to nineteen
    /// iterations each. false: Durville's loop B, the normals fixed during each solve.
    bool normals_in_newton = false;
    /// Newton solves that stop at NewtonOptions::max_travel, or run out of iterations while
    /// going down the energy (the contact set rebuilt where they stopped, Newton going on
    /// from there), allowed per increment before it fails.
    int max_travel_updates = 50;
    /// One line per level to std::clog.
    bool verbose = false;
};

namespace detail {

template<class P, class F>
void for_each_contact_term(P& problem, F&& f) {
    problem.for_each_term([&](auto& t) {
        using T = std::decay_t<decltype(t)>;
        static_assert(
            assembly::RoleConsistent<T, assembly::Role::contact_levels, ContactLevels<T>>,
            "a term that declares assembly::Role::contact_levels needs refresh_elements, "
            "refresh_normals, adapt_penalty and force_scale (ContactLevels); one with them must "
            "declare it");
        if constexpr (assembly::Declares<T, assembly::Role::contact_levels>) {
            f(t);
        }
    });
}

/// The largest of @p floor and the contact terms' force scales at the last assembly.
template<class P>
double contact_force_scale(P& problem, double floor) {
    for_each_contact_term(problem, [&](const auto& t) {
        floor = std::max(floor, static_cast<double>(t.force_scale()));
    });
    return floor;
}

/// The checks of solve_contact_step() on its options, before any work.
inline void check_loop_options(const ContactLoopOptions& loop) {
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
    require(
        loop.max_travel_updates >= 0, "solve_contact_step: travel updates", loop.max_travel_updates,
        ">= 0");
}

/// One Newton solve of the increment added to its report (the first gives the starting
/// residual).
inline void add_solve(NewtonReport& total, const NewtonReport& nr, bool first) {
    ++total.newton_solves;
    total.iterations += nr.iterations;
    total.line_searches += nr.line_searches;
    total.rejected_steps += nr.rejected_steps;
    total.descent_steps += nr.descent_steps;
    total.residual = nr.residual;
    total.correction_energy = nr.correction_energy;
    if (first) {
        total.residual0 = nr.residual0;
    }
    total.roundoff = nr.roundoff;
}

/// How the contact moved over the increment, the largest over the terms that tell
/// (NewtonReport::contact_slide, contact_change).
template<class P>
void add_contact_motion(P& problem, NewtonReport& total) {
    problem.for_each_term([&](const auto& t) {
        using T = std::decay_t<decltype(t)>;
        static_assert(
            assembly::RoleConsistent<T, assembly::Role::contact_motion, ContactMotionTerm<T>>,
            "a term that declares assembly::Role::contact_motion needs contact_motion() "
            "(ContactMotionTerm); one with contact_motion() must declare it");
        if constexpr (assembly::Declares<T, assembly::Role::contact_motion>) {
            const auto m = t.contact_motion();
            total.contact_slide = std::max(total.contact_slide, static_cast<double>(m.slide));
            total.contact_change = std::max(total.contact_change, static_cast<double>(m.changed));
        }
    });
}

/// Loop B's Newton solve with the contact elements fixed, the normals refreshed at every
/// iterate when ContactLoopOptions::normals_in_newton.
template<class P, LinearSolver L>
NewtonReport loop_b_newton(
    P& problem,
    Vector& q,
    double lambda,
    Factorization<L>& linear,
    const NewtonOptions& opt,
    const ContactLoopOptions& loop) {
    if (!loop.normals_in_newton) {
        return newton_solve(problem, q, lambda, linear, opt);
    }
    Vector qs;
    return newton_solve(problem, q, lambda, linear, opt, [&](const Vector& x) {
        problem.expand(x, lambda, qs);
        for_each_contact_term(problem, [&](auto& t) { t.refresh_normals(qs, lambda); });
    });
}

/// The increment's failure when Newton left the detection's reach (or ran out of iterations
/// going down) more often than ContactLoopOptions::max_travel_updates.
inline void
fail_travel_budget(NewtonReport& total, const ContactLoopOptions& loop, const NewtonReport& nr) {
    total.failure = Failure::travel_budget;
    total.message = tangle::detail::concat(
        "Newton travelled beyond the detection's reach, or ran out of iterations going down, ",
        loop.max_travel_updates, " times in one increment (|r| = ", nr.residual, ")");
}

/// Loop A's refresh after a converged solve: new contact elements of every contact term at qf
/// (the expansion of q); verbose, the residual after each term's refresh.
template<class P>
void refresh_each_term(P& problem, const Vector& q, const Vector& qf, double lambda, bool verbose) {
    if (verbose) {
        int index = 0;
        for_each_contact_term(problem, [&](auto& t) {
            t.refresh_elements(qf, lambda);
            problem.assemble(q, lambda, false);
            std::clog << "    term " << index++ << " refreshed: |r| = " << problem.residual().norm()
                      << '\n';
        });
    } else {
        for_each_contact_term(problem, [&](auto& t) { t.refresh_elements(qf, lambda); });
    }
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
    detail::check_loop_options(loop);
    NewtonReport total;
    total.newton_solves = 0;
    Vector qf;
    // Loop A's refresh: new contact elements of every contact term at q (qf its expansion).
    auto refresh_elements = [&]() {
        problem.expand(q, lambda, qf);
        detail::for_each_contact_term(problem, [&](auto& t) { t.refresh_elements(qf, lambda); });
    };
    refresh_elements();
    NewtonOptions opt = newton;
    if (loop.inner_tolerance > 0) {
        // Newton's tolerance is relative to the largest of its own initial residual and
        // opt.force_scale, which follows the increment's force scale below.
        opt.residual_tolerance =
            std::max(newton.residual_tolerance, loop.inner_tolerance * loop.tolerance);
        opt.energy_tolerance = std::numeric_limits<double>::infinity();
    }
    // The force scale of the last assembly (NewtonOptions::residual_tolerance): the forces
    // present at that state; for a problem that does not know them, the largest of the floor,
    // the increment's starting out-of-balance and the contact forces.
    double ref = newton.force_scale;
    auto scale = [&]() {
        if constexpr (ForceScaledProblem<Problem>) {
            const double f = problem.force_scale();
            return std::max(newton.force_scale, f > 0 ? f : total.residual0);
        } else {
            return detail::contact_force_scale(problem, ref);
        }
    };
    bool first = true;
    for (int a = 0;; ++a) {
        double newton_tol = 0;
        bool travelled = false;
        for (int b = 0;; ++b) {
            const NewtonReport nr = detail::loop_b_newton(problem, q, lambda, linear, opt, loop);
            detail::add_solve(total, nr, first);
            first = false;
            newton_tol = nr.tolerance;
            // A solve that ran out of iterations while it went down the energy (descent steps
            // along a soft or negative mode, or its residual down tenfold) is unfinished, not
            // wrong: like a travelled one, it goes on from where it stopped, with a new
            // contact set (a snap takes as many iterations at any step, so a cut step would
            // not help).
            const bool unfinished = nr.failure == Failure::not_converged
                                    && (nr.descent_steps > 0 || nr.residual < 0.1 * nr.residual0);
            if (nr.travelled || unfinished) {
                // The iterate left the reach of the contact set's detection: a new set from
                // here, and Newton goes on (not a pass of loop A: nothing has converged).
                if (++total.travel_updates > loop.max_travel_updates) {
                    detail::fail_travel_budget(total, loop, nr);
                    return total;
                }
                refresh_elements();
                if (loop.verbose) {
                    problem.assemble(q, lambda, false);
                    std::clog << "  contact set " << a + 1 << ": Newton "
                              << (unfinished ? "unfinished" : "travelled") << " (" << nr.message
                              << "), new elements, |r| = " << problem.residual().norm() << '\n';
                }
                travelled = true;
                break;
            }
            if (!nr.converged) {
                total.failure = nr.failure;
                total.message = tangle::detail::concat(
                    "Newton: ", nr.message, " (contact set ", a + 1, ", normals ", b + 1, ")");
                return total;
            }
            if constexpr (!ForceScaledProblem<Problem>) {
                // Later solves of the increment start near equilibrium: their tolerance is
                // relative to the increment's force scale, not to their own small initial
                // residual.
                ref = std::max(ref, nr.residual0);
                opt.force_scale = ref;
                ref = detail::contact_force_scale(problem, ref);
            }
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
            ref = scale();
            if (loop.verbose) {
                std::clog << "  contact set " << a + 1 << ", normals " << b + 1 << ": largest turn "
                          << change << " rad, |r| = " << rb << '\n';
            }
            if (rb <= std::max(loop.tolerance * ref, newton_tol)) {
                break;
            }
            if (b + 1 >= loop.max_normal_updates) {
                total.failure = Failure::normals_unsettled;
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
        detail::refresh_each_term(problem, q, qf, lambda, loop.verbose);
        ++total.contact_sets;
        problem.assemble(q, lambda, false);
        const double ra = problem.residual().norm();
        ref = scale();
        total.force_scale = ref;
        total.tolerance = std::max(loop.tolerance * ref, newton_tol);
        if (loop.verbose) {
            std::clog << "  contact set " << a + 1 << ": " << raised
                      << " penalties raised, |r| with new elements = " << ra << '\n';
        }
        if (raised == 0 && ra <= std::max(loop.tolerance * ref, newton_tol)) {
            total.converged = true;
            total.residual = ra;
            detail::add_contact_motion(problem, total);
            return total;
        }
        if (a + 1 >= loop.max_element_updates) {
            total.failure = Failure::elements_unsettled;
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
