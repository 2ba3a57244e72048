#include <tangle/bc/loads.hpp>

#include <doctest/doctest.h>

#include <cmath>
#include <numbers>
#include <support/cantilever.hpp>
#include <support/random.hpp>
#include <support/term_only.hpp>

// The unity build puts several test files in one translation unit: each file's names stay in
// its own namespace.
namespace TANGLE_TEST_UNIT {

using namespace tangle;

TEST_SUITE_BEGIN("bc");

TEST_CASE(
    "Model: assembled tangent equals finite differences of the residual, end moment included") {
    const beam::TwoLawKirchhoff<double> mat(1.0, 0.3);
    auto model = test::make_cantilever<beam::QuadraticBeam>(
        1.0, 0.01, 3, mat, true, Vec3<double>(0.3, 0.2, 1.0), 1e-6);
    Vector q = model.initial_guess();
    for (Index i = 0; i < q.size(); ++i) {
        q[i] += 0.05 * test::uniform(-1, 1);
    }
    const double lambda = 0.7;
    model.assemble(q, lambda, true);
    const Eigen::MatrixXd k = model.matrix();
    const Vector r = model.residual();
    const Eigen::MatrixXd kfd = test::model_tangent_fd(model, q, lambda, 1e-6);
    CHECK((kfd - k).norm() <= 1e-6 * k.norm());
    CHECK((k - k.transpose()).norm() <= 1e-12 * k.norm());
    // The energy is the potential of the residual.
    Vector gfd(q.size());
    for (Index i = 0; i < q.size(); ++i) {
        const double h = 1e-6;
        Vector qp = q;
        Vector qm = q;
        qp[i] += h;
        qm[i] -= h;
        gfd[i] = (model.energy(qp, lambda) - model.energy(qm, lambda)) / (2 * h);
    }
    CHECK((gfd - r).norm() <= 1e-6 * r.norm());
}

TEST_CASE("EndMoment: stiffness equals finite differences of its force") {
    const Vec3<double> axis(0.2, -0.3, 1.0);
    const Vec3<double> g0(0.0, 1.0, 0.1);
    bc::EndMoment m(0, axis, 2.5, g0);
    assembly::DofMap dofs(3);
    assembly::SparseSystem sys;
    sys.reset(dofs);
    m.declare(sys);
    sys.finalize_pattern();
    for (int trial = 0; trial < 5; ++trial) {
        Vector q = test::random_vector(1.0);
        sys.set_zero(true);
        m.add_to(q, 1.0, sys);
        const Eigen::Matrix3d k = sys.matrix();
        const Vector f = sys.residual();
        Eigen::Matrix3d kfd;
        for (int i = 0; i < 3; ++i) {
            const double h = 1e-7;
            Vector qp = q;
            Vector qm = q;
            qp[i] += h;
            qm[i] -= h;
            sys.set_zero(false);
            m.add_to(qp, 1.0, sys);
            const Vector fp = sys.residual();
            sys.set_zero(false);
            m.add_to(qm, 1.0, sys);
            kfd.col(i) = (fp - sys.residual()) / (2 * h);
            // Force = -dE/dq.
            CHECK(
                f[i]
                == doctest::Approx((m.energy(qp, 1.0) - m.energy(qm, 1.0)) / (2 * h))
                       .epsilon(1e-6));
        }
        CHECK((kfd - k).norm() <= 1e-6 * k.norm());
    }
}

TEST_CASE("EndMoment: the angle is followed continuously past half a turn") {
    const Vec3<double> z = Vec3<double>::UnitZ();
    bc::EndMoment m(0, z, 1.0, Vec3<double>::UnitX());
    for (int k = 1; k <= 12; ++k) {
        const double a = 2 * std::numbers::pi * k / 10.0; // up to 1.2 turns
        Vector q(3);
        q << std::cos(a), std::sin(a), 0.3;
        m.commit(q, 1.0);
        CHECK(m.angle(q) == doctest::Approx(a).epsilon(1e-12));
    }
}

TEST_SUITE_END();

} // namespace TANGLE_TEST_UNIT
