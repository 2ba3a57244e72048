#pragma once
/// @file
/// @brief Contact points that follow the configuration inside a Newton solve: the closest
/// approach of two centre lines (a crossing) or the projection of a point of one centre line on
/// the other (a contact along a length), the support points of the deformed sections along the
/// contact normal, and the derivatives of all of them in the DOFs of the two elements (implicit
/// function theorem), for the consistent tangent of a contact element whose particles move.
///
/// References: P. Wriggers, G. Zavarise, Commun. Numer. Meth. Engng 13 (1997) 429 (point-wise
/// beam contact and its linearisation); A. Meier, A. Popp, W. A. Wall, CMAME 315 (2017) 972
/// (all-angle beam contact: point-to-point at large angles, Gauss point to centre line at small
/// ones).

#include <tangle/beam/concepts.hpp>
#include <tangle/core/types.hpp>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>

namespace tangle::contact {

/// How the particles of a contact element are placed while Newton iterates.
enum class PointMotion : unsigned char {
    /// Durville's contact element: material particles fixed between two refreshes of loop A.
    fixed,
    /// The abscissa on fibre l is a fixed material point; the one on fibre m is the closest
    /// point of m's centre line to l's centre there (a contact along a length).
    projection,
    /// Both abscissae at the closest approach of the two centre lines (a crossing).
    crossing,
    /// The abscissa on fibre m is a fixed material point; the one on fibre l is the closest
    /// point of l's centre line to m's centre there (a contact along a length where l is the
    /// fibre the other wraps around: the projection onto the wrapped arc is not isolated).
    projection_on_l,
};

/// Whether a motion moves the abscissa on fibre l, on fibre m.
constexpr bool moves_l(PointMotion m) noexcept {
    return m == PointMotion::crossing || m == PointMotion::projection_on_l;
}
constexpr bool moves_m(PointMotion m) noexcept {
    return m == PointMotion::crossing || m == PointMotion::projection;
}

/// Shape-function jet of one section of an element at parent coordinate zeta: the centre, the
/// section vectors and their derivatives in zeta (node a's DOFs 9a + 3k + (0, 1, 2) hold x0, g1,
/// g2 for k = 0, 1, 2).
template<beam::BeamElement Element>
struct SectionJet {
    static constexpr int nodes = Element::order + 1;
    Vec<double, nodes> n, dn, d2n;
    Vec3<double> x0 = Vec3<double>::Zero(), x0z = Vec3<double>::Zero(), x0zz = Vec3<double>::Zero();
    Vec3<double> g1 = Vec3<double>::Zero(), g2 = Vec3<double>::Zero();
    Vec3<double> g1z = Vec3<double>::Zero(), g2z = Vec3<double>::Zero();

    template<class V>
    SectionJet(const V& q, double zeta) {
        using Shape = typename Element::ShapeType;
        n = Shape::values(zeta);
        dn = Shape::derivatives(zeta);
        d2n = Shape::second_derivatives(zeta);
        for (int a = 0; a < nodes; ++a) {
            const auto x = q.template segment<3>(9 * a);
            const auto s1 = q.template segment<3>(9 * a + 3);
            const auto s2 = q.template segment<3>(9 * a + 6);
            x0 += n[a] * x;
            x0z += dn[a] * x;
            x0zz += d2n[a] * x;
            g1 += n[a] * s1;
            g2 += n[a] * s2;
            g1z += dn[a] * s1;
            g2z += dn[a] * s2;
        }
    }

    /// Section director t = g1 x g2 and its derivative in zeta: continuous along the fibre (the
    /// nodal section vectors are shared), where the centre-line tangent of C0 elements jumps at
    /// the nodes.
    Vec3<double> director() const { return g1.cross(g2); }
    Vec3<double> director_z() const { return g1z.cross(g2) + g1.cross(g2z); }

