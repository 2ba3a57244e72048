#pragma once
/// @file
/// @brief Concepts of the assembly module.

#include <tangle/assembly/sparse_system.hpp>
#include <tangle/core/types.hpp>

#include <concepts>
#include <string>

namespace tangle::assembly {

/// The optional roles of an assembly term. A term takes on a role by declaring it in a static
/// member `roles` (`static constexpr assembly::Roles roles = assembly::Role::history |
/// assembly::Role::configuration;`); the model and the solvers call a role's functions only on
/// the terms that declare it. A declared role whose functions do not have the expected
/// signatures, and a role's function present on a term that does not declare the role, are
/// compile errors (RoleConsistent), never a silently skipped commit or prepare.
enum class Role : unsigned {
    history = 1U << 0U,         ///< HistoryTerm: commit(q, lambda), revert()
    dynamic_pattern = 1U << 1U, ///< DynamicPatternTerm: pattern_changed()
    configuration = 1U << 2U,   ///< ConfigurationTerm: prepare(q, lambda)
    force_scale = 1U << 3U,     ///< ForceScaleTerm: force_scale()
    admissibility = 1U << 4U,   ///< AdmissibilityTerm: inadmissibility(q)
    contact_levels = 1U << 5U,  ///< solver::ContactLevels: the contact loop's levels
    contact_motion = 1U << 6U,  ///< solver::ContactMotionTerm: contact_motion()
};

/// A set of roles.
class Roles {
  public:
    constexpr Roles() noexcept = default;
    constexpr Roles(Role r) noexcept : m_bits(static_cast<unsigned>(r)) {} // implicit: a set of one
    constexpr bool has(Role r) const noexcept { return (m_bits & static_cast<unsigned>(r)) != 0; }
    friend constexpr Roles operator|(Roles a, Roles b) noexcept {
        Roles c;
        c.m_bits = a.m_bits | b.m_bits;
        return c;
    }

  private:
    unsigned m_bits = 0;
};

constexpr Roles operator|(Role a, Role b) noexcept { return Roles(a) | Roles(b); }

/// The roles @p T declares (none without a `roles` member).
template<class T>
constexpr Roles roles_of() noexcept {
    if constexpr (requires { T::roles; }) {
        return Roles(T::roles);
    } else {
        return Roles{};
    }
}

/// @p T declares the role @p R.
template<class T, Role R>
concept Declares = roles_of<T>().has(R);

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

namespace tangle::detail {

/// @p T has a member function (not overloaded) of a role's names: declared or not, it means to
/// take the role on.
template<class T, assembly::Role R>
constexpr bool names_role() noexcept {
    using assembly::Role;
    if constexpr (R == Role::history) {
        return requires { &T::commit; } || requires { &T::revert; };
    } else if constexpr (R == Role::dynamic_pattern) {
        return requires { &T::pattern_changed; };
    } else if constexpr (R == Role::configuration) {
        return requires { &T::prepare; };
    } else if constexpr (R == Role::force_scale) {
        return requires { &T::force_scale; };
    } else if constexpr (R == Role::admissibility) {
        return requires { &T::inadmissibility; };
    } else if constexpr (R == Role::contact_levels) {
        return requires { &T::refresh_elements; } || requires { &T::refresh_normals; }
               || requires { &T::adapt_penalty; };
    } else {
        return requires { &T::contact_motion; };
    }
}

} // namespace tangle::detail

namespace tangle::assembly {

/// The role @p R of the term @p T is consistent: declared and fulfilled (@p Fulfils, the role's
/// concept, holds), or neither declared nor named (no member function of the role's names).
template<class T, Role R, bool Fulfils>
concept RoleConsistent =
    (Declares<T, R> && Fulfils) || (!Declares<T, R> && !tangle::detail::names_role<T, R>());

/// Every role the model calls (history, dynamic pattern, configuration, force scale,
/// admissibility) is consistent on @p T, each with its own message.
template<class T>
constexpr bool check_model_roles() noexcept {
    static_assert(
        RoleConsistent<T, Role::history, HistoryTerm<T>>,
        "an assembly term that declares Role::history needs commit(q, lambda) and revert(); one "
        "with commit() or revert() must declare Role::history");
    static_assert(
        RoleConsistent<T, Role::dynamic_pattern, DynamicPatternTerm<T>>,
        "an assembly term that declares Role::dynamic_pattern needs pattern_changed() const; "
        "one with pattern_changed() must declare it");
    static_assert(
        RoleConsistent<T, Role::configuration, ConfigurationTerm<T>>,
        "an assembly term that declares Role::configuration needs prepare(q, lambda); one with "
        "prepare() must declare it");
    static_assert(
        RoleConsistent<T, Role::force_scale, ForceScaleTerm<T>>,
        "an assembly term that declares Role::force_scale needs force_scale() const; one with "
        "force_scale() must declare it");
    static_assert(
        RoleConsistent<T, Role::admissibility, AdmissibilityTerm<T>>,
        "an assembly term that declares Role::admissibility needs inadmissibility(q) const; one "
        "with inadmissibility() must declare it");
    return true;
}

} // namespace tangle::assembly
