#pragma once
/// @file
/// @brief The enriched-kinematics 3D beam element (9 DOF per node) of Durville (2004).

#include <tangle/beam/concepts.hpp>
#include <tangle/beam/disk_rule.hpp>
#include <tangle/beam/gauss_legendre.hpp>
#include <tangle/beam/lagrange_shape.hpp>
#include <tangle/beam/two_law_kirchhoff.hpp>
#include <tangle/core/error.hpp>
#include <tangle/core/symmetric_eigen.hpp>
#include <tangle/core/types.hpp>

#include <Eigen/Geometry>
#include <Eigen/LU>

#include <array>
#include <cmath>

namespace tangle::beam {

/// Setup-time integration choices of an EnrichedBeam. They only affect the construction of the
/// element's constant operator; the run-time kernels do not depend on them.
struct BeamIntegration {
    /// Gauss points along the axis for the energy; 0 means 2 P + 2, exact for a straight
    /// element of order P (the energy density is a polynomial of degree 4 P in zeta).
    int axial_points = 0;
    /// Polynomial degree integrated exactly over the disk; 4 is exact for a straight reference,
    /// the default 6 also resolves the (r kappa)^2 terms of a curved one.
    int section_degree = 6;
    /// Which part of the section-constant strain energy is integrated along the axis with P
    /// Gauss points instead of the full rule (selective reduced integration).
    enum class Reduced {
        none,          ///< full integration everywhere (locks in shear and membrane)
        shear,         ///< transverse shears 2E13, 2E23: removes shear locking
        constant_part, ///< the whole 1/2 E0 : C : E0: also removes membrane locking of
                       ///< curved (deformed or reference) elements
    };
    Reduced reduced = Reduced::constant_part;
};

/// Enriched-kinematics beam element of order P (Durville 2004, "3D beam model with deformable
/// sections"). A particle of the section at axial parent coordinate zeta is at
/// \f[ x = x_0(\zeta) + \xi_1 g_1(\zeta) + \xi_2 g_2(\zeta), \f]
/// x0, g1, g2 interpolated by Lagrange polynomials of order P from the nodal values, stored
/// node by node as q = (x0, g1, g2)_k. No rotations, no constraints on g1, g2.
///
/// Strain: Green-Lagrange from the covariant bases a = (g1, g2, x0' + xi1 g1' + xi2 g2') and
/// A (the same in the reference), in the local orthonormal frame R = (e1, e2, e3) with e3 the
/// reference tangent: \f$ E = \tfrac12 (Q^T a^T a Q - I),\ Q = A^{-1} R \f$.
///
/// Implementation: every covariant vector a_i is a linear combination, with coefficients fixed
/// by the reference, of the element's 3n - 1 independent vectors V = (x0_k - x0_1 (k >= 2),
/// g1_k, g2_k). Hence E at every material point is linear in the Gram matrix
/// \f$ \Gamma = V^T V \f$, and the St Venant-Kirchhoff energy is exactly quadratic in it:
/// \f[ W = \tfrac12\, \delta\gamma^T \mathcal{K}\, \delta\gamma, \quad
///     \delta\gamma = \mathrm{vech}(\Gamma - \Gamma_0). \f]
/// The constant matrix K is integrated once at construction (any quadrature, any curvature of
/// the reference), its null part (eigenvalues below 1e-13 of the largest) removed, and stored
/// as the operator C on the Gram entries (C[(a,b)][(c,d)] = dW^2 / dGamma_ab dGamma_cd, the
/// off-diagonal entries of Gamma counted once each way); the kernels then cost a few small
/// dense products, with no quadrature loop and no heap allocation. Forces are 2 V S with S =
/// dW/dGamma = C : (Gamma - Gamma0), and the tangent is the material part
/// 4 sum_{b,d} v_b v_d^T C[(b,a)][(d,c)] (block a, c) plus the geometric part 2 S (x) I3.
/// Using x0 differences makes W exactly translation invariant and avoids the cancellation of
/// |x0|^2 terms far from the origin.
template<ShapeFunctions Shape, BeamMaterial Material = TwoLawKirchhoff<typename Shape::Scalar>>
class EnrichedBeam {
  public:
    using Scalar = typename Shape::Scalar;
    using S = Scalar;
    using ShapeType = Shape;
    using MaterialType = Material;
    static constexpr int order = Shape::order;
    static constexpr int nodes = Shape::nodes;
    static constexpr int dofs_per_node = 9;
    static constexpr int dofs = 9 * nodes;
    /// Independent vectors of the element: n - 1 centre-line differences, n g1, n g2.
    static constexpr int blocks = 3 * nodes - 1;
    /// Independent entries of the Gram matrix.
    static constexpr int gram = blocks * (blocks + 1) / 2;

