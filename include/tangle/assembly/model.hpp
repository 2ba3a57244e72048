#pragma once
/// @file
/// @brief A static model composed at compile time from assembly terms over one DOF map.

#include <tangle/assembly/concepts.hpp>
#include <tangle/assembly/dof_map.hpp>
#include <tangle/assembly/sparse_system.hpp>
#include <tangle/core/error.hpp>
#include <tangle/core/timer.hpp>
#include <tangle/core/types.hpp>

#include <algorithm>
#include <array>
#include <istream>
#include <ostream>
#include <string>
#include <tuple>
#include <type_traits>
#include <utility>
#include <vector>

namespace tangle::assembly {

/// Where the assemblies of a Model spent their time (wall clock, seconds).
template<std::size_t N>
struct AssemblyStats {
    Index tangents = 0;      ///< assemblies of the residual and the tangent
    Index residuals = 0;     ///< assemblies of the residual alone
    Index patterns = 0;      ///< sparsity patterns finalised
    Index patterns_kept = 0; ///< of those, the previous one kept (SparseSystem::set_pattern_slack)
    double prepare_seconds = 0;           ///< ConfigurationTerm::prepare() (contact points placed)
    double pattern_seconds = 0;           ///< declare() and SparseSystem::finalize_pattern()
    double zero_seconds = 0;              ///< SparseSystem::set_zero()
    std::array<double, N> term_seconds{}; ///< add_to() of each term, in the model's order
};

/// The reduced static problem r(q, lambda) = 0 of a set of terms (elastic fibres, loads,
/// contact, ...). The unknowns are the free DOFs of the DOF map; prescribed and tied DOFs are
/// filled in by the map at load factor lambda. Satisfies solver::StaticProblem. The model calls
/// the optional functions of a term (commit, prepare, pattern_changed, ...) only for the roles
/// it declares (Role), and refuses at compile time a term whose roles are inconsistent.
template<AssemblyTerm... Terms>
class Model {
    static_assert((check_model_roles<Terms>() && ...));

  public:
    Model(DofMap dofs, Vector reference, Terms... terms)
        : m_dofs(std::move(dofs)), m_reference(std::move(reference)), m_terms(std::move(terms)...) {
        require(
            m_reference.size() == m_dofs.full_size(), "Model: reference vector size",
            m_reference.size(), "the DOF map's full size");
        require_all_finite("Model: reference vector", m_reference);
    }

    DofMap& dofs() noexcept {
        m_pattern_stale = true;
        return m_dofs;
    }
    const DofMap& dofs() const noexcept { return m_dofs; }
    const Vector& reference() const noexcept { return m_reference; }

    template<class T>
    T& term() noexcept {
        return std::get<T>(m_terms);
    }
    template<class T>
    const T& term() const noexcept {
        return std::get<T>(m_terms);
    }
    template<std::size_t I>
    auto& term() noexcept {
        return std::get<I>(m_terms);
    }

    /// Number of unknowns.
    Index size() const { return m_dofs.free_size(); }

    /// The free unknowns of the reference placement.
    Vector initial_guess() const {
        Vector q;
        m_dofs.restrict_to_free(m_reference, q);
        return q;
    }

    /// Full configuration at (q_red, lambda).
    void expand(const Vector& q_red, double lambda, Vector& q_full) const {
        m_dofs.expand(q_red, lambda, q_full);
    }

    /// Residual (and tangent when @p matrix) at (q_red, lambda).
    void assemble(const Vector& q_red, double lambda, bool matrix) {
        m_dofs.expand(q_red, lambda, m_full);
        prepare_terms(lambda);
        ensure_pattern(matrix);
        {
            const ScopedTimer timer(m_stats.zero_seconds);
            m_system.set_zero(matrix);
        }
        ++(matrix ? m_stats.tangents : m_stats.residuals);
        add_terms(lambda);
    }

