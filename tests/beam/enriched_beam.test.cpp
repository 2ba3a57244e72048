#include <tangle/beam/enriched_beam.hpp>
#include <tangle/beam/fibre.hpp>

#include <Eigen/Eigenvalues>
#include <doctest/doctest.h>

#include <cmath>
#include <numbers>
#include <support/random.hpp>

// The unity build puts several test files in one translation unit: each file's names stay in
// its own namespace.
namespace TANGLE_TEST_UNIT {

using namespace tangle;
using namespace tangle::beam;

TEST_SUITE_BEGIN("beam");

namespace {

const TwoLawKirchhoff<double> steel(2.0e5, 0.3, 7.8e-9);

/// One element on a curved (helical) or straight centre line, built with the fibre builder.
template<class Element>
Element make_element(bool curved, double radius = 0.05) {
    auto helix = [&](double t) -> Vec3<double> {
        if (!curved) {
            return {0.3 + t, -0.2, 0.1};
        }
        // Radius of curvature about 1.2: r kappa = 0.04.
        const double a = 1.0;
        const double phi = 1.1 * t;
        return {a * std::cos(phi), a * std::sin(phi), 0.4 * t};
    };
    const auto fibre = make_fibre<Element>(helix, 1, radius, steel, Vec3<double>(0, 0, 1));
    return fibre.element(0);
}

template<class Element>
typename Element::NodalVector perturbed(const Element& e, double amplitude) {
    typename Element::NodalVector q = e.reference();
    for (int i = 0; i < Element::dofs; ++i) {
        q[i] += amplitude * test::uniform(-1, 1) * ((i % 9) < 3 ? e.length() : 1.0);
    }
    return q;
}

} // namespace

TEST_CASE_TEMPLATE(
    "EnrichedBeam: reference state has zero energy and forces",
    Element,
    LinearBeam,
    QuadraticBeam,
    CubicBeam) {
    for (bool curved : {false, true}) {
        CAPTURE(curved);
        const Element e = make_element<Element>(curved);
        typename Element::NodalVector f;
        e.internal_forces(e.reference(), f);
        CHECK(std::abs(e.energy(e.reference())) < 1e-20);
        CHECK(f.norm() < 1e-9);
        CHECK(e.rank() > 0);
    }
}

TEST_CASE_TEMPLATE(
    "EnrichedBeam: rigid translations and large rotations give zero energy and forces",
    Element,
    LinearBeam,
    QuadraticBeam,
    CubicBeam) {
    for (bool curved : {false, true}) {
        CAPTURE(curved);
        const Element e = make_element<Element>(curved);
        // Scale of a deformed state, for the round-off bound.
        const auto qd = perturbed(e, 1e-3);
        typename Element::NodalVector fd;
        e.internal_forces(qd, fd);
        for (int trial = 0; trial < 5; ++trial) {
            const Mat3<double> r = test::random_rotation();
            const Vec3<double> t = test::random_vector(10.0);
            const auto q = test::rigid_motion(e.reference(), r, t);
            typename Element::NodalVector f;
            e.internal_forces(q, f);
            CHECK(std::abs(e.energy(q)) <= 1e-12 * e.energy(qd));
            CHECK(f.norm() <= 1e-9 * fd.norm());
            // A deformed state moved rigidly keeps its energy; its forces rotate with it.
            const auto qdr = test::rigid_motion(qd, r, t);
            CHECK(e.energy(qdr) == doctest::Approx(e.energy(qd)).epsilon(1e-10));
            typename Element::NodalVector fdr;
            e.internal_forces(qdr, fdr);
            const auto fd_rot = test::rigid_motion(fd, r, Vec3<double>::Zero());
            CHECK((fdr - fd_rot).norm() <= 1e-9 * fd.norm());
        }
    }
}

TEST_CASE_TEMPLATE(
    "EnrichedBeam: forces are the gradient of the energy and the tangent their Jacobian",
    Element,
    LinearBeam,
    QuadraticBeam,
    CubicBeam) {
    for (bool curved : {false, true}) {
        CAPTURE(curved);
        const Element e = make_element<Element>(curved);
        for (int trial = 0; trial < 3; ++trial) {
            // Large deformation: rotate, stretch and bend the element.
            auto q = test::rigid_motion(
                perturbed(e, 0.05), test::random_rotation(), Vec3<double>(1, 2, 3));
            typename Element::NodalVector f;
            typename Element::NodalMatrix k;
            e.tangent(q, f, k);
            typename Element::NodalVector f2;
            e.internal_forces(q, f2);
            CHECK((f - f2).norm() <= 1e-12 * f.norm());
            CHECK((k - k.transpose()).norm() <= 1e-12 * k.norm());
            typename Element::NodalMatrix kfd;
            typename Element::NodalVector gfd;
            for (int i = 0; i < Element::dofs; ++i) {
                const double h = 1e-6 * ((i % 9) < 3 ? e.length() : 1.0);
                auto qp = q;
                auto qm = q;
                qp[i] += h;
                qm[i] -= h;
                typename Element::NodalVector fp;
                typename Element::NodalVector fm;
                e.internal_forces(qp, fp);
                e.internal_forces(qm, fm);
                kfd.col(i) = (fp - fm) / (2 * h);
                gfd[i] = (e.energy(qp) - e.energy(qm)) / (2 * h);
            }
            CHECK((gfd - f).norm() <= 1e-6 * f.norm());
            CHECK((kfd - k).norm() <= 1e-6 * k.norm());
        }
    }
}

TEST_CASE_TEMPLATE(
    "EnrichedBeam: the reference tangent has exactly the six rigid-body zero modes",
    Element,
    LinearBeam,
    QuadraticBeam,
    CubicBeam) {
    using R = BeamIntegration::Reduced;
    for (R reduced : {R::none, R::shear, R::constant_part}) {
        for (bool curved : {false, true}) {
            CAPTURE(curved);
            CAPTURE(static_cast<int>(reduced));
            BeamIntegration in;
            in.reduced = reduced;
            auto line = [&](double t) -> Vec3<double> {
                return curved ? Vec3<double>(std::cos(0.3 * t), std::sin(0.3 * t), 0.1 * t)
                              : Vec3<double>(0.3 * t, 0, 0);
            };
            const auto f = make_fibre<Element>(line, 1, 0.02, steel, Vec3<double>::UnitZ(), in);
            const Element& e = f.element(0);
            typename Element::NodalVector fv;
            typename Element::NodalMatrix k;
            e.tangent(e.reference(), fv, k);
            const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(k); // dynamic: compiled once
            const auto ev = es.eigenvalues();
            int zeros = 0;
            for (int i = 0; i < ev.size(); ++i) {
                zeros += std::abs(ev[i]) < 1e-10 * ev.maxCoeff() ? 1 : 0;
            }
            CHECK(zeros == 6);
            CHECK(ev.minCoeff() > -1e-10 * ev.maxCoeff());
        }
    }
    // A short, thin element (length = radius = 1e-3): the Gram operator must keep the
    // section stiffness, 1e-8 of the axial one here, far above round-off.
    for (R reduced : {R::none, R::shear, R::constant_part}) {
        CAPTURE(static_cast<int>(reduced));
        BeamIntegration in;
        in.reduced = reduced;
        const auto f = make_straight_fibre<Element>(
            Vec3<double>::Zero(), Vec3<double>(1e-3, 0, 0), 1, 1e-3, steel, Vec3<double>::UnitY(),
            in);
        typename Element::NodalVector fv;
        typename Element::NodalMatrix k;
        f.element(0).tangent(f.element(0).reference(), fv, k);
        const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(k); // dynamic: compiled once
        const auto ev = es.eigenvalues();
        CHECK(std::abs(ev[5]) < 1e-14 * ev.maxCoeff());
        CHECK(ev[6] > 1e-10 * ev.maxCoeff());
    }
}

TEST_CASE("EnrichedBeam: mass matrix integrates the fibre's mass and section inertia") {
    const double r = 0.05;
    const QuadraticBeam e = make_element<QuadraticBeam>(false, r);
    const auto m = e.mass_matrix();
    // A uniform translation u of all nodes: kinetic mass u^T M u = rho A L |u|^2.
    QuadraticBeam::NodalVector u = QuadraticBeam::NodalVector::Zero();
    for (int k = 0; k < 3; ++k) {
        u.segment<3>(9 * k) = Vec3<double>(1, 0, 0);
    }
    const double area = std::numbers::pi * r * r;
    CHECK(u.dot(m * u) == doctest::Approx(steel.density() * area * e.length()).epsilon(1e-12));
    // A uniform rate of g1: rho I L with I = pi r^4 / 4.
    QuadraticBeam::NodalVector w = QuadraticBeam::NodalVector::Zero();
    for (int k = 0; k < 3; ++k) {
        w.segment<3>(9 * k + 3) = Vec3<double>(0, 1, 0);
    }
    CHECK(
        w.dot(m * w)
        == doctest::Approx(steel.density() * std::numbers::pi * std::pow(r, 4) / 4 * e.length())
               .epsilon(1e-12));
    CHECK((m - m.transpose()).norm() == doctest::Approx(0.0));
}

TEST_CASE("EnrichedBeam: bad input is rejected with the value named") {
    QuadraticBeam::NodalVector q = make_element<QuadraticBeam>(false).reference();
    CHECK_THROWS_WITH_AS(
        QuadraticBeam(q, -0.1, steel), doctest::Contains("radius = -0.1"), InvalidArgument);
    CHECK_THROWS_WITH_AS(QuadraticBeam(q, 0.0, steel), doctest::Contains("> 0"), InvalidArgument);
    auto bad = q;
    bad[4] = std::nan("");
    CHECK_THROWS_AS(QuadraticBeam(bad, 0.05, steel), InvalidArgument);
    // Zero length: all nodes at the same point.
    auto collapsed = q;
    for (int k = 0; k < 3; ++k) {
        collapsed.segment<3>(9 * k) = Vec3<double>(1, 1, 1);
    }
    CHECK_THROWS_WITH_AS(
        QuadraticBeam(collapsed, 0.05, steel), doctest::Contains("zero length"), InvalidArgument);
    CHECK_THROWS_WITH_AS(
        TwoLawKirchhoff<double>(1.0, 0.5), doctest::Contains("(-1, 0.5)"), InvalidArgument);
    CHECK_THROWS_AS(TwoLawKirchhoff<double>(1.0, -1.0), InvalidArgument);
    CHECK_THROWS_WITH_AS(
        TwoLawKirchhoff<double>(-1.0, 0.3), doctest::Contains("Young's modulus = -1"),
        InvalidArgument);
    const std::vector<Vec3<double>> same{{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
    CHECK_THROWS_AS(
        make_fibre_from_nodes<QuadraticBeam>(std::span<const Vec3<double>>(same), 0.1, steel),
        InvalidArgument);
    const std::vector<Vec3<double>> two{{0, 0, 0}, {1, 0, 0}};
    CHECK_THROWS_WITH_AS(
        make_fibre_from_nodes<QuadraticBeam>(std::span<const Vec3<double>>(two), 0.1, steel),
        doctest::Contains("number of points = 2"), InvalidArgument);
}

TEST_SUITE_END();

} // namespace TANGLE_TEST_UNIT