    using NodalVector = Vec<S, dofs>;
    using NodalMatrix = Mat<S, dofs, dofs>;
    using Strain = Vec<S, 6>;

    /// @param reference nodal vector of the reference placement (x0, g1, g2 per node); g1, g2
    ///        orthonormal and normal to the tangent (use make_fibre for that).
    /// @param radius fibre radius r > 0; the section is the disk |xi| <= r.
    EnrichedBeam(
        const NodalVector& reference, S radius, const Material& material, BeamIntegration opt = {})
        : m_reference(reference), m_radius(radius), m_material(material) {
        require(std::isfinite(radius) && radius > 0, "EnrichedBeam: radius", radius, "> 0");
        require_all_finite("EnrichedBeam: reference coordinates", reference);
        m_chord =
            (reference.template segment<3>(9 * (nodes - 1)) - reference.template segment<3>(0))
                .norm();
        if (!(m_chord > S(0))) {
            throw InvalidArgument(tangle::detail::concat(
                "EnrichedBeam: distance between the end nodes = ", m_chord,
                ": expected > 0 (degenerate element of zero length?)"));
        }
        m_inv_chord = S(1) / m_chord;
        build(opt);
    }

    // ---- kinematics -------------------------------------------------------------------------

    /// Centre of the section at parent coordinate zeta in [-1, 1].
    Vec3<S> centreline(const NodalVector& q, S zeta) const noexcept {
        return interpolate(q, Shape::values(zeta), 0);
    }
    /// d x0 / d zeta.
    Vec3<S> centreline_derivative(const NodalVector& q, S zeta) const noexcept {
        return interpolate(q, Shape::derivatives(zeta), 0);
    }
    /// Section vector g_c (c = 1 or 2) at zeta.
    Vec3<S> section_vector(const NodalVector& q, S zeta, int c) const noexcept {
        return interpolate(q, Shape::values(zeta), 3 * c);
    }

    /// Green-Lagrange strain in Voigt form (E11, E22, E33, 2E23, 2E13, 2E12), local frame,
    /// at (zeta, xi1, xi2). For tests and post-processing; the kernels never call it.
    Strain strain(const NodalVector& q, S zeta, S xi1, S xi2) const {
        const PointMap pm = point_map(zeta, xi1, xi2);
        const Mat<S, 3, blocks> v = reduce(q);
        const Mat<S, blocks, blocks> dg = v.transpose() * v - m_gram0;
        Strain e;
        const auto& psi = pm.psi;
        e << S(0.5) * psi.col(0).dot(dg * psi.col(0)), S(0.5) * psi.col(1).dot(dg * psi.col(1)),
            S(0.5) * psi.col(2).dot(dg * psi.col(2)), psi.col(1).dot(dg * psi.col(2)),
            psi.col(0).dot(dg * psi.col(2)), psi.col(0).dot(dg * psi.col(1));
        return e;
    }

    // ---- kernels ----------------------------------------------------------------------------

    /// Strain energy W(q).
    S energy(const NodalVector& q) const noexcept {
        const Vec<S, gram> dg = gram_change(reduce(q));
        const Vec<S, gram_pad> sigma = apply_operator(dg);
        return S(0.5) * dg.dot(sigma.template head<gram>());
    }

    /// Internal forces f = dW/dq.
    void internal_forces(const NodalVector& q, NodalVector& f) const noexcept {
        const Mat<S, 3, blocks> v = reduce(q);
        const Mat<S, blocks, blocks> s = stress_matrix(v);
        const Mat<S, 3, blocks> fv = S(2) * v * s;
        expand_forces(fv, f);
    }

