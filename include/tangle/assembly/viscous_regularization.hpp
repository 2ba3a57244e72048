#pragma once
/// @file
/// @brief Viscous regularisation of a quasi-static path: forces c m (q - q_ref) / dt on the free
/// DOFs, q_ref the last converged state carried by a reference motion, dt the pseudo-time of
/// the increment. The stabilisation of implicit static codes through local instabilities
/// (a fibre that snaps over another): the snap is spread over increments instead of jumping
/// out of every Newton basin, and the work the term dissipates measures the bias it adds.

#include <tangle/assembly/concepts.hpp>
#include <tangle/assembly/sparse_system.hpp>
#include <tangle/core/error.hpp>
#include <tangle/core/types.hpp>

#include <Eigen/Core>

#include <array>
#include <cmath>
#include <functional>
#include <limits>
#include <utility>
#include <vector>

namespace tangle::assembly {

/// Viscous forces f_i = c m_i (q_i - qref_i) / dt on every full DOF i with m_i > 0 whose value
/// is not prescribed (prescribed DOFs are left out, so that their reactions, the loads a run
/// measures, carry no viscous part). Tied DOFs are damped on their own velocity, which the DOF
/// map sums into their root. dt = time_scale (lambda - lambda_n) is the pseudo-time of the
/// increment from the last commit (lambda_n, q_n); qref = motion(q_n, lambda_n, lambda), by
/// default q_n itself: the term resists the velocity relative to a reference motion (e.g. the
/// affine compression of a sample, so that the mean flow is not resisted). The term is off
/// before its first commit and while lambda = lambda_n.
///
/// A backward-Euler step of a dashpot, tangent c m_i / dt on the diagonal: symmetric positive,
/// it also stiffens the directions a quasi-static problem leaves free. The work it dissipates,
/// c m (q - qref)^2 / dt summed at each commit, is what a user compares with the external work.
///
/// State and threads: prepare() keeps qref at the lambda of the coming assembly (one call of the
/// reference motion per load factor); add_to(), energy() and increment_work() only read the term
/// (at a lambda prepare() did not see they compute qref locally), so concurrent calls are safe.
/// prepare() and commit() modify it: one thread at a time, none of them during add_to().
class ViscousRegularization {
  public:
    static constexpr Roles roles = Role::history | Role::configuration;

    /// qref (full) from the last converged state q_n at lambda_n and the current lambda.
    using ReferenceMotion =
        std::function<void(const Vector& q_n, double lambda_n, double lambda, Vector& q_ref)>;

    /// @p mass per full DOF (>= 0; 0 leaves the DOF undamped), @p coefficient c >= 0 (0: the
    /// term adds nothing), @p time_scale > 0 the pseudo-time per unit of lambda.
    ViscousRegularization(
        Vector mass, double coefficient, double time_scale = 1.0, ReferenceMotion motion = {})
        : m_mass(std::move(mass)), m_coefficient(coefficient), m_time_scale(time_scale),
          m_motion(std::move(motion)) {
        require(
            std::isfinite(coefficient) && coefficient >= 0, "ViscousRegularization: coefficient",
            coefficient, ">= 0");
        require(
            std::isfinite(time_scale) && time_scale > 0, "ViscousRegularization: time scale",
            time_scale, "> 0");
        for (Index i = 0; i < m_mass.size(); ++i) {
            if (!(std::isfinite(m_mass[i]) && m_mass[i] >= 0)) {
                throw InvalidArgument(tangle::detail::concat(
                    "ViscousRegularization: mass of DOF ", i, " = ", m_mass[i],
                    ": expected finite and >= 0"));
            }
        }
    }

    double coefficient() const noexcept { return m_coefficient; }
    const Vector& mass() const noexcept { return m_mass; }
    /// Work dissipated over the committed increments.
    double dissipated_work() const noexcept { return m_dissipated; }
    /// Restores the dissipated work (a resumed run).
    void set_dissipated_work(double w) noexcept { m_dissipated = w; }
    /// The viscous forces (as residual contributions, per full DOF) of the last committed
    /// increment at its converged state: what the increment's equilibrium included. Empty
    /// before a commit with an active term.
    const Vector& last_forces() const noexcept { return m_last_forces; }

