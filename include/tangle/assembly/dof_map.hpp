#pragma once
/// @file
/// @brief Map from the full vector of nodal unknowns to the reduced vector of free unknowns,
/// with Dirichlet conditions and ties (linear multi-point constraints u_a = u_b + c).

#include <tangle/core/error.hpp>
#include <tangle/core/types.hpp>

#include <functional>
#include <vector>

namespace tangle::assembly {

/// Full DOFs are of three kinds:
///  - free: one reduced unknown each;
///  - fixed: q_i = value_i + lambda rate_i (Dirichlet, lambda the load factor), or a
///    prescribed motion q_i = f_i(lambda) for paths that are not straight (fix_motion);
///  - tied: q_a = q_b + offset_a + lambda rate_a (a multi-point constraint with unit
///    coefficient, as periodic conditions need). Chains of ties are resolved to their root;
///    a tie whose root is fixed makes a fixed DOF.
/// The reduced index of a tied DOF is its root's, so assembling a full contribution into the
/// reduced system is a pure index map (T^T K T with T a 0/1 matrix, never formed).
///
/// The resolved tables (roots of the ties, numbering of the free DOFs) are a cache of the
/// declared conditions, rebuilt by finalize() and, lazily, by the first const accessor after a
/// change; they are the only mutable members, and change nothing a caller can observe. A const
/// DofMap is safe to share between threads once finalize() has run after its last change (the
/// model calls it before every pattern build).
class DofMap {
  public:
    enum class Kind : unsigned char { free, fixed, tied };

    DofMap() = default;
    explicit DofMap(Index n_full) : m_kind(static_cast<std::size_t>(n_full), Kind::free) {
        require(n_full >= 0, "DofMap: number of DOFs", n_full, ">= 0");
        const auto n = static_cast<std::size_t>(n_full);
        m_master.assign(n, -1);
        m_value.assign(n, 0.0);
        m_rate.assign(n, 0.0);
        m_motion_id.assign(n, -1);
    }

    Index full_size() const noexcept { return static_cast<Index>(m_kind.size()); }

    /// Prescribes q_i = value + lambda rate.
    void fix(Index i, double value, double rate = 0.0) {
        check_index(i, "fix");
        require_finite("DofMap::fix: value", value);
        require_finite("DofMap::fix: rate", rate);
        const auto ui = static_cast<std::size_t>(i);
        if (m_kind[ui] == Kind::tied) {
            throw InvalidArgument(tangle::detail::concat(
                "DofMap::fix: DOF ", i, " is already tied to DOF ", m_master[ui],
                ": expected a DOF that is free or fixed"));
        }
        m_kind[ui] = Kind::fixed;
        m_value[ui] = value;
        m_rate[ui] = rate;
        m_motion_id[ui] = -1;
        m_finalized = false;
    }

    /// Prescribes q_i = motion(lambda), a path that need not be straight (a section turned
    /// about an axis, a point moved on a circle). The motion must be finite wherever it is
    /// evaluated; expand() checks it.
    void fix_motion(Index i, std::function<double(double)> motion) {
        check_index(i, "fix_motion");
        require(static_cast<bool>(motion), "DofMap::fix_motion: motion of DOF", i, "a callable");
        fix(i, 0.0, 0.0);
        m_motion_id[static_cast<std::size_t>(i)] = static_cast<int>(m_motions.size());
        m_motions.push_back(std::move(motion));
    }

    /// Updates the value of a fixed DOF (e.g. a face moving by a prescribed law).
    void set_fixed_value(Index i, double value, double rate = 0.0) {
        check_index(i, "set_fixed_value");
        require(
            m_kind[static_cast<std::size_t>(i)] == Kind::fixed, "DofMap::set_fixed_value: DOF", i,
            "a fixed DOF");
        m_value[static_cast<std::size_t>(i)] = value;
        m_rate[static_cast<std::size_t>(i)] = rate;
        m_motion_id[static_cast<std::size_t>(i)] = -1;
        m_finalized = false;
    }

    /// Ties q_slave = q_master + offset + lambda rate.
    void tie(Index slave, Index master, double offset = 0.0, double rate = 0.0) {
        check_index(slave, "tie (slave)");
        check_index(master, "tie (master)");
        require(slave != master, "DofMap::tie: slave DOF", slave, "different from the master DOF");
        require_finite("DofMap::tie: offset", offset);
        require_finite("DofMap::tie: rate", rate);
        const auto us = static_cast<std::size_t>(slave);
        if (m_kind[us] != Kind::free) {
            throw InvalidArgument(tangle::detail::concat(
                "DofMap::tie: slave DOF ", slave, " is already ",
                m_kind[us] == Kind::fixed ? "fixed" : "tied", ": expected a free DOF"));
        }
        m_kind[us] = Kind::tied;
        m_master[us] = master;
        m_value[us] = offset;
        m_rate[us] = rate;
        m_finalized = false;
    }

