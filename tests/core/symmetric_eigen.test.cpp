#include <tangle/core/symmetric_eigen.hpp>

#include <Eigen/Eigenvalues>
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <random>

namespace TANGLE_TEST_UNIT {

using Dense = Eigen::MatrixXd;

// A random orthogonal matrix: the Q of a QR-like Gram-Schmidt of a random matrix.
Dense random_orthogonal(int n, unsigned seed) {
    std::mt19937 gen(seed);
    std::normal_distribution<double> g;
    Dense q(n, n);
    for (int j = 0; j < n; ++j) {
        Eigen::VectorXd x(n);
        for (int i = 0; i < n; ++i) {
            x[i] = g(gen);
        }
        for (int pass = 0; pass < 2; ++pass) {
            for (int k = 0; k < j; ++k) {
                x -= q.col(k).dot(x) * q.col(k);
            }
        }
        q.col(j) = x.normalized();
    }
    return q;
}

void check_decomposition(const Dense& a, const tangle::SymmetricEigen<double>& e) {
    const auto n = a.rows();
    const double scale = a.norm();
    CHECK((e.vectors.transpose() * e.vectors - Dense::Identity(n, n)).norm() < 1e-13);
    CHECK((a * e.vectors - e.vectors * e.values.asDiagonal()).norm() < 1e-13 * scale);
    for (Eigen::Index i = 0; i + 1 < n; ++i) {
        CHECK(e.values[i] <= e.values[i + 1]);
    }
}

TEST_CASE("symmetric_eigen: prescribed spectrum with repeated and zero eigenvalues") {
    // Eigenvalues spanning 13 decades, a triple one and two zeros, as in a beam operator with
    // its null part: every eigenvalue within round-off of the norm, the eigenvectors
    // orthonormal.
    const int n = 36;
    Eigen::VectorXd lambda(n);
    for (int i = 0; i < n; ++i) {
        lambda[i] = std::pow(10.0, -13.0 + 13.0 * i / (n - 1));
    }
    lambda[3] = lambda[4] = lambda[5] = 0.25;
    lambda[0] = lambda[1] = 0;
    lambda[7] = -2; // indefinite too
    const Dense q = random_orthogonal(n, 7);
    const Dense a = q * lambda.asDiagonal() * q.transpose();
    const auto e = tangle::symmetric_eigen<double>(a);
    check_decomposition(a, e);
    std::sort(lambda.data(), lambda.data() + n);
    CHECK((e.values - lambda).cwiseAbs().maxCoeff() < 1e-14 * a.norm());
}

TEST_CASE("symmetric_eigen: agrees with Eigen's SelfAdjointEigenSolver on random matrices") {
    std::mt19937 gen(3);
    std::uniform_real_distribution<double> u(-1, 1);
    for (const int n : {1, 2, 3, 8, 36, 66}) {
        Dense a(n, n);
        for (int i = 0; i < n; ++i) {
            for (int j = 0; j < n; ++j) {
                a(i, j) = u(gen);
            }
        }
        a = (a + a.transpose()).eval();
        const auto e = tangle::symmetric_eigen<double>(a);
        check_decomposition(a, e);
        const Eigen::SelfAdjointEigenSolver<Dense> oracle(a);
        CHECK((e.values - oracle.eigenvalues()).cwiseAbs().maxCoeff() < 1e-13 * a.norm());
    }
}

TEST_CASE("symmetric_eigen: diagonal, zero and 2 x 2 matrices exactly") {
    Dense d = Eigen::Vector3d(3, -1, 2).asDiagonal();
    const auto e = tangle::symmetric_eigen<double>(d);
    CHECK(e.values[0] == -1);
    CHECK(e.values[1] == 2);
    CHECK(e.values[2] == 3);
    check_decomposition(d, e);
    const auto z = tangle::symmetric_eigen<double>(Dense::Zero(4, 4));
    CHECK(z.values.cwiseAbs().maxCoeff() == 0);
    CHECK(z.vectors == Dense::Identity(4, 4));
    // [[2, 1], [1, 2]]: eigenvalues 1 and 3, eigenvectors (1, -1) and (1, 1) / sqrt 2.
    Dense b(2, 2);
    b << 2, 1, 1, 2;
    const auto eb = tangle::symmetric_eigen<double>(b);
    CHECK(eb.values[0] == doctest::Approx(1).epsilon(1e-15));
    CHECK(eb.values[1] == doctest::Approx(3).epsilon(1e-15));
    CHECK(std::abs(eb.vectors(0, 1)) == doctest::Approx(std::sqrt(0.5)).epsilon(1e-15));
}

TEST_CASE("symmetric_eigen: a non-square or non-finite matrix is refused, naming it") {
    CHECK_THROWS_WITH_AS(
        tangle::symmetric_eigen<double>(Dense::Zero(2, 3)), doctest::Contains("rows = 2"),
        tangle::InvalidArgument);
    Dense a = Dense::Identity(3, 3);
    a(1, 2) = std::nan("");
    CHECK_THROWS_WITH_AS(
        tangle::symmetric_eigen<double>(a), doctest::Contains("symmetric_eigen: a(1,2) = nan"),
        tangle::InvalidArgument);
}

} // namespace TANGLE_TEST_UNIT
