// Builds against the installed headers. Runs the README's usage example (a cantilever under a
// tip load) and checks it against P L^3 / (3 E I).
#include <tangle/tangle.hpp>

#include <cmath>
#include <cstdio>
#include <numbers>

int main() {
    using namespace tangle;
    // --- the README example, verbatim ---
    const beam::TwoLawKirchhoff<double> steel(2.1e5, 0.3);
    auto fibre = beam::make_straight_fibre<beam::QuadraticBeam>(
        Vec3<double>::Zero(), Vec3<double>(1, 0, 0), 20, 0.01, steel);
    assembly::ElasticFibres<beam::QuadraticBeam> fibres({fibre});
    assembly::DofMap dofs(fibres.dofs());
    bc::clamp(dofs, fibres, fibres.reference(), 0, 0);
    bc::NodalLoads loads;
    loads.add(fibres.dof(0, 40, bc::y), 1e-4);
    assembly::Model model(dofs, fibres.reference(), fibres, loads);
    Vector q = model.initial_guess();
    solver::Factorization<solver::Ldlt> lin;
    auto report = solver::solve_incremental(
        model, q, 0.0, lin, {}, {}, [](const solver::IncrementRecord& r, const Vector&) {
            std::printf(
                "increment %d: lambda %.2f, %d Newton iterations\n", r.index, r.lambda,
                r.iterations);
        });
    // --- end of the example ---
    Vector full;
    model.expand(q, 1.0, full);
    const double ei = 2.1e5 * std::numbers::pi * std::pow(0.01, 4) / 4;
    const double ratio = full[fibres.dof(0, 40, bc::y)] / (1e-4 / (3 * ei));
    std::printf("tangle consumer: tip deflection / (P L^3 / 3EI) = %.5f\n", ratio);
    return report.completed && std::abs(ratio - 1) < 0.01 ? 0 : 1;
}