    /// Internal forces f and consistent tangent k = d f / d q (symmetric).
    void tangent(const NodalVector& q, NodalVector& f, NodalMatrix& k) const noexcept {
        const Mat<S, 3, blocks> v = reduce(q);
        const Mat<S, blocks, blocks> s = stress_matrix(v);
        const Mat<S, 3, blocks> fv = S(2) * v * s;
        expand_forces(fv, f);

        // The vectors padded to 4 lanes, for the products along a block's columns.
        std::array<Packet, blocks> vp;
        for (int d = 0; d < blocks; ++d) {
            vp[static_cast<std::size_t>(d)] << v.col(d), S(0);
        }
        // Block row a of the reduced matrix, a Gram entry (c, d) at a time:
        //   X_a[i][(c, d)] = sum_b v_b[i] C[(c, d)][(b, a)]                  (material_rows),
        //   K_r[(a, i), (c, j)] = 4 sum_d X_a[i][(c, d)] v_d[j] + 2 S_ac delta_ij,
        // for c >= a only (K_r is symmetric), written scaled straight into k at the blocks of
        // the full vector (T^T K_r T: the centre-line differences carry 1 / chord each); the
        // rows and columns of x0 of the first node are filled from them at the end.
        alignas(32) S x[3][gram_pad];
        const Packet e0 = Packet::Unit(0);
        const Packet e1 = Packet::Unit(1);
        const Packet e2 = Packet::Unit(2);
        for (int a = 0; a < blocks; ++a) {
            // Gram entries (c, d) with c, d < a are not needed for c >= a: the first
            // a (a + 1) / 2 of the order (gram_index_table()).
            const int first = (a * (a + 1) / 2) / 4 * 4;
            int r = first;
            for (; r + 12 <= gram_pad; r += 12) {
                material_rows<12>(a, r, v, x);
            }
            if (gram_pad - r == 8) {
                material_rows<8>(a, r, v, x);
            } else if (gram_pad - r == 4) {
                material_rows<4>(a, r, v, x);
            }
            const int fa = 3 * full_block(a);
            const S sa = scale(a);
            for (int c = a; c < blocks; ++c) {
                // The geometric part, 2 S_ac delta_ij, as the starting values (over 4).
                const S geo = S(0.5) * s(a, c);
                Packet o0 = geo * e0;
                Packet o1 = geo * e1;
                Packet o2 = geo * e2;
                for (int d = 0; d < blocks; ++d) {
                    const int g = gram_at(c, d);
                    const Packet& w = vp[static_cast<std::size_t>(d)];
                    o0 += x[0][g] * w;
                    o1 += x[1][g] * w;
                    o2 += x[2][g] * w;
                }
                const S sac = S(4) * sa * scale(c);
                Mat<S, 3, 3> blk;
                blk.col(0) = sac * o0.template head<3>();
                blk.col(1) = sac * o1.template head<3>();
                blk.col(2) = sac * o2.template head<3>();
                // blk(j, i) = k(fc + j, fa + i).
                const int fc = 3 * full_block(c);
                k.template block<3, 3>(fc, fa) = blk;
                if (c != a) {
                    k.template block<3, 3>(fa, fc) = blk.transpose();
                }
            }
        }
        // x0 of the first node: minus the sum of the difference blocks, in its columns (rows
        // of the other blocks), then its rows by symmetry, then the corner.
        k.template block<dofs - 3, 3>(3, 0) = -k.template block<dofs - 3, 3>(3, 9);
        for (int c = 1; c < nodes - 1; ++c) {
            k.template block<dofs - 3, 3>(3, 0) -= k.template block<dofs - 3, 3>(3, 9 * (c + 1));
        }
        k.template block<3, dofs - 3>(0, 3) = k.template block<dofs - 3, 3>(3, 0).transpose();
        Mat3<S> corner = -k.template block<3, 3>(9, 0);
        for (int c = 1; c < nodes - 1; ++c) {
            corner -= k.template block<3, 3>(9 * (c + 1), 0);
        }
        k.template block<3, 3>(0, 0) = corner;
    }

