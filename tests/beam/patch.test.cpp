// Patch tests of the enriched beam on a straight fibre: axial, bending, torsion stiffness and
// the small-deflection cantilever (Durville 2004; DESIGN.md section 1).
#include <tangle/assembly/elastic_fibres.hpp>
#include <tangle/beam/enriched_beam.hpp>

#include <doctest/doctest.h>

#include <cmath>
#include <numbers>
#include <support/cantilever.hpp>

// The unity build puts several test files in one translation unit: each file's names stay in
// its own namespace.
namespace TANGLE_TEST_UNIT {

using namespace tangle;
using namespace tangle::beam;
using test::make_cantilever;

TEST_SUITE_BEGIN("beam");

namespace {
constexpr double pi = std::numbers::pi;
}

TEST_CASE_TEMPLATE(
    "EnrichedBeam: axial stiffness EA and section contraction nu eps",
    Element,
    LinearBeam,
    QuadraticBeam,
    CubicBeam) {
    const double length = 1.0;
    const double r = 0.02;
    const double young = 1.0e3;
    for (double nu : {0.0, 0.3, 0.45}) {
        CAPTURE(nu);
        const TwoLawKirchhoff<double> mat(young, nu);
        auto model = make_cantilever<Element>(length, r, 4, mat, false);
        auto& fibres = model.template term<assembly::ElasticFibres<Element>>();
        const Vector ref = model.reference();
        const int tip = test::tip_node(model);
        auto& dofs = model.dofs();
        // Rigid modes only: root centre, twist and tilt of the root section, tip centre y, z.
        bc::fix_components(
            dofs, fibres, ref, 0, 0, {bc::x, bc::y, bc::z, bc::g1x, bc::g1z, bc::g2x});
        bc::fix_components(dofs, fibres, ref, 0, tip, {bc::y, bc::z});
        const double area = pi * r * r;
        const double eps = 1e-5;
        const double force = young * area * eps;
        model.template term<bc::NodalLoads>().add(fibres.dof(0, tip, bc::x), force);
        const Vector q = test::solve_to_end(model);
        const double u = q[fibres.dof(0, tip, bc::x)] - length;
        // Uniaxial St Venant-Kirchhoff: F = E A (1 + e)(e + e^2 / 2).
        CHECK(force * length / (young * area * u) == doctest::Approx(1.0).epsilon(2e-4));
        // Section contraction |g1| - 1 = -nu eps (+ O(eps^2)), at every node.
        for (int n = 0; n < fibres.fibre(0).nodes(); ++n) {
            const double g1 = q.segment<3>(fibres.dof(0, n, bc::g1x)).norm();
            const double g2 = q.segment<3>(fibres.dof(0, n, bc::g2x)).norm();
            CHECK((g1 - 1.0) == doctest::Approx(-nu * eps).epsilon(0.01).scale(1e-9));
            CHECK((g2 - 1.0) == doctest::Approx(-nu * eps).epsilon(0.01).scale(1e-9));
        }
    }
}

TEST_CASE_TEMPLATE(
    "EnrichedBeam: bending stiffness EI free of Poisson locking (nu = 0.3 and 0.45)",
    Element,
    QuadraticBeam,
    CubicBeam) {
    const double length = 1.0;
    const double r = 0.01;
    const double young = 1.0e3;
    for (double nu : {0.3, 0.45}) {
        CAPTURE(nu);
        const TwoLawKirchhoff<double> mat(young, nu);
        const double ei = young * pi * std::pow(r, 4) / 4;
        const double moment = 1e-4 * ei / length; // tip rotation 1e-4 rad
        auto model =
            make_cantilever<Element>(length, r, 4, mat, true, Vec3<double>::UnitZ(), moment);
        auto& fibres = model.template term<assembly::ElasticFibres<Element>>();
        const int tip = test::tip_node(model);
        const Vector q = test::solve_to_end(model);
        const Vec3<double> g1 = q.segment<3>(fibres.dof(0, tip, bc::g1x));
        const double theta = std::atan2(-g1.x(), g1.y());
        CHECK(theta / (moment * length / ei) == doctest::Approx(1.0).epsilon(0.01));
        const double v = q[fibres.dof(0, tip, bc::y)];
        CHECK(v / (moment * length * length / (2 * ei)) == doctest::Approx(1.0).epsilon(0.01));
    }
}

TEST_CASE_TEMPLATE(
    "EnrichedBeam: torsional stiffness GJ of the disk", Element, QuadraticBeam, CubicBeam) {
    const double length = 1.0;
    const double r = 0.01;
    const TwoLawKirchhoff<double> mat(1.0e3, 0.3);
    const double gj = mat.shear_modulus() * pi * std::pow(r, 4) / 2;
    const double torque = 1e-4 * gj / length;
    auto model = make_cantilever<Element>(length, r, 4, mat, true, Vec3<double>::UnitX(), torque);
    auto& fibres = model.template term<assembly::ElasticFibres<Element>>();
    const int tip = test::tip_node(model);
    const Vector q = test::solve_to_end(model);
    const Vec3<double> g1 = q.segment<3>(fibres.dof(0, tip, bc::g1x));
    const double phi = std::atan2(g1.z(), g1.y());
    CHECK(phi / (torque * length / gj) == doctest::Approx(1.0).epsilon(0.01));
}

TEST_CASE_TEMPLATE(
    "EnrichedBeam: small-deflection cantilever P L^3 / (3 E I), L / r = 100, no shear locking",
    Element,
    QuadraticBeam,
    CubicBeam) {
    const double length = 1.0;
    const double r = 0.01;
    const TwoLawKirchhoff<double> mat(1.0e3, 0.3);
    const double ei = mat.young() * pi * std::pow(r, 4) / 4;
    for (int n_el : {2, 4, 8}) {
        CAPTURE(n_el);
        auto model = make_cantilever<Element>(length, r, n_el, mat);
        auto& fibres = model.template term<assembly::ElasticFibres<Element>>();
        const int tip = test::tip_node(model);
        const double p = 1e-5 * 3 * ei / (length * length); // deflection 1e-5 L
        model.template term<bc::NodalLoads>().add(fibres.dof(0, tip, bc::y), p);
        const Vector q = test::solve_to_end(model);
        const double v = q[fibres.dof(0, tip, bc::y)];
        const double euler = p * std::pow(length, 3) / (3 * ei);
        CHECK(v / euler == doctest::Approx(1.0).epsilon(0.01));
    }
}

TEST_CASE("EnrichedBeam: full integration locks, selective reduced integration does not") {
    // The locking that BeamIntegration::reduced removes is real: with full integration two
    // quadratic elements are 6 % too stiff at L / r = 100.
    const TwoLawKirchhoff<double> mat(1.0e3, 0.3);
    const double r = 0.01;
    const double ei = mat.young() * pi * std::pow(r, 4) / 4;
    auto ratio = [&](BeamIntegration::Reduced red) {
        BeamIntegration in;
        in.reduced = red;
        auto model =
            make_cantilever<QuadraticBeam>(1.0, r, 2, mat, true, Vec3<double>::UnitZ(), 0.0, in);
        auto& fibres = model.term<assembly::ElasticFibres<QuadraticBeam>>();
        const double p = 1e-5 * 3 * ei;
        model.term<bc::NodalLoads>().add(fibres.dof(0, test::tip_node(model), bc::y), p);
        const Vector q = test::solve_to_end(model);
        return q[fibres.dof(0, test::tip_node(model), bc::y)] / (p / (3 * ei));
    };
    CHECK(ratio(BeamIntegration::Reduced::none) < 0.95);
    CHECK(ratio(BeamIntegration::Reduced::shear) == doctest::Approx(1.0).epsilon(1e-3));
    CHECK(ratio(BeamIntegration::Reduced::constant_part) == doctest::Approx(1.0).epsilon(1e-3));
}

TEST_SUITE_END();

} // namespace TANGLE_TEST_UNIT
