#pragma once
/// @file
/// @brief The two-law St Venant-Kirchhoff material of the enriched beam (DESIGN.md section 1).

#include <tangle/beam/concepts.hpp>
#include <tangle/core/error.hpp>
#include <tangle/core/types.hpp>

#include <cmath>

namespace tangle::beam {

/// Two Hooke laws on the Green-Lagrange strain, in Voigt form with engineering shears
/// (E11, E22, E33, 2E23, 2E13, 2E12) in the local frame (G1, G2, T):
///  - full(): the isotropic 3D law C(E, nu), applied to the strain constant over the section;
///  - higher_order(): D = diag(E, E, E, G, G, G), G = E / (2 (1 + nu)), applied to the whole
///    strain, so that the energy density reads
///    \f[ \psi = \tfrac12 E : D : E + \tfrac12 E_0 : (C - D) : E_0 . \f]
///
/// Durville (2004) states "a zero Poisson's coefficient for the Hooke's law" on the higher-order
/// terms. Read literally that also sets the shear modulus to E/2, which makes the torsion of a
/// round fibre too stiff by 1 + nu; like Nachbagauer et al. (J. Comput. Nonlinear Dyn. 8, 2013)
/// we drop only the Poisson coupling of the normal strains and keep G. C - D then only acts on
/// the normal strains: the constant part keeps the full 3D response (section contraction
/// nu * eps under tension) and bending is free of Poisson locking.
template<std::floating_point S = double>
class TwoLawKirchhoff {
  public:
    using Scalar = S;

    /// @param young Young's modulus E (> 0).
    /// @param poisson Poisson's ratio nu, in (-1, 0.5).
    /// @param density mass per unit reference volume (>= 0).
    TwoLawKirchhoff(S young, S poisson, S density = S(1))
        : m_young(young), m_poisson(poisson), m_density(density) {
        require(
            std::isfinite(young) && young > 0, "TwoLawKirchhoff: Young's modulus", young, "> 0");
        require(
            std::isfinite(poisson) && poisson > S(-1) && poisson < S(0.5),
            "TwoLawKirchhoff: Poisson's ratio", poisson, "a value in (-1, 0.5)");
        require(
            std::isfinite(density) && density >= 0, "TwoLawKirchhoff: density", density, ">= 0");
        const S lambda = young * poisson / ((S(1) + poisson) * (S(1) - S(2) * poisson));
        const S mu = shear_modulus();
        m_full.setZero();
        m_full.template topLeftCorner<3, 3>().setConstant(lambda);
        m_full.template topLeftCorner<3, 3>().diagonal().array() += S(2) * mu;
        m_full.template bottomRightCorner<3, 3>().diagonal().setConstant(mu);
        m_higher.setZero();
        m_higher.diagonal() << young, young, young, mu, mu, mu;
    }

    const Mat<S, 6, 6>& full() const noexcept { return m_full; }
    const Mat<S, 6, 6>& higher_order() const noexcept { return m_higher; }
    S density() const noexcept { return m_density; }
    S young() const noexcept { return m_young; }
    S poisson() const noexcept { return m_poisson; }
    S shear_modulus() const noexcept { return m_young / (S(2) * (S(1) + m_poisson)); }

  private:
    S m_young;
    S m_poisson;
    S m_density;
    Mat<S, 6, 6> m_full;
    Mat<S, 6, 6> m_higher;
};

static_assert(BeamMaterial<TwoLawKirchhoff<double>>);

} // namespace tangle::beam
