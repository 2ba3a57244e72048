#pragma once
// A two-ply rope: two straight fibres side by side along z, clamped at z = 0, whose top sections
// are turned together about the common axis (centres on a circle, section vectors rotated, top
// height held). Shared by the contact tests and the contact-solve benchmark.

#include <tangle/assembly/model.hpp>
#include <tangle/bc/supports.hpp>
#include <tangle/beam/fibre.hpp>
#include <tangle/contact/centreline.hpp>
#include <tangle/contact/fibre_contact.hpp>
#include <tangle/solver/contact_loop.hpp>

#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

namespace tangle::test {

struct RopeRun {
    bool completed = false;
    std::string message;
    std::size_t increments = 0;
    int iterations = 0;
    double seconds = 0;
    double min_distance = 0;
    double allowed = 0;
    Vec3<double> force_0 = Vec3<double>::Zero(), force_1 = Vec3<double>::Zero();
    double force_scale = 0;
    double penetration_ratio = 0;
    double rebuild_change = 0; ///< |r_after - r_before| / force scale for a rebuild in place
    std::vector<solver::IncrementRecord> records;
    Index dofs = 0;
};

/// Two straight fibres side by side along z, clamped at z = 0; their top sections are turned
/// together by `turns` full turns about the common axis (centres on a circle, section vectors
/// rotated), the top height held: a two-ply rope.
template<class Beam, class Law>
RopeRun twist_rope(int n_el, double turns, Law friction, double step, double r = 0.02) {
    using namespace tangle::contact;
    const beam::TwoLawKirchhoff<double> mat(1.0, 0.3);
    const geometry::PeriodicCell box = geometry::PeriodicCell::open(Vec3<double>::Constant(10));
    auto straight = [&](const Vec3<double>& a, const Vec3<double>& b, int n) {
        return beam::make_straight_fibre<Beam>(a, b, n, r, mat);
    };
    auto net_force = [](const Vector& rf, const assembly::ElasticFibres<Beam>& fb, std::size_t f) {
        Vec3<double> s = Vec3<double>::Zero();
        for (int n = 0; n < fb.fibre(f).nodes(); ++n) {
            s += rf.segment<3>(fb.dof(f, n, 0));
        }
        return s;
    };
    const double length = 1.0;
    const double half = 1.001 * r; // centres 2.002 r apart
    RopeRun out;
    assembly::ElasticFibres<Beam> fibres(
        {straight({half, 0, 0}, {half, 0, length}, n_el),
         straight({-half, 0, 0}, {-half, 0, length}, n_el)});
    const Vector ref = fibres.reference();
    assembly::DofMap dofs(fibres.dofs());
    const int top = fibres.fibre(0).nodes() - 1;
    for (std::size_t f = 0; f < 2; ++f) {
        bc::clamp(dofs, fibres, ref, f, 0);
        for (int c = 0; c < 9; ++c) {
            const Index i = fibres.dof(f, top, c);
            const Vec3<double> v = ref.segment<3>(fibres.dof(f, top, 3 * (c / 3)));
            const int axis = c % 3;
            const bool centre = c < 3;
            dofs.fix_motion(i, [v, axis, centre, turns, length](double l) {
                const double a = 2 * std::numbers::pi * turns * l;
                const Vec3<double> w(
                    std::cos(a) * v.x() - std::sin(a) * v.y(),
                    std::sin(a) * v.x() + std::cos(a) * v.y(), centre ? length : v.z());
                return w[axis];
            });
        }
    }
    ContactSettings cs;
    cs.penalty = 1.0;
    cs.penetration_target = 0.05;
    using Term = FibreContact<Beam, RegularizedPenalty, Law>;
    Term contact(fibres, box, RegularizedPenalty(0.01 * r), friction, cs);
    assembly::Model<assembly::ElasticFibres<Beam>, Term> model(
        std::move(dofs), ref, fibres, contact);
    Vector q = model.initial_guess();
    out.dofs = q.size();
    solver::SteppingOptions so;
    so.initial_step = step;
    so.max_step = step;
    const auto t0 = std::chrono::steady_clock::now();
    auto run = [&](auto& lin) {
        return solver::solve_contact_incremental(
            model, q, 0.0, lin, so, solver::NewtonOptions{}, solver::ContactLoopOptions{},
            [&](const solver::IncrementRecord& rec, const auto&) { out.records.push_back(rec); });
    };
    solver::SteppingReport rep;
    if constexpr (Term::symmetric) {
        solver::Factorization<solver::Ldlt> lin;
        rep = run(lin);
    } else {
        solver::Factorization<solver::Lu> lin;
        rep = run(lin);
    }
    out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    out.completed = rep.completed;
    out.message = rep.message;
    out.increments = rep.increments.size();
    out.iterations = rep.total_iterations;
    // Centre-line distance: every node of fibre 0 against the closest point of fibre 1.
    Vector qf;
    model.expand(q, rep.lambda, qf);
    const CentrelineView<Beam> v0(fibres, 0, qf);
    const CentrelineView<Beam> v1(fibres, 1, qf);
    out.min_distance = std::numeric_limits<double>::infinity();
    for (int k = 1; k < 8 * n_el; ++k) {
        const double s = v0.length() * k / (8 * n_el);
        const Vec3<double> p = v0.position(s);
        const double t = v1.closest_abscissa(p, 0, v1.length());
        out.min_distance = std::min(out.min_distance, (v1.position(t) - p).norm());
    }
    out.allowed = 2 * r - cs.penetration_target * r;
    const Vector& rf = model.template term_residual<Term>(q, rep.lambda);
    out.force_0 = net_force(rf, fibres, 0);
    out.force_1 = net_force(rf, fibres, 1);
    const auto& t = model.template term<Term>();
    out.force_scale = t.force_scale();
    out.penetration_ratio = t.penetration_ratio();
    // Rebuild the contact elements at the converged, committed state: no force may change.
    const Vector before = rf;
    model.template term<Term>().refresh_elements(qf, rep.lambda);
    const Vector& after = model.template term_residual<Term>(q, rep.lambda);
    out.rebuild_change = (after - before).norm() / out.force_scale;
    return out;
}

} // namespace tangle::test
