#include <tangle/beam/disk_rule.hpp>
#include <tangle/beam/gauss_legendre.hpp>
#include <tangle/beam/lagrange_shape.hpp>

#include <doctest/doctest.h>

#include <cmath>
#include <numbers>

// The unity build puts several test files in one translation unit: each file's names stay in
// its own namespace.
namespace TANGLE_TEST_UNIT {

using namespace tangle;
using namespace tangle::beam;

TEST_SUITE_BEGIN("beam");

namespace {
/// Exact moment of xi1^a xi2^b over the disk of radius r (0 unless a and b are even):
/// r^(a+b+2) / (a+b+2) * 2 Gamma((a+1)/2) Gamma((b+1)/2) / Gamma((a+b+2)/2).
double disk_moment(int a, int b, double r) {
    if (a % 2 != 0 || b % 2 != 0) {
        return 0.0;
    }
    const double angular = 2 * std::tgamma((a + 1) / 2.0) * std::tgamma((b + 1) / 2.0)
                           / std::tgamma((a + b + 2) / 2.0);
    return std::pow(r, a + b + 2) / (a + b + 2) * angular;
}
} // namespace

TEST_CASE("GaussLegendre: n points integrate degree 2n - 1 exactly, and not 2n") {
    for (int n = 1; n <= 12; ++n) {
        CAPTURE(n);
        const GaussLegendre<double> g(n);
        CHECK(g.degree() == 2 * n - 1);
        for (int k = 0; k <= 2 * n; ++k) {
            double sum = 0;
            for (const auto& p : g.points()) {
                sum += p.weight * std::pow(p.zeta, k);
            }
            const double exact = (k % 2 == 0) ? 2.0 / (k + 1) : 0.0;
            if (k <= 2 * n - 1) {
                CHECK(sum == doctest::Approx(exact).epsilon(1e-13).scale(1.0));
            } else {
                CHECK(std::abs(sum - exact) > 1e-9); // the rule's degree is sharp
            }
        }
    }
    CHECK_THROWS_AS(GaussLegendre<double>(0), InvalidArgument);
}

TEST_CASE("DiskRule: exact for every monomial up to its degree") {
    for (int d : {2, 4, 6, 9}) {
        for (double r : {1.0, 0.0166, 3.0}) {
            CAPTURE(d);
            CAPTURE(r);
            const DiskRule<double> rule(r, d);
            for (int a = 0; a <= d; ++a) {
                for (int b = 0; a + b <= d; ++b) {
                    double sum = 0;
                    for (const auto& p : rule.points()) {
                        sum += p.weight * std::pow(p.xi1, a) * std::pow(p.xi2, b);
                    }
                    const double scale = std::pow(r, a + b + 2);
                    CHECK(sum == doctest::Approx(disk_moment(a, b, r)).scale(scale).epsilon(1e-12));
                }
            }
        }
    }
    CHECK_THROWS_WITH_AS(
        DiskRule<double>(-1.0, 4), doctest::Contains("radius = -1"), InvalidArgument);
}

TEST_CASE_TEMPLATE(
    "LagrangeShape: Kronecker property, partition of unity, derivatives",
    Shape,
    LagrangeShape<1>,
    LagrangeShape<2>,
    LagrangeShape<3>) {
    for (int k = 0; k < Shape::nodes; ++k) {
        const auto n = Shape::values(Shape::node_coordinate(k));
        for (int j = 0; j < Shape::nodes; ++j) {
            CHECK(n[j] == doctest::Approx(j == k ? 1.0 : 0.0).scale(1.0));
        }
    }
    for (double z : {-0.9, -0.3, 0.1, 0.77}) {
        CHECK(Shape::values(z).sum() == doctest::Approx(1.0));
        CHECK(Shape::derivatives(z).sum() == doctest::Approx(0.0).scale(1.0));
        const double h = 1e-6;
        const auto fd = ((Shape::values(z + h) - Shape::values(z - h)) / (2 * h)).eval();
        CHECK((fd - Shape::derivatives(z)).norm() < 1e-8);
        const auto fd2 = ((Shape::derivatives(z + h) - Shape::derivatives(z - h)) / (2 * h)).eval();
        CHECK((fd2 - Shape::second_derivatives(z)).norm() < 1e-7);
        CHECK(Shape::second_derivatives(z).sum() == doctest::Approx(0.0).scale(1.0));
        // Reproduces polynomials of its order: sum N_k z_k^P = z^P.
        double p = 0;
        for (int k = 0; k < Shape::nodes; ++k) {
            p += Shape::values(z)[k] * std::pow(Shape::node_coordinate(k), Shape::order);
        }
        CHECK(p == doctest::Approx(std::pow(z, Shape::order)));
    }
}

TEST_SUITE_END();

} // namespace TANGLE_TEST_UNIT
