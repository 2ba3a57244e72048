// ElasticFibres' travel measure of the section outlines (solver::NewtonOptions::travel): a
// translation counts by its largest component, a turn of the sections by how far it moves
// their outlines, tied DOFs once, prescribed DOFs not at all.
#include <tangle/assembly/dof_map.hpp>
#include <tangle/assembly/elastic_fibres.hpp>
#include <tangle/beam/fibre.hpp>
#include <tangle/solver/newton.hpp>

#include <doctest/doctest.h>

#include <cmath>
#include <vector>

// The unity build puts several test files in one translation unit: each file's names stay in
// its own namespace.
namespace TANGLE_TEST_UNIT {

using namespace tangle;

TEST_SUITE_BEGIN("assembly");

TEST_CASE("ElasticFibres::surface_travel: centre-line motions at weight 1, section vectors at "
          "the fibre radius, tied DOFs once, prescribed ones left out") {
    using Element = beam::QuadraticBeam;
    const beam::TwoLawKirchhoff<double> mat(1.0, 0.3);
    const double ra = 0.02;
    const double rb = 0.05;
    std::vector<beam::Fibre<Element>> list;
    list.push_back(beam::make_straight_fibre<Element>(
        Vec3<double>::Zero(), Vec3<double>(1, 0, 0), 2, ra, mat, Vec3<double>::UnitY()));
    list.push_back(beam::make_straight_fibre<Element>(
        Vec3<double>(0, 1, 0), Vec3<double>(1, 1, 0), 2, rb, mat, Vec3<double>::UnitY()));
    assembly::ElasticFibres<Element> fibres(std::move(list));
    const Vector ref = fibres.reference();
    assembly::DofMap dofs(fibres.dofs());
    // Fibre 0's first node held; the g1_x of fibre 1's last node tied to fibre 0's last node.
    for (int c = 0; c < 9; ++c) {
        dofs.fix(fibres.dof(0, 0, c), ref[fibres.dof(0, 0, c)]);
    }
    const int last = fibres.fibre(1).nodes() - 1;
    dofs.tie(fibres.dof(1, last, 3), fibres.dof(0, last, 3), 0.0);
    dofs.finalize();
    const auto w = fibres.surface_travel(dofs);
    const solver::MaxAbsOver travel{w.indices, w.weights};
    REQUIRE(w.indices.size() == w.weights.size());
    // Every free or tied DOF once: 9 per node, less the 9 held, less the tied one.
    const auto nodes = static_cast<std::size_t>(fibres.nodes());
    CHECK(w.indices.size() == 9 * nodes - 9 - 1);
    CHECK(static_cast<Index>(w.indices.size()) == dofs.free_size());

    // A rigid translation of fibre 1 by (0, 0, 0.003): travel 0.003.
    Vector dq = Vector::Zero(dofs.free_size());
    for (int n = 0; n < fibres.fibre(1).nodes(); ++n) {
        dq[dofs.reduced(fibres.dof(1, n, 2))] = 0.003;
    }
    CHECK(travel(dq) == doctest::Approx(0.003));
    // Fibre 1's sections turned by 0.1 rad about its axis: g1 = y moves by about 0.1 along z,
    // the outline by rb times that.
    dq.setZero();
    for (int n = 0; n < fibres.fibre(1).nodes(); ++n) {
        dq[dofs.reduced(fibres.dof(1, n, 5))] = std::sin(0.1);
        dq[dofs.reduced(fibres.dof(1, n, 7))] = -std::sin(0.1);
    }
    CHECK(travel(dq) == doctest::Approx(rb * std::sin(0.1)));
    // The tied DOF counts once, at the larger radius of the two nodes it carries.
    dq.setZero();
    dq[dofs.reduced(fibres.dof(0, last, 3))] = 0.2;
    CHECK(travel(dq) == doctest::Approx(rb * 0.2));
    // The positions alone (reduced_position_dofs) do not see a turn.
    const solver::MaxAbsOver positions{fibres.reduced_position_dofs(dofs), {}};
    CHECK(positions(dq) == 0.0);
}

TEST_SUITE_END();

} // namespace TANGLE_TEST_UNIT
