// Compile-time probe (bench/compile_time.sh): a program that uses the whole contact stack (beam,
// contact detection, contact-friction term, contact loop). A fibre pressed onto a clamped
// perpendicular one by its ends, with moving contact points; prints the contact force.
#include <tangle/assembly/model.hpp>
#include <tangle/bc/supports.hpp>
#include <tangle/beam/fibre.hpp>
#include <tangle/contact/fibre_contact.hpp>
#include <tangle/solver/contact_loop.hpp>

#include <cstdio>

int main() {
    using namespace tangle;
    using Element = beam::QuadraticBeam;
    using Contact = contact::FibreContact<Element>;
    const beam::TwoLawKirchhoff<double> mat(1.0, 0.3);
    const double r = 0.01;
    assembly::ElasticFibres<Element> fibres(
        {beam::make_straight_fibre<Element>(
             Vec3<double>(0.013, -0.4, 2.2 * r), Vec3<double>(0.013, 0.4, 2.2 * r), 16, r, mat,
             Vec3<double>::UnitX()),
         beam::make_straight_fibre<Element>(
             Vec3<double>(-0.5, 0, 0), Vec3<double>(0.5, 0, 0), 20, r, mat,
             Vec3<double>::UnitY())});
    const Vector ref = fibres.reference();
    assembly::DofMap dofs(fibres.dofs());
    for (int n = 0; n < fibres.fibre(1).nodes(); ++n) {
        bc::clamp(dofs, fibres, ref, 1, n);
    }
    // Fibre 0's ends held in their sections and lowered by r.
    for (const int n : {0, fibres.fibre(0).nodes() - 1}) {
        bc::fix_components(dofs, fibres, ref, 0, n, {0, 1, 3, 4, 5, 6, 7, 8});
        const Index iz = fibres.dof(0, n, 2);
        const double z0 = ref[iz];
        dofs.fix_motion(iz, [z0, r](double l) { return z0 - r * l; });
    }
    contact::DetectionSettings detection;
    detection.anchor_crossings = true;
    Contact term(
        fibres, geometry::PeriodicCell::open(Vec3<double>::Constant(10)),
        contact::RegularizedPenalty(0.01 * r), contact::RegularizedCoulomb(0.2, 1e-3 * r),
        contact::ContactSettings{.penalty = 1.0, .moving_points = true}, detection);
    assembly::Model<assembly::ElasticFibres<Element>, Contact> model(
        std::move(dofs), ref, fibres, term);
    Vector q = model.initial_guess();
    solver::Factorization<solver::Lu> lin;
    solver::SteppingOptions so;
    so.initial_step = 0.25;
    solver::NewtonOptions no;
    no.damping = 1e-3;
    const auto rep = solver::solve_contact_incremental(
        model, q, 0.0, lin, so, no, solver::ContactLoopOptions{}, [](const auto&, const auto&) {});
    double force = 0;
    for (const auto& c : model.term<Contact>().elements()) {
        force += c.weight * c.normal_force;
    }
    std::printf(
        "%s: contact force %.6g E r^2\n", rep.completed ? "converged" : "not converged",
        force / (r * r));
    return rep.completed ? 0 : 1;
}
