// Compile-time probe (bench/compile_time.sh): a program that uses the beam and solver headers
// only. A cantilever of quadratic enriched-kinematics elements under a tip load of 2 EI / L^2,
// solved by load stepping; prints the tip deflection (the elastica: 0.49346 L, Mattiasson 1981).
#include <tangle/assembly/dof_map.hpp>
#include <tangle/assembly/elastic_fibres.hpp>
#include <tangle/assembly/model.hpp>
#include <tangle/bc/loads.hpp>
#include <tangle/bc/supports.hpp>
#include <tangle/beam/fibre.hpp>
#include <tangle/solver/load_stepping.hpp>

#include <cmath>
#include <cstdio>
#include <numbers>

int main() {
    using namespace tangle;
    using Element = beam::QuadraticBeam;
    const beam::TwoLawKirchhoff<double> mat(1.0, 0.3);
    const double r = 0.01;
    const double ei = std::numbers::pi * std::pow(r, 4) / 4;
    assembly::ElasticFibres<Element> fibres({beam::make_straight_fibre<Element>(
        Vec3<double>::Zero(), Vec3<double>(1, 0, 0), 8, r, mat, Vec3<double>::UnitY())});
    const Vector ref = fibres.reference();
    assembly::DofMap dofs(fibres.dofs());
    bc::clamp(dofs, fibres, ref, 0, 0);
    bc::NodalLoads loads;
    const Index tip = fibres.dof(0, fibres.fibre(0).nodes() - 1, 1);
    loads.add(tip, 2.0 * ei);
    assembly::Model<assembly::ElasticFibres<Element>, bc::NodalLoads> model(
        std::move(dofs), ref, fibres, loads);
    Vector q = model.initial_guess();
    solver::Factorization<solver::Ldlt> lin;
    solver::SteppingOptions so;
    so.initial_step = 0.1;
    const auto rep = solver::solve_incremental(
        model, q, 0.0, lin, so, solver::NewtonOptions{}, [](const auto&, const auto&) {});
    Vector full;
    model.expand(q, 1.0, full);
    std::printf(
        "%s: tip deflection %.5f L (elastica 0.49346)\n",
        rep.completed ? "converged" : "not converged", full[tip]);
    return rep.completed ? 0 : 1;
}
