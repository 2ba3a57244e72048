#pragma once
/// @file
/// @brief Friction laws: the regularised Coulomb law of Durville (2004) and frictionless
/// contact.

#include <tangle/contact/laws/concepts.hpp>
#include <tangle/core/error.hpp>

#include <cmath>

namespace tangle::contact {

/// Regularised Coulomb friction: a reversible tangential displacement up to `slip` (the
/// elastic slip e, a vector of the tangent plane), then sliding at mu R_N:
///   |e_trial| <= slip:  t = (mu R_N / slip) e_trial, e = e_trial            (stick)
///   |e_trial| >  slip:  t = mu R_N e_trial / |e_trial|, e = slip e_trial / |e_trial|  (slide)
/// i.e. an elastic-plastic return mapping with tangential stiffness mu R_N / slip, so that
/// the reversible range is the same length whatever the normal load. The traction t acts on
/// fibre m; fibre l receives -t (it opposes l's slip relative to m). The tangent is not
/// symmetric (t depends on R_N, and sliding turns the direction), so an unsymmetric solver
/// (LU) is needed with friction.
class RegularizedCoulomb {
  public:
    static constexpr bool symmetric = false;

    RegularizedCoulomb(double mu, double slip) : m_mu(mu), m_slip(slip) {
        require(
            std::isfinite(mu) && mu >= 0, "RegularizedCoulomb: friction coefficient", mu,
            "a finite number >= 0");
        require(
            std::isfinite(slip) && slip > 0, "RegularizedCoulomb: reversible slip", slip,
            "a finite length > 0");
    }

    double mu() const noexcept { return m_mu; }
    double slip() const noexcept { return m_slip; }

    FrictionResponse response(const Vec3<double>& e, double rn) const noexcept {
        FrictionResponse r;
        if (!(rn > 0) || m_mu == 0) {
            return r; // no load, no friction, no memory
        }
        const double norm = e.norm();
        if (norm <= m_slip) {
            const double k = m_mu * rn / m_slip;
            r.traction = k * e;
            r.d_slip = k * Mat3<double>::Identity();
            r.d_normal = (m_mu / m_slip) * e;
            r.slip = e;
            return r;
        }
        const Vec3<double> dir = e / norm;
        r.traction = m_mu * rn * dir;
        r.d_slip = (m_mu * rn / norm) * (Mat3<double>::Identity() - dir * dir.transpose());
        r.d_normal = m_mu * dir;
        r.slip = m_slip * dir;
        r.sliding = true;
        return r;
    }

  private:
    double m_mu;
    double m_slip;
};

/// No friction: the contact tangent stays symmetric (LDLT applies).
class Frictionless {
  public:
    static constexpr bool symmetric = true;
    FrictionResponse response(const Vec3<double>& /*e*/, double /*rn*/) const noexcept {
        return {};
    }
};

static_assert(FrictionLaw<RegularizedCoulomb>);
static_assert(FrictionLaw<Frictionless>);

} // namespace tangle::contact