    /// Residual r = f_int - f_ext per full DOF at (q_red, lambda), prescribed and tied DOFs
    /// included: at a converged state, r_i at a prescribed DOF is the reaction the support
    /// exerts, with the opposite sign (the force the structure needs there).
    const Vector& full_residual(const Vector& q_red, double lambda) {
        m_dofs.expand(q_red, lambda, m_full);
        prepare_terms(lambda);
        ensure_pattern(false);
        m_system.collect_full_residual(true);
        m_system.set_zero(false);
        ++m_stats.residuals;
        add_terms(lambda);
        m_system.collect_full_residual(false);
        return m_system.full_residual();
    }

    /// Full residual of one term alone (its forces on every full DOF), e.g. the contact forces.
    template<class T>
    const Vector& term_residual(const Vector& q_red, double lambda) {
        m_dofs.expand(q_red, lambda, m_full);
        prepare_terms(lambda);
        ensure_pattern(false);
        m_system.collect_full_residual(true);
        m_system.set_zero(false);
        std::get<T>(m_terms).add_to(m_full, lambda, m_system);
        m_system.collect_full_residual(false);
        return m_system.full_residual();
    }

    /// Calls f(term) for every term, in order.
    template<class F>
    void for_each_term(F&& f) {
        std::apply([&](auto&... t) { (f(t), ...); }, m_terms);
    }

    /// Magnitude of the forces present at the last assembly: the largest of the sum of the
    /// reactions' magnitudes at the prescribed DOFs and of each ForceScaleTerm's force_scale()
    /// (contact forces, applied loads). Like the residual it measures, it counts the generalised
    /// forces on section vectors (moments, the section vectors being unit vectors) with those
    /// on positions. The solvers measure equilibrium against it (solver::ForceScaledProblem).
    double force_scale() const {
        double f = m_system.reactions().cwiseAbs().sum();
        std::apply(
            [&](const auto&... t) {
                (
                    [&](const auto& term) {
                        if constexpr (Declares<std::decay_t<decltype(term)>, Role::force_scale>) {
                            f = std::max(f, static_cast<double>(term.force_scale()));
                        }
                    }(t),
                    ...);
            },
            m_terms);
        return f;
    }

    /// Empty when the configuration (q_red, lambda) is admissible for every term that can tell
    /// (no inverted element); otherwise the first term's message (solver::AdmissibleProblem).
    std::string inadmissibility(const Vector& q_red, double lambda) {
        m_dofs.expand(q_red, lambda, m_full);
        std::string why;
        std::apply(
            [&](const auto&... t) {
                (
                    [&](const auto& term) {
                        if constexpr (Declares<std::decay_t<decltype(term)>, Role::admissibility>) {
                            if (why.empty()) {
                                why = term.inadmissibility(m_full);
                            }
                        }
                    }(t),
                    ...);
            },
            m_terms);
        return why;
    }

    /// The pattern slack of the system (SparseSystem::set_pattern_slack()).
    void set_pattern_slack(double slack) { m_system.set_pattern_slack(slack); }
    /// The pattern the next build keeps or widens to, written and read back
    /// (SparseSystem::save_pattern(), restore_pattern()).
    void save_pattern(std::ostream& out) const { m_system.save_pattern(out); }
    void restore_pattern(std::istream& in) { m_system.restore_pattern(in); }

    const SparseSystem::Matrix& matrix() const noexcept { return m_system.matrix(); }
    const Vector& residual() const noexcept { return m_system.residual(); }
    const SparseSystem& system() const noexcept { return m_system; }

    /// Counts and wall times of the assemblies since construction.
    const AssemblyStats<sizeof...(Terms)>& assembly_stats() const noexcept { return m_stats; }

    /// Total potential energy (meaningful for conservative terms).
    double energy(const Vector& q_red, double lambda) {
        m_dofs.expand(q_red, lambda, m_full);
        double e = 0;
        std::apply([&](const auto&... t) { ((e += t.energy(m_full, lambda)), ...); }, m_terms);
        return e;
    }

    /// Commits the history of every HistoryTerm at a converged state.
    void commit(const Vector& q_red, double lambda) {
        m_dofs.expand(q_red, lambda, m_full);
        std::apply(
            [&](auto&... t) {
                (
                    [&](auto& term) {
                        if constexpr (Declares<std::decay_t<decltype(term)>, Role::history>) {
                            term.commit(m_full, lambda);
                        }
                    }(t),
                    ...);
            },
            m_terms);
    }

