#pragma once
/// @file
/// @brief Product rule over the disk |xi| <= r: Gauss in the radius, equal angles in theta.

#include <tangle/beam/concepts.hpp>
#include <tangle/beam/gauss_legendre.hpp>
#include <tangle/core/error.hpp>

#include <cmath>
#include <numbers>
#include <span>
#include <vector>

namespace tangle::beam {

/// Polar product rule on the disk of radius r, exact for every polynomial in (xi1, xi2) of
/// total degree <= d. A monomial of degree k <= d is rho^k times a trigonometric polynomial of
/// degree <= k: n_theta = d + 1 equally spaced angles integrate it exactly (the trapezoidal rule
/// is exact for trigonometric degree < n_theta), and the radial integrand rho^(k+1) on [0, r] is
/// integrated exactly by Gauss-Legendre with ceil((d + 2) / 2) points.
template<std::floating_point S = double>
class DiskRule {
  public:
    using Scalar = S;

    DiskRule(S radius, int degree) : m_radius(radius), m_degree(degree) {
        require(radius > 0 && std::isfinite(radius), "DiskRule: radius", radius, "> 0");
        require(degree >= 0 && degree <= 40, "DiskRule: degree", degree, "0 to 40");
        const int n_theta = degree + 1;
        const GaussLegendre<S> radial((degree + 3) / 2);
        const S pi = std::numbers::pi_v<S>;
        for (const auto& rp : radial.points()) {
            const S rho = S(0.5) * radius * (rp.zeta + S(1));
            const S w_rho = S(0.5) * radius * rp.weight * rho; // rho drho
            for (int j = 0; j < n_theta; ++j) {
                // Offset the angles by half a step so that a one-point ring is not on an axis.
                const S theta = S(2) * pi * (S(j) + S(0.5)) / S(n_theta);
                m_points.push_back(
                    {rho * std::cos(theta), rho * std::sin(theta), w_rho * S(2) * pi / S(n_theta)});
            }
        }
    }

    std::span<const SectionPoint<S>> points() const noexcept { return m_points; }
    S radius() const noexcept { return m_radius; }
    int degree() const noexcept { return m_degree; }

  private:
    S m_radius;
    int m_degree;
    std::vector<SectionPoint<S>> m_points;
};

static_assert(SectionRule<DiskRule<double>>);

} // namespace tangle::beam
