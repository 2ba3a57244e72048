#pragma once
/// @file
/// @brief Gauss-Legendre rules on [-1, 1] of any size, computed by Newton on P_n.

#include <tangle/beam/concepts.hpp>
#include <tangle/core/error.hpp>

#include <cmath>
#include <limits>
#include <numbers>
#include <span>
#include <vector>

namespace tangle::beam {

/// n-point Gauss-Legendre rule, exact for polynomials of degree 2n - 1.
/// Nodes by Newton iteration on the Legendre polynomial from Chebyshev-like guesses
/// (Abramowitz & Stegun 25.4.29); weights 2 / ((1 - x^2) P_n'(x)^2).
template<std::floating_point S = double>
class GaussLegendre {
  public:
    using Scalar = S;

    explicit GaussLegendre(int n) {
        require(n >= 1 && n <= 64, "GaussLegendre: number of points", n, "1 to 64");
        m_points.resize(static_cast<std::size_t>(n));
        for (int i = 0; i < n; ++i) {
            S x = std::cos(std::numbers::pi_v<S> * (S(i) + S(0.75)) / (S(n) + S(0.5)));
            S dp = 1;
            for (int it = 0; it < 100; ++it) {
                S p0 = 1;
                S p1 = x;
                for (int k = 2; k <= n; ++k) {
                    const S p2 = (S(2 * k - 1) * x * p1 - S(k - 1) * p0) / S(k);
                    p0 = p1;
                    p1 = p2;
                }
                // P_n' = n (x P_n - P_{n-1}) / (x^2 - 1)
                dp = S(n) * (x * p1 - p0) / (x * x - S(1));
                const S dx = p1 / dp;
                x -= dx;
                if (std::abs(dx) < S(4) * std::numeric_limits<S>::epsilon()) {
                    break;
                }
            }
            // Recompute the derivative at the converged node.
            S p0 = 1;
            S p1 = x;
            for (int k = 2; k <= n; ++k) {
                const S p2 = (S(2 * k - 1) * x * p1 - S(k - 1) * p0) / S(k);
                p0 = p1;
                p1 = p2;
            }
            dp = S(n) * (x * p1 - p0) / (x * x - S(1));
            m_points[static_cast<std::size_t>(n - 1 - i)] = {x, S(2) / ((S(1) - x * x) * dp * dp)};
        }
        m_degree = 2 * n - 1;
    }

    std::span<const AxialPoint<S>> points() const noexcept { return m_points; }
    int degree() const noexcept { return m_degree; }
    int size() const noexcept { return static_cast<int>(m_points.size()); }

  private:
    std::vector<AxialPoint<S>> m_points;
    int m_degree = 1;
};

static_assert(AxialQuadrature<GaussLegendre<double>>);

} // namespace tangle::beam