    /// Consistent mass matrix \f$ \int \rho N^T N \, dV \f$ (constant).
    NodalMatrix mass_matrix() const {
        NodalMatrix m = NodalMatrix::Zero();
        for (int a = 0; a < 3 * nodes; ++a) {
            for (int c = 0; c < 3 * nodes; ++c) {
                m.template block<3, 3>(3 * a, 3 * c).diagonal().setConstant(m_mass(a, c));
            }
        }
        return m;
    }

    const NodalVector& reference() const noexcept { return m_reference; }
    S radius() const noexcept { return m_radius; }
    const Material& material() const noexcept { return m_material; }
    /// Reference arc length of the centre line.
    S length() const noexcept { return m_length; }
    /// Rank of the Gram operator (<= gram): its eigenvalues above 1e-13 of the largest.
    int rank() const noexcept { return m_rank; }

  private:
    using Dense = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;

    struct PointMap {
        Mat<S, blocks, 3> psi; ///< psi_I = sum_i Q_iI phi_i: E_IJ = psi_I^T dGamma psi_J / 2
        S det;                 ///< det A (reference volume per d zeta d xi1 d xi2)
    };

    /// Gram entries padded to a multiple of 4 (the rows of the stored operator).
    static constexpr int gram_pad = (gram + 3) / 4 * 4;
    using Packet = Vec<S, 4>;

    S scale(int c) const noexcept { return is_difference(c) ? m_inv_chord : S(1); }

    /// Rows [r0, r0 + R) of x[i][g] = sum_b v_b[i] C[g][(b, a)] (C symmetric: the columns
    /// (b, a) of the stored operator), accumulated in registers, 4 rows a packet.
    template<int R>
    void
    material_rows(int a, int r0, const Mat<S, 3, blocks>& v, S (&x)[3][gram_pad]) const noexcept {
        constexpr int np = R / 4;
        Packet acc0[np];
        Packet acc1[np];
        Packet acc2[np];
        for (int t = 0; t < np; ++t) {
            acc0[t].setZero();
            acc1[t].setZero();
            acc2[t].setZero();
        }
        for (int b = 0; b < blocks; ++b) {
            const S* col = m_operator.data() + gram_pad * gram_at(b, a) + r0;
            const S w0 = v(0, b);
            const S w1 = v(1, b);
            const S w2 = v(2, b);
            for (int t = 0; t < np; ++t) {
                const Packet c = Eigen::Map<const Packet>(col + 4 * t);
                acc0[t] += w0 * c;
                acc1[t] += w1 * c;
                acc2[t] += w2 * c;
            }
        }
        for (int t = 0; t < np; ++t) {
            Eigen::Map<Packet> x0(&x[0][r0 + 4 * t]);
            Eigen::Map<Packet> x1(&x[1][r0 + 4 * t]);
            Eigen::Map<Packet> x2(&x[2][r0 + 4 * t]);
            x0 = acc0[t];
            x1 = acc1[t];
            x2 = acc2[t];
        }
    }

    /// C dg (the padding rows are zero).
    Vec<S, gram_pad> apply_operator(const Vec<S, gram>& dg) const noexcept {
        Vec<S, gram_pad> out;
        operator_rows<gram_pad>(dg, out.data());
        return out;
    }
    /// The last R rows of C dg, at most 36 at a time in registers.
    template<int R>
    void operator_rows(const Vec<S, gram>& dg, S* out) const noexcept {
        constexpr std::size_t np = (R > 36 ? 32 : R) / 4;
        constexpr int rest = R - static_cast<int>(4 * np);
        const int r0 = gram_pad - R;
        std::array<Packet, np> acc;
        for (std::size_t t = 0; t < np; ++t) {
            acc[t].setZero();
        }
        for (int g = 0; g < gram; ++g) {
            const S* col = m_operator.data() + gram_pad * g + r0;
            const S w = dg[g];
            for (std::size_t t = 0; t < np; ++t) {
                acc[t] += w * Eigen::Map<const Packet>(col + 4 * t);
            }
        }
        for (std::size_t t = 0; t < np; ++t) {
            Eigen::Map<Packet> o(out + r0 + 4 * t);
            o = acc[t];
        }
        if constexpr (rest > 0) {
            operator_rows<rest>(dg, out);
        }
    }

