#pragma once
/// @file
/// @brief A piecewise-linear function of the load factor: the paths of loadings that turn
/// (loading cycles), through knots (lambda_k, value_k).

#include <tangle/core/error.hpp>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <utility>
#include <vector>

namespace tangle::geometry {

/// f(lambda) through the knots (x_k, y_k), x strictly increasing, linear between them and
/// constant beyond the first and last; without knots the identity f(lambda) = lambda.
class PiecewiseLinear {
  public:
    PiecewiseLinear() = default;

    PiecewiseLinear(std::vector<double> x, std::vector<double> y)
        : m_x(std::move(x)), m_y(std::move(y)) {
        require(
            m_x.size() == m_y.size() && m_x.size() >= 2, "PiecewiseLinear: knots", m_x.size(),
            "at least two, as many abscissae as values");
        for (std::size_t k = 0; k < m_x.size(); ++k) {
            require(
                std::isfinite(m_x[k]) && std::isfinite(m_y[k]), "PiecewiseLinear: knot", k,
                "finite");
            require(
                k == 0 || m_x[k] > m_x[k - 1], "PiecewiseLinear: abscissa", m_x[k],
                "strictly increasing");
        }
    }

    /// Whether it is the identity (no knots).
    bool identity() const noexcept { return m_x.empty(); }

    double operator()(double lambda) const noexcept {
        if (m_x.empty()) {
            return lambda;
        }
        if (lambda <= m_x.front()) {
            return m_y.front();
        }
        if (lambda >= m_x.back()) {
            return m_y.back();
        }
        const std::size_t k = static_cast<std::size_t>(
            std::upper_bound(m_x.begin(), m_x.end(), lambda) - m_x.begin());
        const double t = (lambda - m_x[k - 1]) / (m_x[k] - m_x[k - 1]);
        return m_y[k - 1] + t * (m_y[k] - m_y[k - 1]);
    }

    const std::vector<double>& knots() const noexcept { return m_x; }
    const std::vector<double>& values() const noexcept { return m_y; }

  private:
    std::vector<double> m_x;
    std::vector<double> m_y;
};

} // namespace tangle::geometry