    void declare(SparseSystem& sys) {
        m_blocks.clear();
        m_dof.clear();
        if (m_coefficient == 0) {
            return;
        }
        require(
            m_mass.size() == sys.dofs().full_size(), "ViscousRegularization: mass vector size",
            m_mass.size(), "the DOF map's full size");
        for (Index i = 0; i < m_mass.size(); ++i) {
            if (m_mass[i] > 0 && sys.dofs().reduced(i) >= 0) {
                const std::array<Index, 1> d{i};
                m_blocks.push_back(sys.add_block(d));
                m_dof.push_back(i);
            }
        }
    }

    /// The reference qref at lambda, before an assembly there (ConfigurationTerm: the model calls
    /// it before every assembly); add_to() and increment_work() at another lambda compute their
    /// own.
    void prepare(const Vector& /*q*/, double lambda) {
        if (m_motion && pseudo_time(lambda) > 0
            && (lambda != m_ref_lambda || m_ref.size() != m_previous.size())) {
            m_motion(m_previous, m_lambda_previous, lambda, m_ref);
            m_ref_lambda = lambda;
        }
    }

    void add_to(const Vector& q, double lambda, SparseSystem& sys) const {
        const double dt = pseudo_time(lambda);
        if (!(dt > 0) || m_blocks.empty()) {
            return;
        }
        Vector scratch;
        const Vector& ref = reference(lambda, scratch);
        const double scale = m_coefficient / dt;
        Eigen::Matrix<double, 1, 1> f;
        Eigen::Matrix<double, 1, 1> k;
        for (std::size_t b = 0; b < m_blocks.size(); ++b) {
            const Index i = m_dof[b];
            const double c = scale * m_mass[i];
            f[0] = c * (q[i] - ref[i]);
            k(0, 0) = c;
            if (sys.wants_matrix()) {
                sys.add(m_blocks[b], f, k);
            } else {
                sys.add_vector(m_blocks[b], f);
            }
        }
    }

    /// Not conservative: no potential.
    double energy(const Vector& /*q*/, double /*lambda*/) const { return 0; }

    /// Work c m (q - qref)^2 / dt the converged increment to (q, lambda) dissipates.
    double increment_work(const Vector& q, double lambda) const {
        const double dt = pseudo_time(lambda);
        if (!(dt > 0) || m_blocks.empty()) {
            return 0;
        }
        Vector scratch;
        const Vector& ref = reference(lambda, scratch);
        double w = 0;
        for (const Index i : m_dof) {
            const double d = q[i] - ref[i];
            w += m_mass[i] * d * d;
        }
        return m_coefficient * w / dt;
    }

    void commit(const Vector& q, double lambda) {
        prepare(q, lambda);
        m_dissipated += increment_work(q, lambda);
        const double dt = pseudo_time(lambda);
        m_last_forces.setZero(q.size());
        if (dt > 0 && !m_blocks.empty()) {
            Vector scratch;
            const Vector& ref = reference(lambda, scratch);
            for (const Index i : m_dof) {
                m_last_forces[i] = m_coefficient * m_mass[i] * (q[i] - ref[i]) / dt;
            }
        }
        m_previous = q;
        m_lambda_previous = lambda;
        m_have_previous = true;
        m_ref_lambda = std::numeric_limits<double>::quiet_NaN();
    }

    /// The reference is the last commit: nothing to undo.
    void revert() {}

  private:
    double pseudo_time(double lambda) const noexcept {
        return m_have_previous ? m_time_scale * (lambda - m_lambda_previous) : 0.0;
    }

    /// qref at lambda: q_n without a reference motion, the one prepare() placed at lambda, or
    /// else computed into @p scratch.
    const Vector& reference(double lambda, Vector& scratch) const {
        if (!m_motion) {
            return m_previous;
        }
        if (lambda == m_ref_lambda && m_ref.size() == m_previous.size()) {
            return m_ref;
        }
        m_motion(m_previous, m_lambda_previous, lambda, scratch);
        return scratch;
    }

    Vector m_mass;
    double m_coefficient = 0;
    double m_time_scale = 1;
    ReferenceMotion m_motion;
    std::vector<BlockId> m_blocks;
    std::vector<Index> m_dof;
    Vector m_previous;
    double m_lambda_previous = 0;
    bool m_have_previous = false;
    double m_dissipated = 0;
    Vector m_last_forces;
    Vector m_ref; ///< qref at m_ref_lambda, placed by prepare()
    double m_ref_lambda = std::numeric_limits<double>::quiet_NaN();
};

} // namespace tangle::assembly