    /// Particle x0 + xi1 g1 + xi2 g2 and its derivative in zeta.
    Vec3<double> particle(const Eigen::Vector2d& xi) const { return x0 + xi[0] * g1 + xi[1] * g2; }
    Vec3<double> particle_z(const Eigen::Vector2d& xi) const {
        return x0z + xi[0] * g1z + xi[1] * g2z;
    }
};

/// The length that divides u = G^T N in a support point, xi = -side r u / support_scale(|u|):
/// |u| where |u| >= soft (the exact support point of the outline), (|u|^2 + soft^2) / (2 soft)
/// below (the same value and slope at |u| = soft). A section nearly normal to N (its fibre
/// along N: a fibre end against a face or another fibre's side) has a support point that turns
/// by a right angle for a tilt of 1e-6; softened, it moves smoothly to the centre as the
/// section turns normal to N, the gap at most 0.14 soft r larger than the outline's. soft = 0:
/// the exact support point.
inline double support_scale(double un, double soft) noexcept {
    return un >= soft ? un : (un * un + soft * soft) / (2 * soft);
}

/// d support_scale / du (2-vector) at u.
inline Eigen::Vector2d support_scale_gradient(const Eigen::Vector2d& u, double soft) {
    const double un = u.norm();
    if (un >= soft) {
        return un > 0 ? Eigen::Vector2d(u / un) : Eigen::Vector2d::Zero();
    }
    return u / soft;
}

/// Derivative of the support point xi = -side r u / support_scale(|u|) in u = G^T N:
/// d xi = -side (r / S) (I - u (dS/du)^T / S) du (unsoftened: the projector I - uh uh^T).
inline Eigen::Matrix2d
support_point_derivative(const Eigen::Vector2d& u, double r, double side, double soft) {
    const double scale = support_scale(u.norm(), soft);
    if (!(scale > 0)) {
        return Eigen::Matrix2d::Zero();
    }
    return (-side * r / scale)
           * (Eigen::Matrix2d::Identity()
              - u * support_scale_gradient(u, soft).transpose() / scale);
}

/// Section coordinates of the support point of a deformed section in direction -side * N: the
/// point of the outline {x0 + G xi, |xi| = r} furthest along -side * N, xi = -side r u / |u| with
/// u = G^T N (softened by support_scale() within `soft` of a section normal to N). Fibre l (side
/// +1) meets the plane of normal N (from m to l) by its point furthest along -N, fibre m (side
/// -1) by its point furthest along +N. At that point the gap's derivative along the outline
/// vanishes.
template<beam::BeamElement Element>
Eigen::Vector2d support_point(
    const SectionJet<Element>& s,
    double r,
    const Vec3<double>& normal,
    double side,
    double soft = 0) {
    const Eigen::Vector2d u(normal.dot(s.g1), normal.dot(s.g2));
    const double scale = support_scale(u.norm(), soft);
    if (!(scale > 0)) {
        return Eigen::Vector2d(r, 0);
    }
    return (-side * r / scale) * u;
}

/// Jacobian of F(zeta_l, zeta_m) = (g . t_l, -g . t_m) at the sections a (on l) and b (on m),
/// g = x0_l - x0_m - T, t the section directors, the curvature terms included.
template<beam::BeamElement Element>
Eigen::Matrix2d closest_approach_jacobian(
    const SectionJet<Element>& a, const SectionJet<Element>& b, const Vec3<double>& translation) {
    const Vec3<double> g = a.x0 - b.x0 - translation;
    const Vec3<double> tl = a.director();
    const Vec3<double> tm = b.director();
    Eigen::Matrix2d jac;
    jac << a.x0z.dot(tl) + g.dot(a.director_z()), -b.x0z.dot(tl), -a.x0z.dot(tm),
        b.x0z.dot(tm) - g.dot(b.director_z());
    return jac;
}

/// How well the closest approach of two centre lines is isolated at the sections a (on l) and b
/// (on m): det closest_approach_jacobian() over |x0_l'| |t_l| |x0_m'| |t_m|. For straight fibres
/// crossing at theta it is sin^2 theta; it falls to 0 where a fibre wraps around the other (a
/// strand over a cylinder: the distance does not change along the wrap, g . t_l' cancels
/// x0_l' . t_l) and is negative where the distance has a saddle. A point contact needs it well
/// above 0.
template<beam::BeamElement Element>
double crossing_conditioning(
    const SectionJet<Element>& a, const SectionJet<Element>& b, const Vec3<double>& translation) {
    const double scale = a.x0z.norm() * a.director().norm() * b.x0z.norm() * b.director().norm();
    return scale > 0 ? closest_approach_jacobian(a, b, translation).determinant() / scale : 0.0;
}

/// How well the projection of the other centre onto each centre line is isolated: the diagonal
/// of closest_approach_jacobian() over |x0'| |t| (onto l, onto m). 1 on a straight fibre,
/// 1 - |g| kappa on a fibre of curvature kappa bent away from the other centre: 0 where the
/// other fibre's centre is the wrap's centre of curvature (every point of the arc is as
/// close), negative beyond.
template<beam::BeamElement Element>
Eigen::Vector2d projection_conditioning(
    const SectionJet<Element>& a, const SectionJet<Element>& b, const Vec3<double>& translation) {
    const Eigen::Matrix2d jac = closest_approach_jacobian(a, b, translation);
    const double sl = a.x0z.norm() * a.director().norm();
    const double sm = b.x0z.norm() * b.director().norm();
    return {sl > 0 ? jac(0, 0) / sl : 0.0, sm > 0 ? jac(1, 1) / sm : 0.0};
}

/// Where a moving coordinate ended: free, or held at an element boundary it pushes against
/// (a node where the closest approach jumps from one side to the other, or a fibre end).
struct PointState {
    int element = 0;
    double zeta = 0;
    bool pinned = false;
};

namespace detail {

/// F = (g . t_l, -g . t_m) and the Jacobian used for the Newton step of solve_contact_point at
/// the sections a, b (without the curvature terms where they spoil it far from the solution).
template<beam::BeamElement Element>
void contact_point_system(
    const SectionJet<Element>& a,
    const SectionJet<Element>& b,
    const Vec3<double>& translation,
    bool both,
    double f[2],
    Eigen::Matrix2d& jac) {
    const Vec3<double> g = a.x0 - b.x0 - translation;
    const Vec3<double> tl = a.director();
    const Vec3<double> tm = b.director();
    f[0] = g.dot(tl);
    f[1] = -g.dot(tm);
    jac = closest_approach_jacobian(a, b, translation);
    if (!(jac(0, 0) > 0) || !(jac(1, 1) > 0) || (both && !(jac.determinant() > 0))) {
        jac(0, 0) = a.x0z.dot(tl);
        jac(1, 1) = b.x0z.dot(tm);
    }
}

} // namespace detail

/// Newton for the contact point: F(zeta_l, zeta_m) = (g . t_l, -g . t_m) = 0 with g the centre
/// difference x0_l - x0_m - T and t the section directors g1 x g2 (the centre difference normal
/// to both fibre directions, Durville's crossing normal; the directors are continuous across
/// the nodes, so F is, where the centre-line tangents of C0 elements jump and a root could sit
/// between two elements), on the coordinates that move (both for a crossing, zeta_m for a
/// projection), element by element: a coordinate that leaves its element moves on to the
/// neighbour, and is pinned at the boundary where the step from either side points back across
/// it, or at a fibre end. @p jet_l(e, zeta) and @p jet_m(e, zeta) evaluate the sections;
/// elements_l, elements_m are the fibres' element counts. Returns whether it converged.
///
/// Placing a point again at the configuration it was placed at changes nothing, bit for bit:
/// the round-off step of a converged point is not taken, a step computed with a coordinate
/// that then pins is not taken by the other either (the iteration goes on without the pinned
/// one), and a point that comes in with a coordinate pinned (l.pinned, m.pinned: the last
/// placement's result) is left where it is when that coordinate is still pushed against its
/// bound from both sides and the others' steps are round-off. So an assembly repeated at a
/// converged state (the residual of the accepted state, written out) leaves the contact
/// elements as the state's checkpoint has them, and a run resumed from it goes on as the
/// uninterrupted one.
template<beam::BeamElement Element, class JetL, class JetM>
bool solve_contact_point(
    PointState& l,
    PointState& m,
    bool move_l,
    bool move_m,
    int elements_l,
    int elements_m,
    const JetL& jet_l,
    const JetM& jet_m,
    const Vec3<double>& translation) {
    constexpr double converged = 1e-14; // a step in zeta below this is round-off
    if ((move_l && l.pinned) || (move_m && m.pinned)) {
        // Still where the last placement left it? Each pinned coordinate must be pushed
        // outward at its bound, and (at a node, not a fibre end) pushed back from the
        // neighbour's side; the free coordinate's step must be round-off.
        const SectionJet<Element> a = jet_l(l.element, l.zeta);
        const SectionJet<Element> b = jet_m(m.element, m.zeta);
        double f[2];
        Eigen::Matrix2d jac;
        const bool fl = move_l && !l.pinned;
        const bool fm = move_m && !m.pinned;
        detail::contact_point_system(a, b, translation, false, f, jac);
        bool still = true;
        if (fl) {
            still = std::abs(f[0] / jac(0, 0)) <= converged;
        } else if (fm) {
            still = std::abs(f[1] / jac(1, 1)) <= converged;
        }
        const PointState* p[2] = {&l, &m};
        const bool pinned[2] = {move_l && l.pinned, move_m && m.pinned};
        const int count[2] = {elements_l, elements_m};
        for (int k = 0; k < 2 && still; ++k) {
            if (!pinned[k]) {
                continue;
            }
            const PointState& st = *p[k];
            const double dir = st.zeta >= 0 ? 1.0 : -1.0;
            still = std::abs(st.zeta) == 1 && -f[k] / jac(k, k) * dir > 0;
            const int e = st.element + static_cast<int>(dir);
            if (still && e >= 0 && e < count[k]) {
                // The neighbour's side of the node: its step must point back across it.
                const SectionJet<Element> an = k == 0 ? jet_l(e, -dir) : a;
                const SectionJet<Element> bn = k == 1 ? jet_m(e, -dir) : b;
                double fn[2];
                Eigen::Matrix2d jn;
                detail::contact_point_system(an, bn, translation, false, fn, jn);
                still = -fn[k] / jn(k, k) * dir < 0;
            }
        }
        if (still) {
            return true;
        }
    }
    l.pinned = false;
    m.pinned = false;
    // Last hop of each coordinate (+1 forward, -1 backward, 0 none): a hop straight back is a
    // node the solution cannot leave.
    int hop[2] = {0, 0};
    for (int it = 0; it < 60; ++it) {
        const SectionJet<Element> a = jet_l(l.element, l.zeta);
        const SectionJet<Element> b = jet_m(m.element, m.zeta);
        const bool fl = move_l && !l.pinned;
        const bool fm = move_m && !m.pinned;
        if (!fl && !fm) {
            return true;
        }
        double f[2];
        Eigen::Matrix2d jac;
        detail::contact_point_system(a, b, translation, fl && fm, f, jac);
        const double all = jac(0, 0);
        const double amm = jac(1, 1);
        const double alm = jac(0, 1);
        const double aml = jac(1, 0);
        double dz[2] = {0, 0};
        if (fl && fm) {
            const double det = all * amm - alm * aml;
            if (!(det > 1e-14 * std::abs(all * amm))) {
                return false; // parallel fibres: no isolated closest approach
            }
            dz[0] = -(amm * f[0] - alm * f[1]) / det;
            dz[1] = -(-aml * f[0] + all * f[1]) / det;
        } else if (fl) {
            dz[0] = -f[0] / all;
        } else {
            dz[1] = -f[1] / amm;
        }
        // At most one element length (two in zeta) per step.
        const double big = std::max(std::abs(dz[0]), std::abs(dz[1]));
        if (!(big > converged)) {
            // Converged: the round-off step is not taken.
            return true;
        }
        if (big > 1) {
            dz[0] /= big;
            dz[1] /= big;
        }
        PointState* p[2] = {&l, &m};
        const bool free[2] = {fl, fm};
        const int count[2] = {elements_l, elements_m};
        // A coordinate that pins: the other's step, computed with it moving, is not taken.
        bool pinned_now = false;
        for (int k = 0; k < 2; ++k) {
            if (!free[k]) {
                continue;
            }
            PointState& st = *p[k];
            const double next = st.zeta + dz[k];
            if ((next > 1 || next < -1) && std::abs(st.zeta) == 1 && (next > 1) == (st.zeta > 0)) {
                const int dir = next > 1 ? 1 : -1;
                const int e = st.element + dir;
                if (e < 0 || e >= count[k] || hop[k] == -dir) {
                    st.pinned = true; // a fibre end, or a node pushed against from both sides
                    pinned_now = true;
                }
            }
        }
        if (pinned_now) {
            continue;
        }
        for (int k = 0; k < 2; ++k) {
            if (!free[k]) {
                continue;
            }
            PointState& st = *p[k];
            const double next = st.zeta + dz[k];
            if (next > 1 || next < -1) {
                const int dir = next > 1 ? 1 : -1;
                const double bound = static_cast<double>(dir);
                if (st.zeta != bound) {
                    st.zeta = bound; // to the boundary first
                    continue;
                }
                st.element += dir;
                st.zeta = -bound;
                hop[k] = dir;
                continue;
            }
            st.zeta = next;
        }
    }
    return false;
}

/// Derivatives of the parameters p = (zeta_l, zeta_m, xi_l1, xi_l2, xi_m1, xi_m2) of a moving
/// contact element in the DOFs Q = (q_l, q_m) of its two elements, at a converged contact point:
/// d zeta from A d zeta = -dF/dQ dQ on the free coordinates (A the Jacobian of F in zeta), and
/// d xi from the support points xi = -side r u / |u|, u = G^T N, with the normal N fixed.
template<beam::BeamElement Element>
Eigen::Matrix<double, 6, 2 * Element::dofs> point_sensitivity(
    const SectionJet<Element>& a,
    const SectionJet<Element>& b,
    const Vec3<double>& translation,
    bool free_l,
    bool free_m,
    const Vec3<double>& normal,
    double r_l,
    double r_m,
    Eigen::Matrix<double, 3, 2 * Element::dofs>* d_normal = nullptr,
    double soft = 0) {
    constexpr int n = Element::dofs;
    constexpr int nodes = Element::order + 1;
    Eigen::Matrix<double, 6, 2 * n> p = Eigen::Matrix<double, 6, 2 * n>::Zero();
    if (free_l || free_m) {
        // F = (g . t_l, -g . t_m), t = g1 x g2: g . (g1 x g2) = g1 . (g2 x g) = g2 . (g x g1).
        const Vec3<double> g = a.x0 - b.x0 - translation;
        const Vec3<double> tl = a.director();
        const Vec3<double> tm = b.director();
        Eigen::Matrix<double, 2, 2 * n> df = Eigen::Matrix<double, 2, 2 * n>::Zero();
        for (int i = 0; i < nodes; ++i) {
            df.template block<1, 3>(0, 9 * i) = (a.n[i] * tl).transpose();
            df.template block<1, 3>(0, 9 * i + 3) = (a.n[i] * a.g2.cross(g)).transpose();
            df.template block<1, 3>(0, 9 * i + 6) = (a.n[i] * g.cross(a.g1)).transpose();
            df.template block<1, 3>(0, n + 9 * i) = (-b.n[i] * tl).transpose();
            df.template block<1, 3>(1, 9 * i) = (-a.n[i] * tm).transpose();
            df.template block<1, 3>(1, n + 9 * i) = (b.n[i] * tm).transpose();
            df.template block<1, 3>(1, n + 9 * i + 3) = (-b.n[i] * b.g2.cross(g)).transpose();
            df.template block<1, 3>(1, n + 9 * i + 6) = (-b.n[i] * g.cross(b.g1)).transpose();
        }
        const Eigen::Matrix2d jac = closest_approach_jacobian(a, b, translation);
        if (free_l && free_m) {
            p.template topRows<2>() = -jac.inverse() * df;
        } else if (free_l) {
            p.row(0) = -df.row(0) / jac(0, 0);
        } else {
            p.row(1) = -df.row(1) / jac(1, 1);
        }
    }
    // The normal along the centre difference, N = +/- g / |g|: dN = (I - N N^T) dg / |g|, with
    // dg = (dg at fixed zeta) + x0_l' d zeta_l - x0_m' d zeta_m.
    if (d_normal != nullptr) {
        const Vec3<double> g = a.x0 - b.x0 - translation;
        const double gn = g.norm();
        d_normal->setZero();
        if (gn > 0) {
            Eigen::Matrix<double, 3, 2 * n> dg = Eigen::Matrix<double, 3, 2 * n>::Zero();
            for (int i = 0; i < nodes; ++i) {
                dg.template block<3, 3>(0, 9 * i) = a.n[i] * Mat3<double>::Identity();
                dg.template block<3, 3>(0, n + 9 * i) = -b.n[i] * Mat3<double>::Identity();
            }
            dg += a.x0z * p.row(0) - b.x0z * p.row(1);
            *d_normal = ((Mat3<double>::Identity() - normal * normal.transpose()) / gn) * dg;
        }
    }
    // Support points: d xi = support_point_derivative() du, du = dG^T N + G^T dN.
    auto support = [&](const SectionJet<Element>& s, int offset, int zrow, double r, double side,
                       int xirow) {
        const Eigen::Vector2d u(normal.dot(s.g1), normal.dot(s.g2));
        Eigen::Matrix<double, 2, 2 * n> du = Eigen::Matrix<double, 2, 2 * n>::Zero();
        for (int i = 0; i < nodes; ++i) {
            du.template block<1, 3>(0, offset + 9 * i + 3) = s.n[i] * normal.transpose();
            du.template block<1, 3>(1, offset + 9 * i + 6) = s.n[i] * normal.transpose();
        }
        du.row(0) += normal.dot(s.g1z) * p.row(zrow);
        du.row(1) += normal.dot(s.g2z) * p.row(zrow);
        if (d_normal != nullptr) {
            du.row(0) += s.g1.transpose() * *d_normal;
            du.row(1) += s.g2.transpose() * *d_normal;
        }
        p.template middleRows<2>(xirow) = support_point_derivative(u, r, side, soft) * du;
    };
    support(a, 0, 0, r_l, 1.0, 2);
    support(b, n, 1, r_m, -1.0, 4);
    return p;
}

/// Derivative of the relative position d = x_l - x_m of the particles in the parameters p at
/// fixed DOFs (3 x 6): (x_l', -x_m', g1_l, g2_l, -g1_m, -g2_m).
template<beam::BeamElement Element>
Eigen::Matrix<double, 3, 6> particle_derivative(
    const SectionJet<Element>& a,
    const SectionJet<Element>& b,
    const Eigen::Vector2d& xi_l,
    const Eigen::Vector2d& xi_m) {
    Eigen::Matrix<double, 3, 6> d;
    d.col(0) = a.particle_z(xi_l);
    d.col(1) = -b.particle_z(xi_m);
    d.col(2) = a.g1;
    d.col(3) = a.g2;
    d.col(4) = -b.g1;
    d.col(5) = -b.g2;
    return d;
}

/// Derivative of the generalised force C(p)^T f3 in the parameters p at fixed f3 (2n x 6), C
/// the particle coefficients (c_l, -c_m) of the element's DOFs in 3-blocks.
template<beam::BeamElement Element>
Eigen::Matrix<double, 2 * Element::dofs, 6> coefficient_derivative(
    const SectionJet<Element>& a,
    const SectionJet<Element>& b,
    const Eigen::Vector2d& xi_l,
    const Eigen::Vector2d& xi_m,
    const Vec3<double>& f3) {
    constexpr int n = Element::dofs;
    constexpr int nodes = Element::order + 1;
    Eigen::Matrix<double, 2 * n, 6> h = Eigen::Matrix<double, 2 * n, 6>::Zero();
    for (int i = 0; i < nodes; ++i) {
        h.template block<3, 1>(9 * i, 0) = a.dn[i] * f3;
        h.template block<3, 1>(9 * i + 3, 0) = a.dn[i] * xi_l[0] * f3;
        h.template block<3, 1>(9 * i + 6, 0) = a.dn[i] * xi_l[1] * f3;
        h.template block<3, 1>(9 * i + 3, 2) = a.n[i] * f3;
        h.template block<3, 1>(9 * i + 6, 3) = a.n[i] * f3;
        h.template block<3, 1>(n + 9 * i, 1) = -b.dn[i] * f3;
        h.template block<3, 1>(n + 9 * i + 3, 1) = -b.dn[i] * xi_m[0] * f3;
        h.template block<3, 1>(n + 9 * i + 6, 1) = -b.dn[i] * xi_m[1] * f3;
        h.template block<3, 1>(n + 9 * i + 3, 4) = -b.n[i] * f3;
        h.template block<3, 1>(n + 9 * i + 6, 5) = -b.n[i] * f3;
    }
    return h;
}

} // namespace tangle::contact
