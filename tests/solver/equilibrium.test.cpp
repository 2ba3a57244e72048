// What "at equilibrium" means for the solvers: convergence against the forces present
// (NewtonOptions, assembly::Model::force_scale), the stepper's refusal of an out-of-balance or
// inverted state (SteppingOptions::equilibrium_tolerance, AdmissibleProblem), and contact-aware
// steps (SteppingOptions::max_slide, max_contact_change).
#include "support/random.hpp"

#include <tangle/assembly/model.hpp>
#include <tangle/bc/supports.hpp>
#include <tangle/beam/fibre.hpp>
#include <tangle/contact/fibre_contact.hpp>
#include <tangle/solver/contact_loop.hpp>

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

// The unity build puts several test files in one translation unit: each file's names stay in
// its own namespace.
namespace TANGLE_TEST_UNIT {

using namespace tangle;
using namespace tangle::contact;
using Beam = beam::QuadraticBeam;

TEST_SUITE_BEGIN("solver");

namespace {

const beam::TwoLawKirchhoff<double> mat(1.0, 0.3);

beam::Fibre<Beam> straight(const Vec3<double>& a, const Vec3<double>& b, int n_el, double r) {
    return beam::make_straight_fibre<Beam>(a, b, n_el, r, mat);
}

using Crossing = FibreContact<Beam, RegularizedPenalty, RegularizedCoulomb>;
using CrossingModel = assembly::Model<assembly::ElasticFibres<Beam>, Crossing>;

/// The model as the solvers saw it before they measured equilibrium against the forces
/// present: it does not tell its force scale (Newton's tolerance is then relative to the
/// out-of-balance each solve starts from) nor its inverted elements.
template<class M>
struct Unscaled {
    M& m;
    Index size() const { return m.size(); }
    void assemble(const Vector& q, double lambda, bool matrix) { m.assemble(q, lambda, matrix); }
    const Vector& residual() const { return m.residual(); }
    const solver::SparseMatrix& matrix() const { return m.matrix(); }
    void commit(const Vector& q, double lambda) { m.commit(q, lambda); }
    void revert() { m.revert(); }
    void expand(const Vector& q, double lambda, Vector& qf) const { m.expand(q, lambda, qf); }
    const assembly::SparseSystem& system() const { return m.system(); }
    template<class F>
    void for_each_term(F&& f) {
        m.for_each_term(std::forward<F>(f));
    }
};

static_assert(solver::ForceScaledProblem<CrossingModel>);
static_assert(solver::AdmissibleProblem<CrossingModel>);
static_assert(!solver::ForceScaledProblem<Unscaled<CrossingModel>>);
static_assert(!solver::AdmissibleProblem<Unscaled<CrossingModel>>);

/// One accepted increment of a crossing run.
struct CrossingState {
    double lambda = 0;
    double normal = 0; ///< sum of w R_N over the contact elements
    double out_of_balance = 0;
    double slide = 0;
};

struct CrossingRun {
    bool completed = false;
    std::string message;
    std::vector<CrossingState> states;
    Vector q; ///< final state
    double largest_out_of_balance = 0;
    int cuts = 0;
};

/// Two crossing fibres, both clamped at their ends: l along y (length 0.8, 16 elements) 2 r
/// above m along x (length 1, 20 elements). Over lambda in [0, 1] l's ends are lowered by
/// 0.5 r (l presses on m), over [1, 2] they are moved along x by 0.15 (the crossing is
/// dragged along m, a kink in the prescribed path at lambda = 1; l's stretching stiffness is
/// ten thousand times the bending stiffness that carries the contact force). @p steps: the
/// increments' end points (empty: the stepper's adaptive steps from `so`).
template<bool scaled>
CrossingRun
crossing_run(double mu, const solver::SteppingOptions& so, const std::vector<double>& steps = {}) {
    constexpr double r = 0.01;
    constexpr double len = 0.8;
    const double delta = 0.5 * r;
    const double travel = 0.15;
    assembly::ElasticFibres<Beam> fibres(
        {straight({0.013, -0.5 * len, 2 * r}, {0.013, 0.5 * len, 2 * r}, 16, r),
         straight({-0.5, 0, 0}, {0.5, 0, 0}, 20, r)});
    const Vector ref = fibres.reference();
    assembly::DofMap dofs(fibres.dofs());
    bc::clamp(dofs, fibres, ref, 1, 0);
    bc::clamp(dofs, fibres, ref, 1, fibres.fibre(1).nodes() - 1);
    const int last = fibres.fibre(0).nodes() - 1;
    for (const int n : {0, last}) {
        const Index ix = fibres.dof(0, n, bc::x);
        const double xr = ref[ix];
        dofs.fix_motion(ix, [xr, travel](double l) { return xr + travel * std::max(l - 1, 0.0); });
        bc::fix_components(dofs, fibres, ref, 0, n, {bc::y, 3, 4, 5, 6, 7, 8});
        const Index iz = fibres.dof(0, n, bc::z);
        const double zr = ref[iz];
        dofs.fix_motion(iz, [zr, delta](double l) { return zr - delta * std::min(l, 1.0); });
    }
    DetectionSettings ds;
    ds.anchor_crossings = true;
    Crossing contact(
        fibres, geometry::PeriodicCell::open(Vec3<double>::Constant(10)),
        RegularizedPenalty(0.01 * r), RegularizedCoulomb(mu, 1e-3 * r),
        ContactSettings{.penalty = 1.0, .moving_points = true}, ds);
    CrossingModel model(std::move(dofs), ref, fibres, contact);
    Vector q = model.initial_guess();
    solver::Factorization<solver::Lu> lin;
    CrossingRun out;
    auto record = [&](const solver::IncrementRecord& rec, const Vector& qr) {
        double rn = 0;
        for (const auto& c : model.term<Crossing>().elements()) {
            rn += c.weight * c.normal_force;
        }
        // The out-of-balance against the forces present, whatever the solver measured.
        model.assemble(qr, rec.lambda, false);
        const double balance = model.residual().norm() / model.force_scale();
        out.largest_out_of_balance = std::max(out.largest_out_of_balance, balance);
        out.states.push_back({rec.lambda, rn, balance, rec.contact_slide});
        out.cuts += rec.cuts;
    };
    auto run = [&](auto& problem) {
        auto step = [&](auto& p, Vector& x, double l) {
            return solver::solve_contact_step(
                p, x, l, lin, solver::NewtonOptions{}, solver::ContactLoopOptions{});
        };
        if (steps.empty()) {
            solver::SteppingOptions o = so;
            o.lambda_end = 2.0;
            const auto rep = solver::solve_incremental_with(problem, q, 0.0, o, step, record);
            out.completed = rep.completed;
            out.message = rep.message;
            return;
        }
        // The given sequence: one call of the stepper per increment, its state carried on.
        solver::SteppingState state;
        double lambda = 0;
        for (const double next : steps) {
            solver::SteppingOptions o = so;
            o.lambda_end = next;
            o.initial_step = o.max_step = next - lambda;
            o.min_step = std::min(o.min_step, o.initial_step);
            const auto rep =
                solver::solve_incremental_with(problem, q, lambda, o, step, record, state);
            state.commit_start = false;
            state.step = 0;
            if (!rep.completed) {
                out.message = rep.message;
                return;
            }
            lambda = next;
        }
        out.completed = true;
    };
    if constexpr (scaled) {
        run(model);
    } else {
        Unscaled<CrossingModel> legacy{model};
        run(legacy);
    }
    out.q = q;
    return out;
}

/// The normal force of a reference run at lambda, linear between its increments.
double interpolate(const CrossingRun& ref, double lambda) {
    const auto& s = ref.states;
    if (lambda <= s.front().lambda) {
        return s.front().normal * lambda / s.front().lambda;
    }
    for (std::size_t i = 1; i < s.size(); ++i) {
        if (lambda <= s[i].lambda + 1e-12) {
            const double t = (lambda - s[i - 1].lambda) / (s[i].lambda - s[i - 1].lambda);
            return (1 - t) * s[i - 1].normal + t * s[i].normal;
        }
    }
    return s.back().normal;
}

/// Largest error of a run's normal force against the reference, over the reference's largest
/// normal force.
double worst_error(const CrossingRun& run, const CrossingRun& ref) {
    double peak = 0;
    for (const auto& st : ref.states) {
        peak = std::max(peak, st.normal);
    }
    double worst = 0;
    for (const auto& st : run.states) {
        worst = std::max(worst, std::abs(st.normal - interpolate(ref, st.lambda)) / peak);
    }
    return worst;
}

} // namespace

TEST_CASE("Equilibrium against the forces present: a crossing pressed and then dragged with the "
          "default adaptive steps follows a fine fixed-step reference within 1 % of the contact "
          "force, measured from each solve's start, the same steps accept states far off it") {
    solver::SteppingOptions fine;
    fine.initial_step = fine.max_step = 1.0 / 100;
    fine.growth = 1.0;
    for (const double mu : {0.0, 0.3}) {
        CAPTURE(mu);
        const CrossingRun ref = crossing_run<true>(mu, fine);
        INFO(ref.message);
        REQUIRE(ref.completed);
        REQUIRE(ref.states.size() >= 200);
        const CrossingRun adaptive = crossing_run<true>(mu, solver::SteppingOptions{});
        INFO(adaptive.message);
        REQUIRE(adaptive.completed);
        const CrossingRun legacy = crossing_run<false>(mu, solver::SteppingOptions{});
        const double e_new = worst_error(adaptive, ref);
        const double e_old = worst_error(legacy, ref);
        MESSAGE(
            "mu = ", mu, ": reference N(1) = ", interpolate(ref, 1.0),
            ", N(2) = ", interpolate(ref, 2.0), "; force scale criterion: ", adaptive.states.size(),
            " increments, ", adaptive.cuts, " cuts, worst |N - N_ref| / N_max = ", e_new,
            ", largest out-of-balance / F = ", adaptive.largest_out_of_balance,
            "; relative to each solve's start: ", legacy.states.size(), " increments, worst ",
            e_old, ", largest out-of-balance / F = ", legacy.largest_out_of_balance);
        CHECK(e_new < 1e-3);
        CHECK(adaptive.largest_out_of_balance <= 1e-4);
        // Measured from where each solve started (the large out-of-balance of an increment
        // that starts past the kink, or from a long step), the same run accepts states a
        // hundred times further out of balance, ten times further off the reference.
        CHECK(legacy.largest_out_of_balance > 1e-3);
        CHECK(e_old > 10 * e_new);
    }
}

TEST_CASE("Equilibrium against the forces present: the frictionless crossing driven through "
          "random step sequences ends in the same state") {
    solver::SteppingOptions so;
    so.min_step = 1e-4;
    const CrossingRun base = crossing_run<true>(0.0, so, {0.5, 1.0, 1.5, 2.0});
    INFO(base.message);
    REQUIRE(base.completed);
    const double n_end = base.states.back().normal;
    REQUIRE(n_end > 0);
    double worst_q = 0;
    double worst_n = 0;
    for (int trial = 0; trial < 4; ++trial) {
        std::vector<double> steps;
        double l = 0;
        while (l < 2.0 - 1e-9) {
            l = std::min(2.0, l + test::uniform(0.02, 0.4));
            steps.push_back(l);
        }
        const CrossingRun run = crossing_run<true>(0.0, so, steps);
        INFO(run.message);
        REQUIRE(run.completed);
        CHECK(run.largest_out_of_balance <= 1e-4);
        worst_q = std::max(worst_q, (run.q - base.q).cwiseAbs().maxCoeff());
        worst_n = std::max(worst_n, std::abs(run.states.back().normal / n_end - 1));
    }
    MESSAGE(
        "random step sequences: largest |q - q_base| = ", worst_q,
        ", largest |N / N_base - 1| = ", worst_n);
    // The state is unique (no friction): within the solvers' tolerances of each other.
    CHECK(worst_q < 1e-6);
    CHECK(worst_n < 1e-3);
}

namespace {

struct FoldRun {
    bool completed = false;
    solver::Failure failure = solver::Failure::none;
    std::string message;
    double last_lambda = 0;
    bool accepted_inverted = false;
};

/// A straight fibre (length 1, 4 elements) whose far end node is driven along the axis past
/// its other end, to -0.5 at lambda = 1, every other DOF of both end nodes held: its elements
/// reach zero length at lambda = 2 / 3 and would invert beyond.
template<bool admissible>
FoldRun fold_run() {
    assembly::ElasticFibres<Beam> fibres({straight({0, 0, 0}, {1, 0, 0}, 4, 0.01)});
    const Vector ref = fibres.reference();
    assembly::DofMap dofs(fibres.dofs());
    const int last = fibres.fibre(0).nodes() - 1;
    bc::clamp(dofs, fibres, ref, 0, 0);
    bc::fix_components(dofs, fibres, ref, 0, last, {bc::y, bc::z, 3, 4, 5, 6, 7, 8});
    const Index ix = fibres.dof(0, last, bc::x);
    dofs.fix_motion(ix, [](double l) { return 1.0 - 1.5 * l; });
    assembly::Model<assembly::ElasticFibres<Beam>> model(std::move(dofs), ref, fibres);
    Vector q = model.initial_guess();
    solver::Factorization<solver::Lu> lin;
    solver::SteppingOptions so;
    so.initial_step = so.max_step = 0.1;
    so.min_step = 1e-3;
    FoldRun out;
    auto record = [&](const solver::IncrementRecord& rec, const Vector& qr) {
        out.last_lambda = rec.lambda;
        out.accepted_inverted =
            out.accepted_inverted || !model.inadmissibility(qr, rec.lambda).empty();
    };
    auto solve = [&](auto& p, Vector& x, double l) {
        return solver::newton_solve(p, x, l, lin, solver::NewtonOptions{});
    };
    solver::SteppingReport rep;
    if constexpr (admissible) {
        rep = solver::solve_incremental_with(model, q, 0.0, so, solve, record);
    } else {
        Unscaled<decltype(model)> blind{model};
        rep = solver::solve_incremental_with(blind, q, 0.0, so, solve, record);
    }
    out.completed = rep.completed;
    out.failure = rep.failure;
    out.message = rep.message;
    return out;
}

} // namespace

TEST_CASE("An inverted element is never accepted: a fibre whose end is driven through its other "
          "end stops, with a cut and a message naming the element, before its elements invert") {
    const FoldRun run = fold_run<true>();
    MESSAGE("folded fibre: stopped at lambda = ", run.last_lambda, ": ", run.message);
    CHECK(!run.completed);
    CHECK(run.failure == solver::Failure::inverted);
    CHECK(run.message.find("inverted") != std::string::npos);
    CHECK(run.message.find("element") != std::string::npos);
    CHECK(!run.accepted_inverted);
    CHECK(run.last_lambda < 2.0 / 3.0);
    CHECK(run.last_lambda > 0.6);
    // Blind to inversion, the same stepper accepts folded states.
    const FoldRun blind = fold_run<false>();
    MESSAGE(
        "without the check: ", blind.completed ? "completed" : blind.message, ", last lambda ",
        blind.last_lambda);
    CHECK(blind.accepted_inverted);
}

TEST_SUITE_END();

} // namespace TANGLE_TEST_UNIT