    static constexpr int full_block(int c) noexcept {
        // Reduced block -> full block index (3 k + component).
        if (c < nodes - 1) {
            return 3 * (c + 1);
        }
        if (c < 2 * nodes - 1) {
            return 3 * (c - (nodes - 1)) + 1;
        }
        return 3 * (c - (2 * nodes - 1)) + 2;
    }
    static constexpr bool is_difference(int c) noexcept { return c < nodes - 1; }

    static Vec3<S> interpolate(const NodalVector& q, const Vec<S, nodes>& n, int offset) noexcept {
        Vec3<S> x = Vec3<S>::Zero();
        for (int k = 0; k < nodes; ++k) {
            x += n[k] * q.template segment<3>(9 * k + offset);
        }
        return x;
    }

    /// V = T q: centre-line differences divided by the reference chord (so that every column of
    /// V is dimensionless and of order one, whatever the element length: the Gram operator's
    /// eigenvalues then do not spread like (length / section)^4), section vectors as they are.
    Mat<S, 3, blocks> reduce(const NodalVector& q) const noexcept {
        Mat<S, 3, blocks> v;
        for (int c = 0; c < blocks; ++c) {
            const int fb = full_block(c);
            v.col(c) = q.template segment<3>(3 * fb);
            if (is_difference(c)) {
                v.col(c) = (v.col(c) - q.template segment<3>(0)) * m_inv_chord;
            }
        }
        return v;
    }

    /// f = T^T f_V.
    void expand_forces(const Mat<S, 3, blocks>& fv, NodalVector& f) const noexcept {
        f.setZero();
        for (int c = 0; c < blocks; ++c) {
            if (is_difference(c)) {
                const Vec3<S> fc = fv.col(c) * m_inv_chord;
                f.template segment<3>(3 * full_block(c)) += fc;
                f.template segment<3>(0) -= fc;
            } else {
                f.template segment<3>(3 * full_block(c)) += fv.col(c);
            }
        }
    }

    /// The change of the Gram matrix, Gamma - Gamma0, by its entries (a <= c), each
    /// off-diagonal one counted twice (once for (a, c), once for (c, a)): W = 1/2 dg^T C dg.
    Vec<S, gram> gram_change(const Mat<S, 3, blocks>& v) const noexcept {
        Vec<S, gram> dg;
        for (int a = 0; a < blocks; ++a) {
            for (int c = a; c < blocks; ++c) {
                const S entry = v.col(a).dot(v.col(c)) - m_gram0(a, c);
                dg[gram_at(a, c)] = a == c ? entry : S(2) * entry;
            }
        }
        return dg;
    }

    /// S = dW/dGamma = C dg (symmetric).
    Mat<S, blocks, blocks> stress_matrix(const Mat<S, 3, blocks>& v) const noexcept {
        const Vec<S, gram_pad> sigma = apply_operator(gram_change(v));
        Mat<S, blocks, blocks> s;
        for (int a = 0; a < blocks; ++a) {
            for (int c = 0; c < blocks; ++c) {
                s(a, c) = sigma[gram_at(a, c)];
            }
        }
        return s;
    }

