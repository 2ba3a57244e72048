// Large-deformation benchmarks of the enriched beam: roll-up under an end moment
// (Simo & Vu-Quoc 1986) and the elastica under a dead tip force (Mattiasson 1981).
#include <tangle/beam/enriched_beam.hpp>

#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <support/cantilever.hpp>
#include <support/elastica.hpp>
#include <vector>

// The unity build puts several test files in one translation unit: each file's names stay in
// its own namespace.
namespace TANGLE_TEST_UNIT {

using namespace tangle;
using namespace tangle::beam;

TEST_SUITE_BEGIN("beam");

TEST_CASE("Elastica reference solver reproduces Mattiasson's table") {
    // (lambda: v/L, u/L, tip rotation), Mattiasson (1981).
    const std::array<std::array<double, 4>, 4> table{{
        {1, 0.30172, 0.05643, 0.46135},
        {2, 0.49346, 0.16064, 0.78175},
        {5, 0.71379, 0.38763, 1.21537},
        {10, 0.81061, 0.55500, 1.43029},
    }};
    for (const auto& row : table) {
        CAPTURE(row[0]);
        const auto tip = test::elastica_tip(row[0]);
        CHECK(tip.v == doctest::Approx(row[1]).epsilon(2e-5));
        CHECK(tip.u == doctest::Approx(row[2]).epsilon(2e-4));
        CHECK(tip.theta == doctest::Approx(row[3]).epsilon(2e-5));
    }
}

TEST_CASE_TEMPLATE(
    "EnrichedBeam: roll-up into a full circle under M = 2 pi E I / L",
    Element,
    QuadraticBeam,
    CubicBeam) {
    const double length = 1.0;
    const double r = length / 1000; // slender: the SVK bending nonlinearity is O((r kappa)^2)
    const TwoLawKirchhoff<double> mat(1.0, 0.3);
    const double ei = mat.young() * std::numbers::pi * std::pow(r, 4) / 4;
    auto model = test::make_cantilever<Element>(
        length, r, 20, mat, true, Vec3<double>::UnitZ(), 2 * std::numbers::pi * ei / length);
    auto& fibres = model.template term<assembly::ElasticFibres<Element>>();
    const int tip = test::tip_node(model);
    solver::SteppingOptions so;
    so.initial_step = 0.1;
    so.max_step = 0.1;
    solver::NewtonOptions no;
    no.line_search = false;
    solver::SteppingReport rep;
    const Vector q = test::solve_to_end(model, so, no, &rep);
    REQUIRE(rep.completed);
    CHECK(q.segment<3>(fibres.dof(0, tip, bc::x)).norm() < 1e-3 * length);
    // Section vectors back to their reference directions, within 1e-3 of the full turn.
    const Vec3<double> g1 = q.segment<3>(fibres.dof(0, tip, bc::g1x));
    const Vec3<double> g2 = q.segment<3>(fibres.dof(0, tip, bc::g2x));
    const double turn_tolerance = 2 * std::numbers::pi * 1e-3;
    CHECK(std::acos(std::min(1.0, g1.normalized().dot(Vec3<double>::UnitY()))) < turn_tolerance);
    CHECK(std::acos(std::min(1.0, g2.normalized().dot(Vec3<double>::UnitZ()))) < turn_tolerance);
    // The end section turned by one full turn (to O((r kappa)^2) of the SVK bending law).
    CHECK(
        model.template term<bc::EndMoment>().angle(q) / (2 * std::numbers::pi)
        == doctest::Approx(1.0).epsilon(1e-3));
}

TEST_CASE("EnrichedBeam: large-deflection cantilever against the elastica, converging in h") {
    const double length = 1.0;
    const double r = length / 200;
    const TwoLawKirchhoff<double> mat(1.0, 0.3);
    const double ei = mat.young() * std::numbers::pi * std::pow(r, 4) / 4;
    for (double lambda : {1.0, 2.0, 5.0, 10.0}) {
        CAPTURE(lambda);
        const auto ref = test::elastica_tip(lambda);
        std::vector<double> errors;
        for (int n_el : {4, 8, 16}) {
            CAPTURE(n_el);
            auto model = test::make_cantilever<QuadraticBeam>(length, r, n_el, mat);
            auto& fibres = model.term<assembly::ElasticFibres<QuadraticBeam>>();
            const int tip = test::tip_node(model);
            model.term<bc::NodalLoads>().add(
                fibres.dof(0, tip, bc::y), lambda * ei / (length * length));
            solver::SteppingOptions so;
            so.initial_step = 0.25;
            solver::NewtonOptions no;
            no.line_search = false;
            solver::SteppingReport rep;
            const Vector q = test::solve_to_end(model, so, no, &rep);
            REQUIRE(rep.completed);
            const double v = q[fibres.dof(0, tip, bc::y)] / length;
            const double u = 1.0 - q[fibres.dof(0, tip, bc::x)] / length;
            errors.push_back(std::max(std::abs(v / ref.v - 1), std::abs(u / ref.u - 1)));
        }
        MESSAGE(
            "lambda = ", lambda, ": relative tip errors (4, 8, 16 elements) = ", errors[0], ", ",
            errors[1], ", ", errors[2]);
        CHECK(errors.back() < 2e-3);
        CHECK(errors[1] < 0.5 * errors[0]);
        CHECK(errors[2] < 0.5 * errors[1]);
    }
}

TEST_SUITE_END();

} // namespace TANGLE_TEST_UNIT