    /// Returns every HistoryTerm to its last committed state.
    void revert() {
        std::apply(
            [&](auto&... t) {
                (
                    [&](auto& term) {
                        if constexpr (Declares<std::decay_t<decltype(term)>, Role::history>) {
                            term.revert();
                        }
                    }(t),
                    ...);
            },
            m_terms);
    }

  private:
    /// Adds every term's contribution at m_full, timing each.
    void add_terms(double lambda) {
        [&]<std::size_t... I>(std::index_sequence<I...>) {
            (
                [&] {
                    const ScopedTimer timer(m_stats.term_seconds[I]);
                    std::get<I>(m_terms).add_to(m_full, lambda, m_system);
                }(),
                ...);
        }(std::index_sequence_for<Terms...>{});
    }

    /// Lets every ConfigurationTerm place its configuration-dependent state at m_full.
    void prepare_terms(double lambda) {
        const ScopedTimer timer(m_stats.prepare_seconds);
        std::apply(
            [&](auto&... t) {
                (
                    [&](auto& term) {
                        if constexpr (Declares<std::decay_t<decltype(term)>, Role::configuration>) {
                            term.prepare(m_full, lambda);
                        }
                    }(t),
                    ...);
            },
            m_terms);
    }

    /// The blocks of the terms whose pattern changed registered anew (every term's after a
    /// change of the DOF map, the others kept), and the sparsity pattern built from them for an
    /// assembly of the tangent (@p matrix) only: a residual
    /// needs the blocks alone, so the trial states of a line search, whose contact points may
    /// move into other elements and back, build no pattern.
    void ensure_pattern(bool matrix) {
        bool changed = m_pattern_stale;
        std::apply(
            [&](const auto&... t) {
                (
                    [&](const auto& term) {
                        if constexpr (Declares<
                                          std::decay_t<decltype(term)>, Role::dynamic_pattern>) {
                            changed = changed || term.pattern_changed();
                        }
                    }(t),
                    ...);
            },
            m_terms);
        if (changed) {
            const ScopedTimer timer(m_stats.pattern_seconds);
            if (m_pattern_stale) {
                m_dofs.finalize();
                m_system.reset(m_dofs);
                track_reactions();
                declare<false>();
                m_system.keep_blocks();
            } else {
                m_system.drop_unkept_blocks(m_dofs);
            }
            declare<true>();
            m_pattern_stale = false;
        }
        if (matrix && !m_system.pattern_ready()) {
            const ScopedTimer timer(m_stats.pattern_seconds);
            ++m_stats.patterns;
            m_system.finalize_pattern();
            m_stats.patterns_kept = m_system.patterns_kept();
        }
    }

    /// The blocks of the terms whose pattern changes (Role::dynamic_pattern: the contact
    /// terms) or of the others (the fibres, whose blocks are declared once per DOF map and kept
    /// by the system across contact sets: SparseSystem::keep_blocks()).
    template<bool Dynamic>
    void declare() {
        std::apply(
            [&](auto&... t) {
                (
                    [&](auto& term) {
                        if constexpr (
                            Declares<std::decay_t<decltype(term)>, Role::dynamic_pattern>
                            == Dynamic) {
                            term.declare(m_system);
                        }
                    }(t),
                    ...);
            },
            m_terms);
    }

    /// Every prescribed DOF: force_scale() counts its reaction.
    void track_reactions() {
        std::vector<Index> dofs;
        for (Index i = 0; i < m_dofs.full_size(); ++i) {
            if (m_dofs.reduced(i) < 0) {
                dofs.push_back(i);
            }
        }
        m_system.track_reactions(dofs);
    }

    DofMap m_dofs;
    Vector m_reference;
    std::tuple<Terms...> m_terms;
    SparseSystem m_system;
    Vector m_full;
    bool m_pattern_stale = true;
    AssemblyStats<sizeof...(Terms)> m_stats;
};

} // namespace tangle::assembly
