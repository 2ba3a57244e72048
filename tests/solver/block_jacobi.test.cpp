// BlockJacobiBicgstab and TwoLevelBicgstab (solver/block_jacobi.hpp): BiCGSTAB preconditioned
// by the LU of the block diagonal, alone or with the coarse space of the slowest errors, on
// fibre-network tangents and a long beam's: the direct solver's solution, an exact
// preconditioner converging at once, the coarse space converging where the block diagonal
// alone does not, a budget too small reported, bad settings refused.
#include <tangle/beam/enriched_beam.hpp>
#include <tangle/core/error.hpp>
#include <tangle/solver/block_jacobi.hpp>
#include <tangle/solver/symmetric_pattern_lu.hpp>

#include <doctest/doctest.h>

#include <random>
#include <support/cantilever.hpp>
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

TEST_CASE("TwoLevelBicgstab: on a slender cantilever's tangent (100 elements, length 100 r) the "
          "coarse space of the slowest errors converges to the direct solution where the block "
          "diagonal alone does not") {
    auto model = test::make_cantilever<beam::QuadraticBeam>(
        1.0, 0.01, 100, beam::TwoLawKirchhoff<double>(1.0, 0.3));
    const Vector q = model.initial_guess();
    model.assemble(q, 1.0, true);
    const solver::SparseMatrix a = model.matrix();
    REQUIRE(a.rows() == 1800);
    const Vector b = Vector::Ones(a.rows());
    solver::SymmetricPatternLu lu;
    lu.compute(a);
    REQUIRE(lu.info() == Eigen::Success);
    const Vector reference = lu.solve(b);
    // Blocks of 32 nodes: the bending of the whole beam spans seven of them.
    solver::BlockJacobiBicgstab one_level(9 * 32, 1e-10, 2000);
    one_level.compute(a);
    REQUIRE(one_level.info() == Eigen::Success);
    (void)one_level.solve(b);
    CHECK(one_level.info() == Eigen::NoConvergence);
    solver::TwoLevelBicgstab two_level(9 * 32, 1e-10, 2000);
    two_level.compute(a);
    REQUIRE(two_level.info() == Eigen::Success);
    CHECK(two_level.preconditioner().coarse_size() == 7 * 18);
    const Vector x = two_level.solve(b);
    REQUIRE(two_level.info() == Eigen::Success);
    MESSAGE(
        "two levels: ", two_level.iterations(), " iterations, relative residual ",
        two_level.error(), "; one level: no convergence in 2000");
    CHECK(two_level.iterations() <= 30);
    // BiCGSTAB's recursive residual is below 1e-10; the true one, on a tangent whose
    // condition number is about (length / radius)^2 x elements^2, about 1e-8.
    CHECK((a * x - b).norm() <= 1e-7 * b.norm());
    CHECK((x - reference).norm() <= 1e-8 * reference.norm());
    // The same matrix again: the same solution to the last bit (fixed starts, no state kept).
    solver::TwoLevelBicgstab again(9 * 32, 1e-10, 2000);
    again.compute(a);
    CHECK(again.solve(b) == x);
    // Fewer relaxation sweeps make a poorer coarse space: more iterations.
    solver::TwoLevelBicgstab rough(9 * 32, 1e-10, 2000);
    rough.preconditioner().set_sweeps(10);
    rough.compute(a);
    const Vector xr = rough.solve(b);
    CHECK(rough.info() == Eigen::Success);
    CHECK(rough.iterations() > two_level.iterations());
    CHECK((xr - reference).norm() <= 1e-7 * reference.norm());
}

TEST_CASE("TwoLevelBicgstab: the direct solver's solution on an unsymmetric fibre network, blocks "
          "shorter than the chains, bad settings refused") {
    const solver::SparseMatrix a = chain_network(10, 30, 47);
    const Vector b = Vector::Ones(a.rows());
    solver::SymmetricPatternLu lu;
    lu.compute(a);
    REQUIRE(lu.info() == Eigen::Success);
    const Vector reference = lu.solve(b);
    solver::TwoLevelBicgstab krylov(9 * 8, 1e-12);
    krylov.preconditioner().set_modes(4);
    krylov.compute(a);
    REQUIRE(krylov.info() == Eigen::Success);
    // 300 nodes in blocks of 8: 38 blocks (the last of 4 nodes), 4 modes each.
    CHECK(krylov.preconditioner().coarse_size() == 38 * 4);
    const Vector x = krylov.solve(b);
    REQUIRE(krylov.info() == Eigen::Success);
    CHECK((x - reference).norm() <= 1e-10 * reference.norm());
    solver::BlockJacobiBicgstab one_level(9 * 8, 1e-12);
    one_level.compute(a);
    (void)one_level.solve(b);
    MESSAGE(
        krylov.iterations(), " iterations with the coarse space, ", one_level.iterations(),
        " without");
    CHECK(krylov.iterations() <= one_level.iterations());
    solver::TwoLevelBlockLu p;
    CHECK_THROWS_WITH_AS(p.set_modes(0), doctest::Contains("modes per block = 0"), InvalidArgument);
    CHECK_THROWS_WITH_AS(p.set_sweeps(-1), doctest::Contains("sweeps = -1"), InvalidArgument);
}

TEST_SUITE_END();

} // namespace TANGLE_TEST_UNIT
