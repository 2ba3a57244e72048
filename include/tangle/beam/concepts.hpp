#pragma once
/// @file
/// @brief Concepts of the beam module: shape functions, quadrature rules, materials, elements.

#include <tangle/core/types.hpp>

#include <concepts>
#include <span>

namespace tangle::beam {

/// A point of a rule on the cross-section: coordinates (xi1, xi2) and weight.
template<class S>
struct SectionPoint {
    S xi1;
    S xi2;
    S weight;
};

/// A point of a rule on the parent axis [-1, 1].
template<class S>
struct AxialPoint {
    S zeta;
    S weight;
};

/// 1D shape functions on the parent interval [-1, 1], nodes equally spaced.
/// Semantic: values sum to 1 (partition of unity), derivatives sum to 0, N_k(zeta_j) = delta_kj.
/// Models: LagrangeShape<1>, LagrangeShape<2>, LagrangeShape<3>.
template<class F>
concept ShapeFunctions = requires(typename F::Scalar z) {
    requires std::floating_point<typename F::Scalar>;
    requires F::order >= 1 && F::nodes == F::order + 1;
    { F::values(z) } -> std::same_as<Vec<typename F::Scalar, F::nodes>>;
    { F::derivatives(z) } -> std::same_as<Vec<typename F::Scalar, F::nodes>>;
    { F::second_derivatives(z) } -> std::same_as<Vec<typename F::Scalar, F::nodes>>;
    { F::node_coordinate(0) } -> std::same_as<typename F::Scalar>;
};

/// A quadrature rule on [-1, 1], chosen at setup time (the element kernels never see it).
/// Semantic: sum of weights = 2, exact for polynomials up to degree() .
/// Models: GaussLegendre.
template<class Q>
concept AxialQuadrature = requires(const Q& q) {
    typename Q::Scalar;
    { q.points() } -> std::convertible_to<std::span<const AxialPoint<typename Q::Scalar>>>;
    { q.degree() } -> std::convertible_to<int>;
};

/// A quadrature rule over the disk |xi| <= r.
/// Semantic: weights sum to pi r^2; exact for polynomials in (xi1, xi2) up to degree().
/// Models: DiskRule.
template<class R>
concept SectionRule = requires(const R& rule) {
    typename R::Scalar;
    { rule.points() } -> std::convertible_to<std::span<const SectionPoint<typename R::Scalar>>>;
    { rule.radius() } -> std::same_as<typename R::Scalar>;
    { rule.degree() } -> std::convertible_to<int>;
};

/// A hyperelastic law of the enriched beam, written on the Green-Lagrange strain in Voigt
/// form (E11, E22, E33, 2E23, 2E13, 2E12) in the local frame (G1, G2, T).
/// Semantic: full() acts on the strain constant over the section (3D law), higher_order() on
/// the rest; both symmetric positive definite; density() is the mass per unit volume.
/// Models: TwoLawKirchhoff.
template<class M>
concept BeamMaterial = requires(const M& m) {
    typename M::Scalar;
    { m.full() } -> std::convertible_to<Mat<typename M::Scalar, 6, 6>>;
    { m.higher_order() } -> std::convertible_to<Mat<typename M::Scalar, 6, 6>>;
    { m.density() } -> std::same_as<typename M::Scalar>;
};

/// Compile-time facts of a beam element: scalar, node count, nodal vector and matrix types.
template<class E>
concept ElementTraits = requires {
    typename E::Scalar;
    typename E::NodalVector;
    typename E::NodalMatrix;
    requires std::floating_point<typename E::Scalar>;
    requires E::order >= 1 && E::nodes == E::order + 1 && E::dofs_per_node == 9;
    requires E::dofs == E::nodes* E::dofs_per_node;
};

/// A beam element: energy, internal forces and tangent from the nodal vector q, laid out
/// node by node as (x0, g1, g2).
/// Semantic: internal_forces == grad energy; tangent == its symmetric Jacobian; energy,
/// forces and tangent are invariant under rigid motions of q.
/// Models: EnrichedBeam<LagrangeShape<P>> for P = 1, 2, 3.
template<class E>
concept BeamElement = ElementTraits<E>
                      && requires(
                          const E& e,
                          const typename E::NodalVector& q,
                          typename E::NodalVector& f,
                          typename E::NodalMatrix& k,
                          typename E::Scalar zeta) {
                             { e.energy(q) } -> std::same_as<typename E::Scalar>;
                             e.internal_forces(q, f);
                             e.tangent(q, f, k);
                             {
                                 e.centreline(q, zeta)
                             } -> std::convertible_to<Vec3<typename E::Scalar>>;
                             { e.reference() } -> std::convertible_to<typename E::NodalVector>;
                         };

} // namespace tangle::beam
