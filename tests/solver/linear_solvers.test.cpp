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

TEST_CASE_TEMPLATE(
    "Factorization with a pattern slack: a pattern inside the analysed one is factorised on its "
    "analysis with the same solution, one outside it is analysed with it, and an analysed "
    "pattern grown too loose is dropped",
    L,
    solver::Ldlt,
    solver::SymmetricPatternLu) {
    const assembly::DofMap dofs(n_dofs);
    // Entries: the 8 diagonal ones and two per link. The chain without two of its links (18),
    // the chain (22), the chain with two more links (26), and the matching (22).
    const std::vector<std::array<Index, 2>> part = {{0, 1}, {1, 2}, {3, 4}, {4, 5}, {6, 7}};
    std::vector<std::array<Index, 2>> more = chain;
    more.insert(more.end(), {{0, 7}, {1, 4}});
    solver::Factorization<L> lin;
    lin.set_pattern_slack(0.2);
    auto solve = [&](const std::vector<std::array<Index, 2>>& pairs) {
        assembly::SparseSystem sys;
        assemble_pairs(sys, dofs, pairs);
        Vector x;
        lin.factorize(sys.matrix(), sys.pattern_version());
        lin.solve(sys.residual(), x);
        CHECK(relative_error(sys.matrix(), x, sys.residual()) < 1e-12);
        // The same solution as a factorisation of the matrix on its own pattern.
        solver::Factorization<L> alone;
        Vector y;
        alone.factorize(sys.matrix(), sys.pattern_version());
        alone.solve(sys.residual(), y);
        CHECK((x - y).norm() <= 1e-12 * y.norm());
        return sys.matrix().nonZeros();
    };
    REQUIRE(solve(chain) == 22);
    CHECK(lin.analyses() == 1);
    // Inside the chain's pattern, which has 22 / 18 = 1.22 times its entries (> 1.2): too
    // loose, analysed alone.
    REQUIRE(solve(part) == 18);
    CHECK(lin.analyses() == 2);
    CHECK(lin.stats().embedded == 0);
    CHECK(lin.stats().analysed_entries == 18);
    // Outside the part's pattern: analysed with it (the union is the chain's pattern).
    solve(chain);
    CHECK(lin.analyses() == 3);
    CHECK(lin.stats().analysed_entries == 22);
    // Two more links: analysed with the chain (26 entries, their union).
    REQUIRE(solve(more) == 26);
    CHECK(lin.analyses() == 4);
    // The chain again: inside, 26 / 22 = 1.18 times its entries: no analysis, its values
    // scattered into the analysed pattern.
    solve(chain);
    CHECK(lin.analyses() == 4);
    CHECK(lin.stats().embedded == 1);
    CHECK(lin.stats().analysed_entries == 26);
    CHECK(lin.stats().matrix_entries == 22);
    // The matching is not inside: the union (32 entries) is 1.45 times its entries, so it is
    // analysed alone.
    REQUIRE(solve(matching) == 22);
    CHECK(lin.analyses() == 5);
    CHECK(lin.stats().analysed_entries == 22);
    CHECK(lin.stats().new_patterns == 5);
    CHECK(lin.stats().factorizations == 6);
    CHECK(lin.stats().solves == 6);
    // Without slack every new pattern is analysed.
    solver::Factorization<L> exact;
    CHECK(exact.pattern_slack() == 0);
    CHECK_THROWS_AS(exact.set_pattern_slack(-1), InvalidArgument);
}

TEST_SUITE_END();

} // namespace TANGLE_TEST_UNIT
