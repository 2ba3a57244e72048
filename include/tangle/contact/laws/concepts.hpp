#pragma once
/// @file
/// @brief Concepts of the contact-friction laws: a normal law gives the normal reaction from
/// the penetration, a friction law the tangential traction from the elastic slip.

#include <tangle/core/types.hpp>

#include <concepts>

namespace tangle::contact {

/// Value and slope of a normal law's shape at one penetration.
struct NormalResponse {
    double force = 0;     ///< phi(p)
    double stiffness = 0; ///< phi'(p)
};

/// A normal contact law R_N = kc phi(p): kc the (per-zone, adaptive) penalty coefficient and
/// phi its shape, of penetration p (> 0 when the particles overlap). Requirements (checked by
/// tests/contact/laws.test.cpp for the library's laws): phi(p) = 0 for p <= 0, phi increasing,
/// phi' = d phi / dp and energy' = phi (the reaction derives from a potential); kc enters
/// linearly, which the per-zone adaptation relies on (kc' = kc phi(p_max) / phi(p_goal) keeps the
/// zone's largest reaction and brings its largest penetration to p_goal). The contact terms call
/// a law from several threads at once (tangle/core/parallel.hpp): its const member functions
/// must not modify shared state.
template<class L>
concept NormalLaw = requires(const L& law, double p) {
    { law.shape(p) } -> std::same_as<NormalResponse>;
    { law.energy(p) } -> std::convertible_to<double>;
};

/// Tangential response of a friction law at one contact element.
/// The trial elastic slip e (a vector of the tangent plane) is what the material would store if
/// the contact stuck over the increment; the law maps it back (return mapping).
struct FrictionResponse {
    Vec3<double> traction = Vec3<double>::Zero(); ///< tangential traction t (on m, = -force on l)
    Mat3<double> d_slip = Mat3<double>::Zero();   ///< dt / de
    Vec3<double> d_normal = Vec3<double>::Zero(); ///< dt / dR_N
    Vec3<double> slip = Vec3<double>::Zero();     ///< elastic slip to store after the step
    bool sliding = false;
};

/// A friction law: response(e_trial, R_N) with the trial elastic slip and the normal reaction.
/// `symmetric` says whether the contact tangent stays symmetric (no friction), so that a
/// symmetric solver (LDLT) may be used. Called from several threads at once, like a normal law.
template<class F>
concept FrictionLaw = requires(const F& law, const Vec3<double>& e, double rn) {
    { law.response(e, rn) } -> std::same_as<FrictionResponse>;
    { F::symmetric } -> std::convertible_to<bool>;
};

} // namespace tangle::contact