    /// Resolves chains of ties and numbers the free DOFs (done lazily by every accessor).
    void finalize() const {
        const std::size_t n = m_kind.size();
        m_root.assign(n, -1);
        m_root_value.assign(n, 0.0);
        m_root_rate.assign(n, 0.0);
        m_root_motion.assign(n, -1);
        m_reduced.assign(n, -1);
        m_n_free = 0;
        for (std::size_t i = 0; i < n; ++i) {
            if (m_kind[i] == Kind::free) {
                m_reduced[i] = m_n_free++;
            }
        }
        for (std::size_t i = 0; i < n; ++i) {
            // Follow the chain; a chain longer than n is a cycle.
            auto j = static_cast<Index>(i);
            double value = 0.0;
            double rate = 0.0;
            std::size_t steps = 0;
            while (m_kind[static_cast<std::size_t>(j)] == Kind::tied) {
                const auto uj = static_cast<std::size_t>(j);
                value += m_value[uj];
                rate += m_rate[uj];
                j = m_master[uj];
                if (++steps > n) {
                    throw InvalidArgument(tangle::detail::concat(
                        "DofMap: the ties starting at DOF ", i,
                        " form a cycle: expected each chain of ties to end at a free or fixed "
                        "DOF"));
                }
            }
            const auto uj = static_cast<std::size_t>(j);
            if (m_kind[uj] == Kind::fixed) {
                value += m_value[uj];
                rate += m_rate[uj];
                m_reduced[i] = -1;
                m_root_motion[i] = m_motion_id[uj];
            } else {
                m_reduced[i] = m_reduced[uj];
            }
            m_root[i] = j;
            m_root_value[i] = value;
            m_root_rate[i] = rate;
        }
        m_finalized = true;
    }

    Index free_size() const {
        ensure();
        return m_n_free;
    }

    /// Reduced index of full DOF i, or -1 when its value is prescribed.
    Index reduced(Index i) const {
        ensure();
        return m_reduced[static_cast<std::size_t>(i)];
    }
    const std::vector<Index>& reduced_indices() const {
        ensure();
        return m_reduced;
    }

    Kind kind(Index i) const { return m_kind[static_cast<std::size_t>(i)]; }

    /// q_full from the free unknowns at load factor lambda.
    void expand(const Vector& q_red, double lambda, Vector& q_full) const {
        ensure();
        require(
            q_red.size() == m_n_free, "DofMap::expand: reduced size", q_red.size(), "free_size()");
        q_full.resize(full_size());
        for (std::size_t i = 0; i < m_kind.size(); ++i) {
            const Index r = m_reduced[i];
            const double base = r >= 0 ? q_red[r] : 0.0;
            q_full[static_cast<Index>(i)] = base + m_root_value[i] + lambda * m_root_rate[i];
            if (const int m = m_root_motion[i]; m >= 0) {
                const double v = m_motions[static_cast<std::size_t>(m)](lambda);
                if (!std::isfinite(v)) {
                    throw InvalidArgument(tangle::detail::concat(
                        "DofMap::expand: prescribed motion of DOF ", i, " at lambda = ", lambda,
                        " = ", v, ": expected a finite number"));
                }
                q_full[static_cast<Index>(i)] += v;
            }
        }
    }

    /// Free unknowns read off a full vector (values of the free DOFs themselves).
    void restrict_to_free(const Vector& q_full, Vector& q_red) const {
        ensure();
        q_red.resize(m_n_free);
        for (std::size_t i = 0; i < m_kind.size(); ++i) {
            if (m_kind[i] == Kind::free) {
                q_red[m_reduced[i]] = q_full[static_cast<Index>(i)];
            }
        }
    }

    /// r_red = T^T r_full: sums each full entry into its reduced unknown.
    void reduce_add(const Vector& r_full, Vector& r_red) const {
        ensure();
        for (std::size_t i = 0; i < m_kind.size(); ++i) {
            if (m_reduced[i] >= 0) {
                r_red[m_reduced[i]] += r_full[static_cast<Index>(i)];
            }
        }
    }

  private:
    void check_index(Index i, const char* where) const {
        if (i < 0 || i >= full_size()) {
            throw InvalidArgument(tangle::detail::concat(
                "DofMap::", where, ": DOF index = ", i, ": expected 0 <= index < ", full_size()));
        }
    }
    void ensure() const {
        if (!m_finalized) {
            finalize();
        }
    }

    std::vector<Kind> m_kind;
    std::vector<Index> m_master;
    std::vector<double> m_value;
    std::vector<double> m_rate;
    mutable std::vector<Index> m_root;
    mutable std::vector<double> m_root_value;
    mutable std::vector<double> m_root_rate;
    std::vector<int> m_motion_id;
    std::vector<std::function<double(double)>> m_motions;
    mutable std::vector<int> m_root_motion;
    mutable std::vector<Index> m_reduced;
    mutable Index m_n_free = 0;
    mutable bool m_finalized = false;
};

} // namespace tangle::assembly
