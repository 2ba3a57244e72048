#pragma once
/// @file
/// @brief Normal contact laws: the regularised penalty of Durville (2004), eq. (7), and the
/// plain linear penalty.

#include <tangle/contact/laws/concepts.hpp>
#include <tangle/core/error.hpp>

#include <cmath>

namespace tangle::contact {

/// Durville's regularised penalty (2004, eq. 7), R_N = kc phi(p) with
///   phi = 0 (p <= 0), p^2 / (2 reg) (0 <= p <= reg), p - reg / 2 (p >= reg):
/// continuous value and slope at 0 and at reg, so that contact elements whose status
/// oscillates do not make Newton cycle. Energy p^3 / (6 reg), then p^2/2 - reg p/2 + reg^2/6
/// (the law 4C calls LinNegQuadPen). reg is a length; FibreContact rejects a reg below 1e-6
/// of the fibre radius, where the quadratic branch no longer regularises anything but its
/// curvature kc / reg ruins the tangent's conditioning (the overflow 4C met).
class RegularizedPenalty {
  public:
    explicit RegularizedPenalty(double regularization) : m_reg(regularization) {
        require(
            std::isfinite(regularization) && regularization > 0,
            "RegularizedPenalty: regularisation depth", regularization, "a finite length > 0");
    }

    double regularization() const noexcept { return m_reg; }

    NormalResponse shape(double p) const noexcept {
        if (!(p > 0)) {
            return {0.0, 0.0};
        }
        if (p <= m_reg) {
            return {p * p / (2 * m_reg), p / m_reg};
        }
        return {p - 0.5 * m_reg, 1.0};
    }

    double energy(double p) const noexcept {
        if (!(p > 0)) {
            return 0.0;
        }
        if (p <= m_reg) {
            return p * p * p / (6 * m_reg);
        }
        return 0.5 * p * p - 0.5 * m_reg * p + m_reg * m_reg / 6;
    }

  private:
    double m_reg;
};

/// Linear penalty R_N = kc max(p, 0): a kink at p = 0.
class LinearPenalty {
  public:
    NormalResponse shape(double p) const noexcept {
        return p > 0 ? NormalResponse{p, 1.0} : NormalResponse{0.0, 0.0};
    }
    double energy(double p) const noexcept { return p > 0 ? 0.5 * p * p : 0.0; }
};

static_assert(NormalLaw<RegularizedPenalty>);
static_assert(NormalLaw<LinearPenalty>);

} // namespace tangle::contact