    static constexpr std::array<std::array<int, blocks>, blocks> gram_index_table() noexcept {
        // Column by column of the upper triangle: for every m, the m (m + 1) / 2 entries (a, c)
        // with a, c < m come first.
        std::array<std::array<int, blocks>, blocks> idx{};
        int n = 0;
        for (int c = 0; c < blocks; ++c) {
            for (int a = 0; a <= c; ++a) {
                idx[static_cast<std::size_t>(a)][static_cast<std::size_t>(c)] = n;
                idx[static_cast<std::size_t>(c)][static_cast<std::size_t>(a)] = n;
                ++n;
            }
        }
        return idx;
    }
    static constexpr auto gram_index = gram_index_table();
    static constexpr int gram_at(int a, int c) noexcept {
        return gram_index[static_cast<std::size_t>(a)][static_cast<std::size_t>(c)];
    }
    /// The order of the Gram entries in the set-up (build()): row by row of the upper
    /// triangle. The operator is integrated and decomposed in it, then stored in the kernels'
    /// order (gram_at()).
    static constexpr std::array<std::array<int, blocks>, blocks> setup_index_table() noexcept {
        std::array<std::array<int, blocks>, blocks> idx{};
        int n = 0;
        for (int a = 0; a < blocks; ++a) {
            for (int c = a; c < blocks; ++c) {
                idx[static_cast<std::size_t>(a)][static_cast<std::size_t>(c)] = n;
                idx[static_cast<std::size_t>(c)][static_cast<std::size_t>(a)] = n;
                ++n;
            }
        }
        return idx;
    }
    static constexpr auto setup_index = setup_index_table();
    static constexpr int setup_at(int a, int c) noexcept {
        return setup_index[static_cast<std::size_t>(a)][static_cast<std::size_t>(c)];
    }

    /// Coefficient vectors phi_i (i = 1, 2, 3) of a_i = V phi_i at (zeta, xi1, xi2).
    Mat<S, blocks, 3> phi(S zeta, S xi1, S xi2) const noexcept {
        const Vec<S, nodes> n = Shape::values(zeta);
        const Vec<S, nodes> dn = Shape::derivatives(zeta);
        Mat<S, blocks, 3> p = Mat<S, blocks, 3>::Zero();
        for (int k = 0; k < nodes; ++k) {
            const int g1 = nodes - 1 + k;
            const int g2 = 2 * nodes - 1 + k;
            p(g1, 0) = n[k];
            p(g2, 1) = n[k];
            if (k >= 1) {
                p(k - 1, 2) = dn[k] * m_chord;
            }
            p(g1, 2) = xi1 * dn[k];
            p(g2, 2) = xi2 * dn[k];
        }
        return p;
    }

    PointMap point_map(S zeta, S xi1, S xi2) const {
        const Mat<S, 3, blocks> v0 = reduce(m_reference);
        const Mat<S, 3, 3> a = v0 * phi(zeta, xi1, xi2);
        const Mat<S, 3, 3> ac = v0 * phi(zeta, S(0), S(0));
        // Local orthonormal frame at the centre of the section.
        const S lt = ac.col(2).norm();
        if (!(lt > S(0))) {
            throw InvalidArgument(detail::concat(
                "EnrichedBeam: reference tangent |dX0/dzeta| = ", lt, " at zeta = ", zeta,
                ": expected > 0 (degenerate element of zero length?)"));
        }
        const Vec3<S> e3 = ac.col(2) / lt;
        Vec3<S> e1 = ac.col(0) - ac.col(0).dot(e3) * e3;
        const S l1 = e1.norm();
        if (!(l1 > S(1e-8) * ac.col(0).norm()) || !(l1 > S(0))) {
            throw InvalidArgument(detail::concat(
                "EnrichedBeam: reference section vector G1 component normal to the tangent = ", l1,
                " at zeta = ", zeta, ": expected > 0 (G1 parallel to the tangent?)"));
        }
        e1 /= l1;
        Mat3<S> r;
        r.col(0) = e1;
        r.col(1) = e3.cross(e1);
        r.col(2) = e3;
        const S det = a.determinant();
        if (!(det > S(0))) {
            throw InvalidArgument(detail::concat(
                "EnrichedBeam: reference volume ratio det(A) = ", det, " at (zeta, xi1, xi2) = (",
                zeta, ", ", xi1, ", ", xi2,
                "): expected > 0 (degenerate element, or radius larger than the radius of "
                "curvature?)"));
        }
        PointMap pm;
        pm.psi = phi(zeta, xi1, xi2) * (a.inverse() * r);
        pm.det = det;
        return pm;
    }

