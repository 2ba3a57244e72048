#pragma once
/// @file
/// @brief External loads: dead nodal forces and end moments applied through section vectors.

#include <tangle/assembly/concepts.hpp>
#include <tangle/assembly/sparse_system.hpp>
#include <tangle/core/error.hpp>
#include <tangle/core/types.hpp>

#include <array>
#include <cmath>
#include <functional>
#include <utility>
#include <vector>

namespace tangle::bc {

/// Dead loads f_ext = a(lambda) f on given full DOFs, a(lambda) = lambda unless a load path is
/// set (hold a load while something else moves, unload, cycle). Potential: -a(lambda) f . q.
class NodalLoads {
  public:
    static constexpr assembly::Roles roles =
        assembly::Role::configuration | assembly::Role::force_scale;

    NodalLoads() = default;
    /// Loads scaled by path(lambda) instead of lambda.
    explicit NodalLoads(std::function<double(double)> path) : m_path(std::move(path)) {
        require(static_cast<bool>(m_path), "NodalLoads: load path", "empty", "a callable");
    }

    /// Adds lambda * value on full DOF @p dof (loads on the same DOF add up).
    void add(Index dof, double value) {
        require(dof >= 0, "NodalLoads::add: DOF index", dof, ">= 0");
        require_finite("NodalLoads::add: value", value);
        m_loads.push_back({dof, value});
    }

    void declare(assembly::SparseSystem& /*sys*/) {}

    void add_to(const Vector& /*q*/, double lambda, assembly::SparseSystem& sys) const {
        const double a = factor(lambda);
        for (const auto& l : m_loads) {
            sys.add_to_residual(l.dof, -a * l.value);
        }
    }

    double energy(const Vector& q, double lambda) const {
        const double a = factor(lambda);
        double e = 0;
        for (const auto& l : m_loads) {
            e -= a * l.value * q[l.dof];
        }
        return e;
    }

    /// The load factor a(lambda).
    double factor(double lambda) const { return m_path ? m_path(lambda) : lambda; }

    /// Keeps the load factor of the coming assembly (force_scale()).
    void prepare(const Vector& /*q*/, double lambda) { m_last_factor = factor(lambda); }
    /// Sum of the magnitudes of the loads at the last assembly, |a(lambda)| sum |f_i|.
    double force_scale() const {
        double f = 0;
        for (const auto& l : m_loads) {
            f += std::abs(l.value);
        }
        return std::abs(m_last_factor) * f;
    }

  private:
    struct Load {
        Index dof;
        double value;
    };
    std::vector<Load> m_loads;
    std::function<double(double)> m_path;
    double m_last_factor = 0;
};

/// A moment lambda M about a fixed unit axis e, applied on one section vector g of an end
/// node. Its potential is -lambda M theta, theta the angle of the projection p = g - (g.e)e
/// about e, measured continuously from the reference (the winding is followed across
/// increments, so the load can roll a beam past half a circle and back to a full circle):
/// \f[ \frac{\partial \theta}{\partial g} = \frac{e \times p}{|p|^2}, \qquad
///     \frac{\partial^2 \theta}{\partial g^2} = \frac{[e]_\times}{|p|^2}
///        - 2 \frac{(e \times p)\, p^T}{|p|^4} \ \text{(symmetric)}. \f]
/// For a beam section this is the work of end tractions linear in the section coordinate
/// along g (a pure bending couple); the load is configuration dependent and its stiffness
/// -lambda M d2theta/dg2 enters the tangent. Choose g as the section vector normal to e.
class EndMoment {
  public:
    static constexpr assembly::Roles roles =
        assembly::Role::history | assembly::Role::configuration | assembly::Role::force_scale;

