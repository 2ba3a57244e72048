#pragma once
/// @file
/// @brief Force and stiffness of one contact element, in terms of the relative position of its
/// two material particles.

#include <tangle/contact/laws/concepts.hpp>
#include <tangle/core/types.hpp>

#include <algorithm>
#include <vector>

namespace tangle::contact {

/// State of one contact element during an increment: the relative position of its particles
/// d = x_l - x_m (fibre m through its periodic image, or the point of a rigid face) is linear in
/// the DOFs once the particles and the normal are fixed (Durville's contact elements), so the
/// whole element reduces to f3 = d Pi / d d and k3 = d f3 / d d.
///
///   penetration p = -N . d, normal reaction R_N = kc phi(p) (per unit length),
///   trial elastic slip e_trial = P_N (e_n + d - d_n), P_N = I - N N^T,
///   e_n the elastic slip stored at the last converged increment (recovered on the material),
///   d_n the relative position of the same particles at that increment,
///   f3 = w (-R_N N + t),  k3 = w (kc phi' N N^T + (dt/de) P_N - kc phi' (dt/dR_N) N^T),
/// with w the length of intermediate geometry the element stands for. The force on l is -f3,
/// on m +f3.
struct KernelResult {
    Vec3<double> f3 = Vec3<double>::Zero();
    Mat3<double> k3 = Mat3<double>::Zero();
    /// The part of k3 through the trial slip, w (dt/de) P_N: d f3 / d d_n = -k3_slip (the
    /// reference position d_n of particles that move with the configuration depends on it too).
    Mat3<double> k3_slip = Mat3<double>::Zero();
    /// d f3 / d N at fixed d, d_n (for normals that follow the configuration):
    /// w (-R_N I + kc phi' N d^T - (dt/de) ((N . a) I + N a^T) - kc phi' (dt/dR_N) d^T),
    /// a = e_n + d - d_n.
    Mat3<double> k3_normal = Mat3<double>::Zero();
    double penetration = 0;
    double normal_force = 0;                      ///< R_N (per unit length)
    Vec3<double> traction = Vec3<double>::Zero(); ///< t (per unit length)
    Vec3<double> slip = Vec3<double>::Zero();     ///< elastic slip after return mapping
    bool sliding = false;
};

template<NormalLaw NL, FrictionLaw FL>
KernelResult contact_kernel(
    const NL& normal_law,
    const FL& friction_law,
    double kc,
    double w,
    const Vec3<double>& normal,
    const Vec3<double>& d,
    const Vec3<double>& d_n,
    const Vec3<double>& e_n,
    bool want_matrix) {
    KernelResult r;
    r.penetration = -normal.dot(d);
    const NormalResponse nr = normal_law.shape(r.penetration);
    r.normal_force = kc * nr.force;
    const double kn = kc * nr.stiffness;
    r.f3 = -w * r.normal_force * normal;
    if (want_matrix) {
        r.k3 = (w * kn) * normal * normal.transpose();
        r.k3_normal = w * (kn * normal * d.transpose() - r.normal_force * Mat3<double>::Identity());
    }
    if (r.normal_force > 0) {
        const Mat3<double> pn = Mat3<double>::Identity() - normal * normal.transpose();
        const Vec3<double> trial = pn * (e_n + d - d_n);
        const FrictionResponse fr = friction_law.response(trial, r.normal_force);
        r.traction = fr.traction;
        r.slip = fr.slip;
        r.sliding = fr.sliding;
        r.f3 += w * fr.traction;
        if (want_matrix) {
            r.k3_slip = w * fr.d_slip * pn;
            r.k3 += r.k3_slip - (w * kn) * fr.d_normal * normal.transpose();
            const Vec3<double> a = e_n + d - d_n;
            r.k3_normal -=
                w
                * (fr.d_slip * (normal.dot(a) * Mat3<double>::Identity() + normal * a.transpose())
                   + kn * fr.d_normal * d.transpose());
        }
    }
    return r;
}

/// Whether a kernel result adds anything to the system (an open contact element adds nothing).
inline bool contributes(const KernelResult& r, bool want_matrix) {
    return r.normal_force != 0 || (want_matrix && !r.k3.isZero(0.0));
}

/// Scatters one contact element: fe = coef (x) f3 and, when asked, ke = (coef coef^T) (x) k3,
/// coef the particle coefficients of the element's DOFs in 3-blocks.
template<int N, class FE, class KE>
void scatter(const Vec<double, N>& coef, const KernelResult& r, bool want_matrix, FE& fe, KE& ke) {
    for (int a = 0; a < N; ++a) {
        fe.template segment<3>(3 * a) = coef[a] * r.f3;
    }
    if (want_matrix) {
        for (int b = 0; b < N; ++b) {
            for (int a = 0; a < N; ++a) {
                ke.template block<3, 3>(3 * a, 3 * b) = (coef[a] * coef[b]) * r.k3;
            }
        }
    }
}

/// Per-zone penalty adaptation (shared by the contact terms): when the zone's largest
/// penetration p_max exceeds its target, kc' = kc phi(p_max) / phi(goal target), which keeps the
/// zone's largest reaction and brings its penetration to the goal (R_N is linear in kc), at
/// least a 0.1 % raise, at most kc_max. Returns kc unchanged otherwise.
template<NormalLaw NL>
double
raised_penalty(const NL& law, double kc, double p_max, double target, double goal, double kc_max) {
    if (!(p_max > target) || !(kc < kc_max)) {
        return kc;
    }
    const double ratio = law.shape(p_max).force / law.shape(goal * target).force;
    return std::min(kc_max, kc * std::max(ratio, 1.0 + 1e-3));
}

/// How a contact term's contact moved over an increment (FibreContact::contact_motion).
struct ContactMotion {
    double slide = 0; ///< largest tangential relative motion of a loaded element, in contact steps
    double changed = 0; ///< share of the contact force in pairs that opened or closed
};

/// Total magnitude of the contact forces of a set of elements, sum of w (R_N + |t|).
template<class State>
double contact_force_scale(const std::vector<State>& elements) noexcept {
    double f = 0;
    for (const auto& c : elements) {
        f += c.weight * (c.normal_force + c.traction.norm());
    }
    return f;
}

} // namespace tangle::contact