    /// Rows of the Voigt strain in the vech(dGamma) space.
    /// @param l 6 x gram, overwritten.
    static void strain_rows(const Mat<S, blocks, 3>& psi, Dense& l) noexcept {
        l.setZero();
        // (row, I, J): E_II rows carry 1/2, engineering shears 2 E_IJ carry 1.
        constexpr std::array<std::array<int, 2>, 6> ij{
            {{0, 0}, {1, 1}, {2, 2}, {1, 2}, {0, 2}, {0, 1}}};
        for (int row = 0; row < 6; ++row) {
            const int i = ij[static_cast<std::size_t>(row)][0];
            const int j = ij[static_cast<std::size_t>(row)][1];
            const S scale = (i == j) ? S(0.5) : S(1);
            for (int a = 0; a < blocks; ++a) {
                for (int c = a; c < blocks; ++c) {
                    // Symmetric L = scale (psi_i psi_j^T + psi_j psi_i^T) / 2 ... in vech form the
                    // off-diagonal entry counts twice.
                    const S sym = S(0.5) * (psi(a, i) * psi(c, j) + psi(a, j) * psi(c, i));
                    l(row, setup_at(a, c)) += scale * ((a == c) ? sym : S(2) * sym);
                }
            }
        }
    }

    /// kk += w a^T m b (a, b: 6 x gram, m: 6 x 6), as plain loops: no matrix-product kernel
    /// is instantiated for the set-up.
    static void
    weighted_product(Dense& kk, const Dense& a, const Mat<S, 6, 6>& m, const Dense& b, S w) {
        Mat<S, 6, gram> mb;
        for (int c = 0; c < gram; ++c) {
            for (int i = 0; i < 6; ++i) {
                S sum = 0;
                for (int k = 0; k < 6; ++k) {
                    sum += m(i, k) * b(k, c);
                }
                mb(i, c) = w * sum;
            }
        }
        for (int c = 0; c < gram; ++c) {
            for (int r = 0; r < gram; ++r) {
                S sum = 0;
                for (int i = 0; i < 6; ++i) {
                    sum += a(i, r) * mb(i, c);
                }
                kk(r, c) += sum;
            }
        }
    }

