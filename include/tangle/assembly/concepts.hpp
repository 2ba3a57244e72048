#pragma once
/// @file
/// @brief Concepts of the assembly module.

#include <tangle/assembly/sparse_system.hpp>
#include <tangle/core/types.hpp>

#include <concepts>
#include <string>

namespace tangle::assembly {

/// A contribution to the residual r = f_int - f_ext and its tangent dr/dq.
/// declare() registers its DOF blocks in the pattern (once per pattern build); add_to() adds
/// its residual, and its tangent when sys.wants_matrix(), at the full configuration q and load
/// factor lambda; energy() is its potential (0 for non-conservative terms). add_to() and
/// energy() are const and leave the term as it is (state that follows the configuration is
/// placed by ConfigurationTerm::prepare() before the assembly): concurrent calls on one term,
/// into distinct systems, are safe.
/// Semantic: the residual is the gradient of energy() for conservative terms and the tangent
/// the Jacobian of the residual. Models: ElasticFibres, NodalLoads, EndMoment.
template<class T>
concept AssemblyTerm =
    requires(T& t, const T& ct, SparseSystem& sys, const Vector& q, double lambda) {
        t.declare(sys);
        ct.add_to(q, lambda, sys);
        { ct.energy(q, lambda) } -> std::convertible_to<double>;
    };

/// A term with a state that follows the converged increments (e.g. the winding count of an end
/// moment, or friction history): commit() after convergence, revert() to the last commit.
template<class T>
concept HistoryTerm = requires(T& t, const Vector& q, double lambda) {
    t.commit(q, lambda);
    t.revert();
};

/// A term whose blocks may change from one assembly to the next (e.g. contact elements): the
/// model rebuilds the pattern whenever pattern_changed() says so.
template<class T>
concept DynamicPatternTerm = requires(const T& t) {
    { t.pattern_changed() } -> std::convertible_to<bool>;
};

/// A term with state that depends on the configuration and is placed before each assembly
/// (e.g. contact points that follow the fibres): prepare(q, lambda) at the full configuration,
/// then add_to() at the same q. The model calls prepare() before it checks the pattern, so a
/// term may change its pattern there.
template<class T>
concept ConfigurationTerm =
    requires(T& t, const Vector& q, double lambda) { t.prepare(q, lambda); };

/// A term that knows the magnitude of the forces it applied at its last assembly (contact
/// forces, applied loads): force_scale(). Model::force_scale() takes the largest.
template<class T>
concept ForceScaleTerm = requires(const T& t) {
    { t.force_scale() } -> std::convertible_to<double>;
};

/// A term that can tell an inadmissible configuration: an empty message when q is admissible.
template<class T>
concept AdmissibilityTerm = requires(const T& t, const Vector& q) {
    { t.inadmissibility(q) } -> std::convertible_to<std::string>;
};

} // namespace tangle::assembly
