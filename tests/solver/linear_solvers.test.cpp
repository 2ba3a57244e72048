#include <tangle/assembly/dof_map.hpp>
#include <tangle/assembly/sparse_system.hpp>
#include <tangle/solver/linear_solvers.hpp>
#include <tangle/solver/symmetric_pattern_lu.hpp>

#include <Eigen/Dense>
#include <doctest/doctest.h>

#include <array>
#include <utility>
#include <vector>

// The unity build puts several test files in one translation unit: each file's names stay in
// its own namespace.
namespace TANGLE_TEST_UNIT {

using namespace tangle;

namespace {

constexpr Index n_dofs = 8;

/// A system over n_dofs free DOFs made of 2 x 2 blocks on the given pairs of DOFs, each block
/// symmetric positive definite, assembled once: one finalize_pattern() (pattern version
/// counted once by the system itself).
void assemble_pairs(
    assembly::SparseSystem& sys,
    const assembly::DofMap& dofs,
    const std::vector<std::array<Index, 2>>& pairs) {
    sys.reset(dofs);
    std::vector<assembly::BlockId> blocks;
    for (const auto& p : pairs) {
        blocks.push_back(sys.add_block(p));
    }
    sys.finalize_pattern();
    sys.set_zero(true);
    for (std::size_t b = 0; b < blocks.size(); ++b) {
        const double s = 1.0 + 0.25 * static_cast<double>(b);
        Eigen::Matrix2d ke;
        ke << 4 * s, -s, -s, 3 * s;
        const Eigen::Vector2d fe(1.0 + static_cast<double>(b), -0.5 * static_cast<double>(b));
        sys.add(blocks[b], fe, ke);
    }
}

/// Relative residual of a x = b, a dense copy of the sparse matrix.
double relative_error(const solver::SparseMatrix& a, const Vector& x, const Vector& b) {
    return (Eigen::MatrixXd(a) * x - b).norm() / b.norm();
}

/// The pairs of a chain 0-1-2-...-7 and of a scrambled matching: different patterns of the
/// same size, whose symbolic analyses (orderings, elimination trees) differ.
const std::vector<std::array<Index, 2>> chain = {{0, 1}, {1, 2}, {2, 3}, {3, 4},
                                                 {4, 5}, {5, 6}, {6, 7}};
const std::vector<std::array<Index, 2>> matching = {{0, 7}, {1, 4}, {2, 6}, {3, 5},
                                                    {0, 3}, {5, 6}, {1, 2}};

} // namespace

TEST_SUITE_BEGIN("solver");

TEST_CASE_TEMPLATE(
    "Factorization: two SparseSystems of the same size, each built once, with different "
    "patterns share one Factorization and both solve correctly",
    L,
    solver::Ldlt,
    solver::Lu,
    solver::SymmetricPatternLu) {
    const assembly::DofMap dofs(n_dofs);
    assembly::SparseSystem first;
    assembly::SparseSystem second;
    assemble_pairs(first, dofs, chain);
    assemble_pairs(second, dofs, matching);
    REQUIRE(first.matrix().nonZeros() == second.matrix().nonZeros());
    REQUIRE(
        solver::pattern_fingerprint(first.matrix())
        != solver::pattern_fingerprint(second.matrix()));
    // Each system finalized its pattern once: their identities still differ.
    CHECK(first.pattern_version() != second.pattern_version());
    solver::Factorization<L> lin;
    for (const auto* sys : {&first, &second, &first}) {
        Vector x;
        lin.factorize(sys->matrix(), sys->pattern_version());
        lin.solve(sys->residual(), x);
        CHECK(relative_error(sys->matrix(), x, sys->residual()) < 1e-12);
    }
}

TEST_CASE("Factorization: the symbolic analysis is redone for a new pattern even under the same "
          "version, and reused for new values on the same pattern") {
    const assembly::DofMap dofs(n_dofs);
    assembly::SparseSystem a;
    assembly::SparseSystem b;
    assemble_pairs(a, dofs, chain);
    assemble_pairs(b, dofs, matching);
    solver::Factorization<solver::Ldlt> lin;
    Vector x;
    // A caller that does not track patterns passes a constant version.
    lin.factorize(a.matrix(), 0);
    lin.solve(a.residual(), x);
    CHECK(relative_error(a.matrix(), x, a.residual()) < 1e-12);
    lin.factorize(b.matrix(), 0);
    lin.solve(b.residual(), x);
    CHECK(relative_error(b.matrix(), x, b.residual()) < 1e-12);
    CHECK(lin.analyses() == 2);
    // New values, same pattern and version: one analysis serves.
    solver::SparseMatrix scaled = b.matrix();
    scaled.coeffRef(3, 3) *= 2.0;
    scaled.coeffRef(7, 7) *= 3.0;
    lin.factorize(scaled, 0);
    lin.solve(b.residual(), x);
    CHECK(relative_error(scaled, x, b.residual()) < 1e-12);
    CHECK(lin.analyses() == 2);
    // A new finalize_pattern() of the same blocks gives a new version: analysed again.
    assemble_pairs(b, dofs, matching);
    lin.factorize(b.matrix(), b.pattern_version());
    CHECK(lin.analyses() == 3);
    lin.factorize(b.matrix(), b.pattern_version());
    CHECK(lin.analyses() == 3);
}

TEST_SUITE_END();

} // namespace TANGLE_TEST_UNIT