    void build(const BeamIntegration& opt) {
        const int na = opt.axial_points > 0 ? opt.axial_points : 2 * order + 2;
        const GaussLegendre<S> axial(na);
        const DiskRule<S> disk(m_radius, opt.section_degree);
        const Mat<S, 6, 6>& c_full = m_material.full();
        const Mat<S, 6, 6>& d_law = m_material.higher_order();
        const Mat<S, 6, 6> c_minus_d = c_full - d_law;
        const S g_mod = d_law(3, 3);
        const S rho = m_material.density();

        const Mat<S, 3, blocks> v0 = reduce(m_reference);
        m_gram0 = v0.transpose() * v0;

        // The set-up runs once per element: dynamic sizes and plain loops here
        // (weighted_product()), so that it instantiates no matrix-product kernel and its
        // eigen-solver is compiled once for all element orders (fixed sizes cost tens of
        // seconds of compilation per order, for no measurable gain at run time).
        Dense kk = Dense::Zero(gram, gram);
        Dense l0(6, gram);
        Dense l(6, gram);
        m_mass.setZero();
        m_length = 0;
        using R = BeamIntegration::Reduced;
        // Part of 1/2 E0 : C : E0 moved to the reduced rule: none, the shears, or all of it.
        Mat<S, 6, 6> c_reduced = Mat<S, 6, 6>::Zero();
        if (opt.reduced == R::shear) {
            c_reduced(3, 3) = g_mod;
            c_reduced(4, 4) = g_mod;
        } else if (opt.reduced == R::constant_part) {
            c_reduced = c_full;
        }
        const Mat<S, 6, 6> c_centre = c_minus_d - c_reduced;
        for (const auto& ap : axial.points()) {
            strain_rows(point_map(ap.zeta, 0, 0).psi, l0);
            m_length += ap.weight * centreline_derivative(m_reference, ap.zeta).norm();
            const Vec<S, nodes> n = Shape::values(ap.zeta);
            for (const auto& sp : disk.points()) {
                const PointMap pm = point_map(ap.zeta, sp.xi1, sp.xi2);
                const S w = ap.weight * sp.weight * pm.det;
                strain_rows(pm.psi, l);
                // 1/2 E:D:E + 1/2 E0:(C - D):E0 - (the reduced part, added back below).
                weighted_product(kk, l, d_law, l, w);
                weighted_product(kk, l0, c_centre, l0, w);
                // Mass: x = sum_k N_k (x0_k + xi1 g1_k + xi2 g2_k).
                Vec<S, 3 * nodes> nu;
                for (int k = 0; k < nodes; ++k) {
                    nu[3 * k] = n[k];
                    nu[3 * k + 1] = sp.xi1 * n[k];
                    nu[3 * k + 2] = sp.xi2 * n[k];
                }
                for (int a = 0; a < 3 * nodes; ++a) {
                    for (int c = 0; c < 3 * nodes; ++c) {
                        m_mass(a, c) += (w * rho) * nu[a] * nu[c];
                    }
                }
            }
        }
        if (opt.reduced != R::none) {
            const GaussLegendre<S> reduced(order);
            for (const auto& ap : reduced.points()) {
                strain_rows(point_map(ap.zeta, 0, 0).psi, l0);
                S area = 0;
                for (const auto& sp : disk.points()) {
                    area += sp.weight * point_map(ap.zeta, sp.xi1, sp.xi2).det;
                }
                weighted_product(kk, l0, c_reduced, l0, ap.weight * area);
            }
        }
        const Dense kd = S(0.5) * (kk + kk.transpose());

        // K without its null part (eigenvalues below 1e-13 of the largest: round-off of the
        // quadrature), and C on the Gram entries: W = 1/2 vech^T K vech = 1/2 dg^T C dg with dg
        // counting each off-diagonal entry twice, so C = H K H, H halving the off-diagonals.
        const SymmetricEigen<S> eig = symmetric_eigen(kd);
        const Vec<S, gram> lambda = eig.values;
        const S lmax = lambda.cwiseAbs().maxCoeff();
        Vec<S, gram> half;
        for (int a = 0; a < blocks; ++a) {
            for (int c = a; c < blocks; ++c) {
                half[setup_at(a, c)] = a == c ? S(1) : S(0.5);
            }
        }
        Dense op = Dense::Zero(gram, gram);
        m_rank = 0;
        for (int r = 0; r < gram; ++r) {
            if (!(std::abs(lambda[r]) > S(1e-13) * lmax)) {
                continue;
            }
            const Vec<S, gram> u = half.cwiseProduct(eig.vectors.col(r));
            for (int b = 0; b < gram; ++b) {
                for (int a = 0; a < gram; ++a) {
                    op(a, b) += lambda[r] * u[a] * u[b];
                }
            }
            ++m_rank;
        }
        // Stored in the kernels' order of the Gram entries (gram_index_table()), an exact
        // permutation.
        std::array<int, gram> to_kernel{};
        for (int a = 0; a < blocks; ++a) {
            for (int c = a; c < blocks; ++c) {
                to_kernel[static_cast<std::size_t>(setup_at(a, c))] = gram_at(a, c);
            }
        }
        m_operator.setZero();
        for (int b = 0; b < gram; ++b) {
            for (int a = 0; a < gram; ++a) {
                m_operator(
                    to_kernel[static_cast<std::size_t>(a)],
                    to_kernel[static_cast<std::size_t>(b)]) = op(a, b);
            }
        }
    }

    NodalVector m_reference;
    S m_radius;
    Material m_material;
    S m_length = 0;
    S m_chord = 1;
    S m_inv_chord = 1;
    int m_rank = 0;
    Mat<S, blocks, blocks> m_gram0;
    /// C, the second derivative of W in the Gram entries (gram_change()), symmetric; its
    /// columns padded with zero rows to gram_pad.
    Mat<S, gram_pad, gram> m_operator;
    Mat<S, 3 * nodes, 3 * nodes> m_mass;
};

using LinearBeam = EnrichedBeam<LagrangeShape<1>>;
using QuadraticBeam = EnrichedBeam<LagrangeShape<2>>;
using CubicBeam = EnrichedBeam<LagrangeShape<3>>;

static_assert(BeamElement<LinearBeam>);
static_assert(BeamElement<QuadraticBeam>);
static_assert(BeamElement<CubicBeam>);

} // namespace tangle::beam
