#pragma once
/// @file
/// @brief Concepts of the solver module: sparse linear solvers and static problems.

#include <tangle/core/types.hpp>

#include <Eigen/SparseCore>

#include <concepts>
#include <string>

namespace tangle::solver {

using SparseMatrix = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;

/// A direct or iterative sparse solver in Eigen's interface.
/// Semantic: after compute(a) with info() == Success, solve(b) returns x with a x = b.
/// Models: Eigen::SimplicialLDLT (symmetric; the default), Eigen::SparseLU (unsymmetric),
/// Eigen::ConjugateGradient; CHOLMOD's wrappers where available.
template<class L, class Matrix = SparseMatrix, class Vec = Vector>
concept LinearSolver = requires(L& s, const Matrix& a, const Vec& b, Vec& x) {
    s.compute(a);
    { s.info() } -> std::same_as<Eigen::ComputationInfo>;
    x = s.solve(b);
};

/// A static problem r(q, lambda) = 0 in reduced unknowns q at load factor lambda.
/// assemble() computes the residual, and the tangent dr/dq when asked.
/// Models: assembly::Model.
template<class P>
concept StaticProblem = requires(P& p, const Vector& q, double lambda, bool matrix) {
    { p.size() } -> std::convertible_to<Index>;
    p.assemble(q, lambda, matrix);
    { p.residual() } -> std::convertible_to<const Vector&>;
    { p.matrix() } -> std::convertible_to<const SparseMatrix&>;
    p.commit(q, lambda);
    p.revert();
};

/// A static problem that knows the forces it carries: force_scale() is, at the last assembly,
/// the magnitude of the forces present (applied loads, reactions at prescribed DOFs, contact
/// forces). Newton, the contact loop and the stepper measure equilibrium against it (see
/// NewtonOptions), so that the accuracy asked for does not depend on where a solve started.
/// Models: assembly::Model.
template<class P>
concept ForceScaledProblem = StaticProblem<P> && requires(const P& p) {
    { p.force_scale() } -> std::convertible_to<double>;
};

/// A static problem that can tell an inadmissible configuration (an inverted element): the
/// returned message is empty when q is admissible at lambda. Newton never steps to, and the
/// stepper never accepts, an inadmissible iterate. Models: assembly::Model.
template<class P>
concept AdmissibleProblem = StaticProblem<P> && requires(P& p, const Vector& q, double lambda) {
    { p.inadmissibility(q, lambda) } -> std::convertible_to<std::string>;
};

} // namespace tangle::solver
