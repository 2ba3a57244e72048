// BlockJacobiBicgstab (solver/block_jacobi.hpp): BiCGSTAB preconditioned by the LU of the
// block diagonal, on fibre-network tangents: the direct solver's solution, an exact
// preconditioner converging at once, a budget too small reported, bad settings refused.
#include <tangle/core/error.hpp>
#include <tangle/solver/block_jacobi.hpp>
#include <tangle/solver/symmetric_pattern_lu.hpp>

#include <doctest/doctest.h>

#include <random>
#include <support/chain_network.hpp>
#include <vector>

namespace TANGLE_TEST_UNIT {

using namespace tangle;

namespace {

solver::SparseMatrix chain_network(int chains, int nodes, unsigned seed) {
    return test::chain_network({chains, nodes, 4, true, 0}, seed);
}

} // namespace

TEST_SUITE_BEGIN("solver");

TEST_CASE("BlockJacobiBicgstab: the direct solver's solution on a fibre network, the block "
          "diagonal of whole chains as preconditioner") {
    const solver::SparseMatrix a = chain_network(10, 30, 41);
    Vector b(a.rows());
    std::mt19937 gen(42);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (Index i = 0; i < b.size(); ++i) {
        b[i] = u(gen);
    }
    solver::SymmetricPatternLu lu;
    lu.compute(a);
    REQUIRE(lu.info() == Eigen::Success);
    const Vector reference = lu.solve(b);
    solver::BlockJacobiBicgstab krylov(9 * 30, 1e-12);
    krylov.compute(a);
    REQUIRE(krylov.info() == Eigen::Success);
    const Vector x = krylov.solve(b);
    REQUIRE(krylov.info() == Eigen::Success);
    MESSAGE(krylov.iterations(), " iterations, relative residual ", krylov.error());
    CHECK(krylov.error() <= 1e-12);
    CHECK((a * x - b).norm() <= 1e-11 * b.norm());
    CHECK((x - reference).norm() <= 1e-10 * reference.norm());
    CHECK(krylov.iterations() >= 1);
    // The whole matrix as one block: the preconditioner is A's own LU, one iteration.
    solver::BlockJacobiBicgstab exact(a.rows(), 1e-12);
    exact.compute(a);
    REQUIRE(exact.info() == Eigen::Success);
    CHECK((exact.solve(b) - reference).norm() <= 1e-10 * reference.norm());
    CHECK(exact.iterations() <= 1);
    // Single unknowns as blocks (a Jacobi preconditioner) need more iterations than chains.
    solver::BlockJacobiBicgstab jacobi(1, 1e-12);
    jacobi.compute(a);
    const Vector xj = jacobi.solve(b);
    CHECK((xj - reference).norm() <= 1e-10 * reference.norm());
    CHECK(jacobi.iterations() > krylov.iterations());
}

TEST_CASE("BlockJacobiBicgstab: an iteration budget too small is reported, bad settings refused") {
    const solver::SparseMatrix a = chain_network(6, 20, 43);
    const Vector b = Vector::Ones(a.rows());
    solver::BlockJacobiBicgstab short_budget(1, 1e-14, 1);
    short_budget.compute(a);
    REQUIRE(short_budget.info() == Eigen::Success);
    const Vector x = short_budget.solve(b);
    CHECK(short_budget.info() == Eigen::NoConvergence);
    CHECK((a * x - b).norm() > 1e-14 * b.norm());
    CHECK(short_budget.error() > 1e-14);
    CHECK_THROWS_AS(solver::BlockJacobiBicgstab(0), InvalidArgument);
    CHECK_THROWS_AS(solver::BlockJacobiBicgstab(9, 0.0), InvalidArgument);
    CHECK_THROWS_AS(solver::BlockJacobiBicgstab(9, 1e-8, 0), InvalidArgument);
}

TEST_SUITE_END();

} // namespace TANGLE_TEST_UNIT
