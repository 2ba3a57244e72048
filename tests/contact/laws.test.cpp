#include <tangle/contact/contact_kernel.hpp>
#include <tangle/contact/laws/coulomb.hpp>
#include <tangle/contact/laws/penalty.hpp>

#include <doctest/doctest.h>

#include <array>
#include <cmath>

// The unity build puts several test files in one translation unit: each file's names stay in
// its own namespace.
namespace TANGLE_TEST_UNIT {

using namespace tangle;
using namespace tangle::contact;

TEST_SUITE_BEGIN("contact");

TEST_CASE("RegularizedPenalty: Durville's eq. (7), continuous value and slope, energy") {
    const double reg = 0.01;
    const RegularizedPenalty law(reg);
    CHECK(law.shape(-1e-3).force == 0);
    CHECK(law.shape(-1e-3).stiffness == 0);
    CHECK(law.shape(0).force == 0);
    CHECK(law.shape(0.5 * reg).force == doctest::Approx(0.125 * reg));
    CHECK(law.shape(2 * reg).force == doctest::Approx(1.5 * reg));
    // Continuity of value and slope at reg.
    const double eps = 1e-12;
    CHECK(law.shape(reg - eps).force == doctest::Approx(law.shape(reg + eps).force).epsilon(1e-9));
    CHECK(
        law.shape(reg - eps).stiffness
        == doctest::Approx(law.shape(reg + eps).stiffness).epsilon(1e-9));
    // Energy: the closed forms, and energy' = phi, phi' = stiffness (central differences).
    CHECK(law.energy(0.5 * reg) == doctest::Approx(std::pow(0.5 * reg, 3) / (6 * reg)));
    CHECK(
        law.energy(3 * reg) == doctest::Approx(4.5 * reg * reg - 1.5 * reg * reg + reg * reg / 6));
    for (double p : {0.3 * reg, 0.9 * reg, 1.7 * reg, 10 * reg}) {
        const double h = 1e-7 * reg;
        CHECK(
            (law.energy(p + h) - law.energy(p - h)) / (2 * h)
            == doctest::Approx(law.shape(p).force).epsilon(1e-7));
        CHECK(
            (law.shape(p + h).force - law.shape(p - h).force) / (2 * h)
            == doctest::Approx(law.shape(p).stiffness).epsilon(1e-7));
    }
    CHECK_THROWS_AS(RegularizedPenalty(0.0), InvalidArgument);
    CHECK_THROWS_AS(RegularizedPenalty(-1e-3), InvalidArgument);
    CHECK_THROWS_AS(RegularizedPenalty(std::nan("")), InvalidArgument);
    const LinearPenalty lin;
    CHECK(lin.shape(0.2).force == 0.2);
    CHECK(lin.shape(-0.2).force == 0);
    CHECK(lin.energy(0.2) == doctest::Approx(0.02));
}

TEST_CASE("RegularizedCoulomb: stick below the reversible slip, mu R_N beyond, derivatives") {
    const double mu = 0.3;
    const double slip = 1e-3;
    const RegularizedCoulomb law(mu, slip);
    const double rn = 2.0;
    // Stick: linear in the slip, stiffness mu R_N / slip.
    {
        const Vec3<double> e(0.4e-3, -0.2e-3, 0);
        const auto r = law.response(e, rn);
        CHECK_FALSE(r.sliding);
        CHECK((r.traction - mu * rn / slip * e).norm() < 1e-14);
        CHECK((r.slip - e).norm() == 0);
    }
    // Slide: |t| = mu R_N along the trial slip, stored slip on the limit.
    {
        const Vec3<double> e(3e-3, 4e-3, 0);
        const auto r = law.response(e, rn);
        CHECK(r.sliding);
        CHECK(r.traction.norm() == doctest::Approx(mu * rn));
        CHECK(r.traction.normalized().dot(e.normalized()) == doctest::Approx(1.0));
        CHECK(r.slip.norm() == doctest::Approx(slip));
    }
    // Derivatives by central differences in both regimes.
    const std::array<Vec3<double>, 2> slips{
        Vec3<double>(0.3e-3, 0.5e-3, 0), Vec3<double>(2e-3, -1e-3, 0)};
    for (const Vec3<double>& e : slips) {
        const auto r = law.response(e, rn);
        const double h = 1e-9;
        for (int j = 0; j < 3; ++j) {
            Vec3<double> ep = e;
            Vec3<double> em = e;
            ep[j] += h;
            em[j] -= h;
            const Vec3<double> fd =
                (law.response(ep, rn).traction - law.response(em, rn).traction) / (2 * h);
            CHECK((fd - r.d_slip.col(j)).norm() <= 1e-6 * (1 + r.d_slip.norm()));
        }
        const double hn = 1e-6;
        const Vec3<double> fdn =
            (law.response(e, rn + hn).traction - law.response(e, rn - hn).traction) / (2 * hn);
        CHECK((fdn - r.d_normal).norm() <= 1e-8 * (1 + r.d_normal.norm()));
    }
    // No load, no friction.
    CHECK(law.response(Vec3<double>(1, 0, 0), 0.0).traction.norm() == 0);
    CHECK_THROWS_AS(RegularizedCoulomb(-0.1, slip), InvalidArgument);
    CHECK_THROWS_AS(RegularizedCoulomb(0.2, 0.0), InvalidArgument);
    CHECK_THROWS_AS(RegularizedCoulomb(std::nan(""), slip), InvalidArgument);
    CHECK(Frictionless{}.response(Vec3<double>(1, 0, 0), 1.0).traction.norm() == 0);
}

TEST_CASE("contact_kernel: f3 and k3 are the derivatives of the element's potential and force") {
    const RegularizedPenalty normal(2e-3);
    const RegularizedCoulomb friction(0.25, 5e-4);
    const double kc = 50;
    const double w = 0.3;
    const Vec3<double> n = Vec3<double>(0.2, -0.1, 1).normalized();
    const Vec3<double> d_n = Vec3<double>(1e-4, 2e-4, -1e-3);
    const Vec3<double> e0(1e-4, -2e-4, 0);
    const Vec3<double> e_n = e0 - n * n.dot(e0);
    // Quadratic branch + stick, linear branch + stick, linear branch + slide.
    const std::array<Vec3<double>, 3> cases{
        Vec3<double>(Vec3<double>(1.1e-4, 2.2e-4, -1.2e-3) - 1e-3 * n),
        Vec3<double>(Vec3<double>(2e-4, 1e-4, 0) - 6e-3 * n),
        Vec3<double>(Vec3<double>(2e-3, -3e-3, 0) - 5e-3 * n)};
    for (const Vec3<double>& d : cases) {
        const auto r = contact_kernel(normal, friction, kc, w, n, d, d_n, e_n, true);
        REQUIRE(r.normal_force > 0);
        const double h = 1e-9;
        for (int j = 0; j < 3; ++j) {
            Vec3<double> dp = d;
            Vec3<double> dm = d;
            dp[j] += h;
            dm[j] -= h;
            const Vec3<double> fd =
                (contact_kernel(normal, friction, kc, w, n, dp, d_n, e_n, false).f3
                 - contact_kernel(normal, friction, kc, w, n, dm, d_n, e_n, false).f3)
                / (2 * h);
            CHECK((fd - r.k3.col(j)).norm() <= 1e-6 * r.k3.norm());
        }
        // Normal part of f3 is the gradient of w kc energy(p).
        const double h2 = 1e-8;
        const double e_plus = w * kc * normal.energy(-n.dot(d + h2 * n));
        const double e_minus = w * kc * normal.energy(-n.dot(d - h2 * n));
        CHECK((e_plus - e_minus) / (2 * h2) == doctest::Approx(r.f3.dot(n)).epsilon(1e-6));
    }
}

TEST_SUITE_END();

} // namespace TANGLE_TEST_UNIT
