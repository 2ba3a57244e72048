#pragma once
// A straight cantilever along x (g1 = y, g2 = z), clamped at x = 0, for the patch and
// large-deformation tests.

#include <tangle/assembly/elastic_fibres.hpp>
#include <tangle/assembly/model.hpp>
#include <tangle/bc/loads.hpp>
#include <tangle/bc/supports.hpp>
#include <tangle/beam/fibre.hpp>
#include <tangle/solver/load_stepping.hpp>

namespace tangle::test {

template<class Element>
using CantileverModel =
    assembly::Model<assembly::ElasticFibres<Element>, bc::NodalLoads, bc::EndMoment>;

/// Builds the model; the end moment (about @p moment_axis, on the tip's g1 or g2) starts at 0.
template<class Element>
CantileverModel<Element> make_cantilever(
    double length,
    double radius,
    int n_elements,
    const beam::TwoLawKirchhoff<double>& material,
    bool clamp_root = true,
    Vec3<double> moment_axis = Vec3<double>::UnitZ(),
    double moment = 0.0,
    beam::BeamIntegration integration = {}) {
    auto fibre = beam::make_straight_fibre<Element>(
        Vec3<double>::Zero(), Vec3<double>(length, 0, 0), n_elements, radius, material,
        Vec3<double>::UnitY(), integration);
    assembly::ElasticFibres<Element> fibres({std::move(fibre)});
    const Vector ref = fibres.reference();
    assembly::DofMap dofs(fibres.dofs());
    if (clamp_root) {
        bc::clamp(dofs, fibres, ref, 0, 0);
    }
    const int tip = fibres.fibre(0).nodes() - 1;
    // The moment acts on the section vector normal to the axis: g1 (= y) unless the axis is y.
    const int g = std::abs(moment_axis.normalized().y()) > 0.5 ? 6 : 3;
    const Index gdof = fibres.dof(0, tip, g);
    bc::EndMoment m(gdof, moment_axis, moment, ref.segment<3>(gdof));
    return CantileverModel<Element>(std::move(dofs), ref, std::move(fibres), bc::NodalLoads{}, m);
}

template<class Element>
int tip_node(const CantileverModel<Element>& m) {
    return m.template term<assembly::ElasticFibres<Element>>().fibre(0).nodes() - 1;
}

/// Solves from the reference to lambda = 1; returns the full final configuration.
template<class Model>
Vector solve_to_end(
    Model& model,
    solver::SteppingOptions stepping = {},
    solver::NewtonOptions newton = {},
    solver::SteppingReport* report = nullptr) {
    Vector q = model.initial_guess();
    solver::Factorization<solver::Ldlt> lin;
    auto rep = solver::solve_incremental(
        model, q, 0.0, lin, stepping, newton, [](const auto&, const auto&) {});
    if (report != nullptr) {
        *report = rep;
    }
    Vector full;
    model.expand(q, rep.lambda, full);
    return full;
}

} // namespace tangle::test
