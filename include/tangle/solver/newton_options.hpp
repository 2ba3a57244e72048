#pragma once
/// @file
/// @brief The settings and the report of newton_solve(), and the failures of the solver levels.

#include <tangle/core/types.hpp>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <functional>
#include <string>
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

} // namespace tangle::solver
