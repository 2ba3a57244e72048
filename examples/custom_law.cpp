// A user-written contact law plugged into tangle's contact-friction stack.
//
// HertzLikePenalty (below) is not part of the library: any type with shape(p) and energy(p)
// models contact::NormalLaw, and the whole solver (detection, contact elements, adaptive
// penalty, two-level loop, Newton) is instantiated for it at compile time. The example presses
// two clamped-clamped beams crossing at 90 degrees together, once with Durville's regularised
// penalty and once with the user's law, and prints the contact force, the deepest penetration
// against its target, the zone's final penalty and the solver's effort.
//
//   ./build/dev/examples/custom_law

#include <tangle/tangle.hpp>

#include <cmath>
#include <cstdio>
#include <numbers>

using namespace tangle;
using Beam = beam::QuadraticBeam;

/// R_N = kc p^(3/2): the exponent of Hertz's point contact between elastic bodies (a sphere-like
/// contact of crossing cylinders), smooth at p = 0 like the regularised penalty.
struct HertzLikePenalty {
    contact::NormalResponse shape(double p) const noexcept {
        if (!(p > 0)) {
            return {0.0, 0.0};
        }
        const double s = std::sqrt(p);
        return {p * s, 1.5 * s};
    }
    double energy(double p) const noexcept { return p > 0 ? 0.4 * p * p * std::sqrt(p) : 0.0; }
};
static_assert(contact::NormalLaw<HertzLikePenalty>);

template<contact::NormalLaw Law>
void press(const char* name, Law law, double kc0) {
    const double r = 0.02;
    const double gap0 = 0.02 * r;
    const double delta = gap0 + 1.5 * r;
    const beam::TwoLawKirchhoff<double> mat(1.0, 0.3);
    assembly::ElasticFibres<Beam> fibres(
        {beam::make_straight_fibre<Beam>({-0.5, 0, 0}, {0.5, 0, 0}, 8, r, mat),
         beam::make_straight_fibre<Beam>(
             {0, -0.5, 2 * r + gap0}, {0, 0.5, 2 * r + gap0}, 8, r, mat)});
    const Vector ref = fibres.reference();
    assembly::DofMap dofs(fibres.dofs());
    const int last = fibres.fibre(0).nodes() - 1;
    for (const int n : {0, last}) {
        bc::clamp(dofs, fibres, ref, 0, n);
        bc::clamp(dofs, fibres, ref, 1, n);
        const Index iz = fibres.dof(1, n, bc::z);
        dofs.set_fixed_value(iz, ref[iz], -delta); // the upper beam's ends go down by delta
    }
    using Contact = contact::FibreContact<Beam, Law, contact::RegularizedCoulomb>;
    contact::ContactSettings cs;
    cs.penalty = kc0;
    cs.penetration_target = 0.05;
    Contact term(
        fibres, geometry::PeriodicCell::open(Vec3<double>::Constant(4)), law,
        contact::RegularizedCoulomb(0.2, 0.01 * r), cs);
    assembly::Model<assembly::ElasticFibres<Beam>, Contact> model(
        std::move(dofs), ref, fibres, term);
    Vector q = model.initial_guess();
    solver::Factorization<solver::Lu> lin; // friction: unsymmetric tangent
    solver::SteppingOptions so;
    so.initial_step = 0.25;
    const auto rep = solver::solve_contact_incremental(
        model, q, 0.0, lin, so, solver::NewtonOptions{}, solver::ContactLoopOptions{},
        [](const auto&, const auto&) {});
    const auto& c = model.template term<Contact>();
    double force = 0;
    for (const auto& e : c.elements()) {
        force -= e.force_on_l().z();
    }
    std::printf(
        "%-22s %-9s F = %.4e   p_max / target = %.3f   kc = %.4e   increments %zu   Newton "
        "iterations %d\n",
        name, rep.completed ? "converged" : "FAILED", force, c.penetration_ratio(),
        c.zones().empty() ? 0.0 : c.zones().front().kc, rep.increments.size(),
        rep.total_iterations);
}

int main() {
    std::printf("Two clamped beams crossing at 90 degrees, pressed together (E = 1, r = 0.02)\n");
    press("regularised penalty", contact::RegularizedPenalty(0.01 * 0.02), 0.01);
    // kc of the p^(3/2) law has other units (force / length^2.5): start it so that the same
    // penetration gives the same reaction as the linear branch at the target.
    press("user's Hertz-like law", HertzLikePenalty{}, 0.01 / std::sqrt(0.05 * 0.02));
    return 0;
}