    /// @param g_dof first of the three full DOFs of the section vector (node DOF + 3 or + 6).
    /// @param axis unit axis e (normalised here).
    /// @param moment magnitude M at lambda = 1 (right-hand rule about e).
    /// @param g_reference the section vector in the reference placement.
    EndMoment(Index g_dof, const Vec3<double>& axis, double moment, const Vec3<double>& g_reference)
        : m_dof(g_dof), m_moment(moment) {
        require(g_dof >= 0, "EndMoment: DOF index", g_dof, ">= 0");
        require_finite("EndMoment: moment", moment);
        require_all_finite("EndMoment: axis", axis);
        const double n = axis.norm();
        require(n > 0, "EndMoment: axis norm", n, "> 0");
        m_axis = axis / n;
        m_p_committed = project(g_reference);
        require(
            m_p_committed.norm() > 1e-8 * g_reference.norm(),
            "EndMoment: |section vector normal to the axis|", m_p_committed.norm(),
            "> 0 (the section vector must not be parallel to the axis)");
    }

    void declare(assembly::SparseSystem& sys) {
        const std::array<Index, 3> d{m_dof, m_dof + 1, m_dof + 2};
        m_block = sys.add_block(d);
    }

    /// Rotation angle about the axis, continuous from the reference.
    double angle(const Vector& q) const { return m_theta_committed + increment(q); }

    void add_to(const Vector& q, double lambda, assembly::SparseSystem& sys) const {
        const Vec3<double> p = project(q.segment<3>(m_dof));
        const double p2 = p.squaredNorm();
        const Vec3<double> ep = m_axis.cross(p);
        const double lm = lambda * m_moment;
        const Vec3<double> f = -lm * ep / p2;
        if (!sys.wants_matrix()) {
            sys.add_vector(m_block, f);
            return;
        }
        Mat3<double> ex;
        ex << 0, -m_axis.z(), m_axis.y(), m_axis.z(), 0, -m_axis.x(), -m_axis.y(), m_axis.x(), 0;
        Mat3<double> h = ex / p2 - 2.0 * ep * p.transpose() / (p2 * p2);
        h = 0.5 * (h + h.transpose()).eval();
        const Mat3<double> k = -lm * h;
        sys.add(m_block, f, k);
    }

    double energy(const Vector& q, double lambda) const { return -lambda * m_moment * angle(q); }

    void commit(const Vector& q, double /*lambda*/) {
        m_theta_committed = angle(q);
        m_p_committed = project(q.segment<3>(m_dof));
    }
    /// Nothing to undo: the committed angle only moves in commit().
    void revert() {}

    Index dof() const noexcept { return m_dof; }
    const Vec3<double>& axis() const noexcept { return m_axis; }

    /// Keeps the load factor of the coming assembly (force_scale()).
    void prepare(const Vector& /*q*/, double lambda) { m_last_lambda = lambda; }
    /// Magnitude |lambda M| of the moment at the last assembly (the generalised force on the
    /// section vector, a unit vector, is |lambda M| / |p|).
    double force_scale() const { return std::abs(m_last_lambda * m_moment); }

  private:
    Vec3<double> project(const Vec3<double>& g) const { return g - g.dot(m_axis) * m_axis; }
    double increment(const Vector& q) const {
        const Vec3<double> p = project(q.segment<3>(m_dof));
        return std::atan2(m_axis.dot(m_p_committed.cross(p)), m_p_committed.dot(p));
    }

    Index m_dof;
    Vec3<double> m_axis;
    double m_moment;
    double m_theta_committed = 0;
    Vec3<double> m_p_committed;
    assembly::BlockId m_block = -1;
    double m_last_lambda = 0;
};

static_assert(assembly::AssemblyTerm<NodalLoads>);
static_assert(assembly::AssemblyTerm<EndMoment>);
static_assert(assembly::HistoryTerm<EndMoment>);
static_assert(assembly::ForceScaleTerm<NodalLoads> && assembly::ForceScaleTerm<EndMoment>);
static_assert(
    assembly::check_model_roles<NodalLoads>() && assembly::check_model_roles<EndMoment>());

} // namespace tangle::bc
