#include <tangle/core/parallel.hpp>
#include <tangle/solver/linear_solvers.hpp>
#include <tangle/solver/symmetric_pattern_lu.hpp>

#include <Eigen/LU>
#include <doctest/doctest.h>

#include <algorithm>
#include <random>
#include <vector>

// The unity build puts several test files in one translation unit: each file's names stay in
// its own namespace.
namespace TANGLE_TEST_UNIT {

using namespace tangle;

namespace {

using Triplet = Eigen::Triplet<double>;
using solver::SparseMatrix;

/// A fibre-network-like matrix: chains of 9 x 9 node blocks (stiff, symmetric positive
/// definite), a few couplings between chains (contacts) with an unsymmetric part of relative
/// size `skew`, and the symmetric part made indefinite by `negative` soft diagonal entries;
/// with `full_nodes` the unknowns of a node are coupled with each other, as in a beam's tangent.
SparseMatrix
network(int chains, int nodes, double skew, int negative, unsigned seed, bool full_nodes = false) {
    std::mt19937 gen(seed);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    const int n = chains * nodes * 9;
    std::vector<Triplet> t;
    auto block = [&](int a, int b, double scale, double asym) {
        for (int i = 0; i < 9; ++i) {
            for (int j = 0; j < 9; ++j) {
                const double v = scale * u(gen);
                const double w = asym * u(gen);
                t.emplace_back(9 * a + i, 9 * b + j, v + w);
                t.emplace_back(9 * b + j, 9 * a + i, v - w);
            }
        }
    };
    for (int c = 0; c < chains; ++c) {
        for (int k = 0; k + 1 < nodes; ++k) {
            block(c * nodes + k, c * nodes + k + 1, 0.1, 0.0);
        }
    }
    if (full_nodes) {
        for (int k = 0; k < chains * nodes; ++k) {
            block(k, k, 0.05, 0.01);
        }
    }
    for (int k = 0; k < chains * nodes / 4; ++k) {
        const int a = static_cast<int>(gen() % static_cast<unsigned>(chains * nodes));
        const int b = static_cast<int>(gen() % static_cast<unsigned>(chains * nodes));
        if (a != b) {
            block(a, b, 0.05, 0.05 * skew);
        }
    }
    for (int i = 0; i < n; ++i) {
        t.emplace_back(i, i, 4.0 + u(gen));
    }
    for (int k = 0; k < negative; ++k) {
        const int i = static_cast<int>(gen() % static_cast<unsigned>(n));
        t.emplace_back(i, i, -8.0);
    }
    SparseMatrix a(n, n);
    a.setFromTriplets(t.begin(), t.end());
    a.makeCompressed();
    return a;
}

/// a with its first two unknowns cut from the rest and given the block [[a00, a01], [a10, a11]].
SparseMatrix
with_first_block(const SparseMatrix& a, double a00, double a01, double a10, double a11) {
    std::vector<Triplet> t;
    for (Index c = 0; c < a.outerSize(); ++c) {
        for (SparseMatrix::InnerIterator it(a, c); it; ++it) {
            if (it.row() >= 2 && c >= 2) {
                t.emplace_back(static_cast<int>(it.row()), static_cast<int>(c), it.value());
            }
        }
    }
    t.emplace_back(0, 0, a00);
    t.emplace_back(0, 1, a01);
    t.emplace_back(1, 0, a10);
    t.emplace_back(1, 1, a11);
    SparseMatrix out(a.rows(), a.cols());
    out.setFromTriplets(t.begin(), t.end());
    out.makeCompressed();
    return out;
}

Vector random_vector(Index n, unsigned seed) {
    std::mt19937 gen(seed);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    Vector b(n);
    for (Index i = 0; i < n; ++i) {
        b[i] = u(gen);
    }
    return b;
}

} // namespace

TEST_SUITE_BEGIN("solver");

TEST_CASE("SymmetricPatternLu: a nearly symmetric network tangent solved as SparseLU solves it") {
    const SparseMatrix a = network(6, 40, 0.01, 0, 1);
    const Vector b = random_vector(a.rows(), 2);
    solver::SymmetricPatternLu lu(1e-10, 0);
    lu.compute(a);
    REQUIRE(lu.info() == Eigen::Success);
    CHECK(lu.perturbed_pivots() == 0);
    const Vector x = lu.solve(b);
    CHECK((a * x - b).norm() <= 1e-12 * b.norm());
    solver::Lu reference;
    reference.compute(a);
    REQUIRE(reference.info() == Eigen::Success);
    const Vector xr = reference.solve(b);
    CHECK((x - xr).norm() <= 1e-11 * xr.norm());
    // Same pattern, new values: the analysis is reused.
    SparseMatrix a2 = a;
    for (Index k = 0; k < a2.nonZeros(); ++k) {
        a2.valuePtr()[k] *= 1.0 + 0.1 * std::sin(static_cast<double>(k));
    }
    lu.factorize(a2);
    REQUIRE(lu.info() == Eigen::Success);
    const Vector x2 = lu.solve(b);
    CHECK((a2 * x2 - b).norm() <= 1e-12 * b.norm());
    CHECK(lu.perturbed_pivots() == 0);
}

TEST_CASE("SymmetricPatternLu: independent subtrees and the halves of wide separators on the "
          "threads, the same factors on one thread and on two") {
    // Indefinite, for perturbed pivots too.
    const SparseMatrix a = network(12, 60, 0.01, 3, 7, true);
    const Vector b = random_vector(a.rows(), 8);
    solver::SymmetricPatternLu one(1e-3, 0);
    solver::SymmetricPatternLu two(1e-3, 0);
    Vector x1;
    Vector x2;
    {
        const parallel::ScopedThreads threads(1);
        one.compute(a);
        REQUIRE(one.info() == Eigen::Success);
        x1 = one.solve(b);
    }
    {
        const parallel::ScopedThreads threads(2);
        two.compute(a);
        REQUIRE(two.info() == Eigen::Success);
        x2 = two.solve(b);
    }
    MESSAGE(
        one.supernodes(), " supernodes, ", one.subtrees(), " subtrees, separators ",
        one.separator_share(), " of the work (", one.halved_separators(), " in two halves), ",
        one.perturbed_pivots(), " perturbed pivots");
    CHECK(one.subtrees() >= 4);
    CHECK(one.halved_separators() >= 1);
    CHECK(one.separator_share() < 1.0);
    CHECK(one.perturbed_pivots() == two.perturbed_pivots());
    CHECK(x1 == x2); // bit for bit
    // The factors are those of A: with exact pivots, the solve is A's to round-off.
    solver::SymmetricPatternLu exact(1e-10, 0);
    const SparseMatrix spd = network(12, 60, 0.01, 0, 7, true);
    {
        const parallel::ScopedThreads threads(2);
        exact.compute(spd);
    }
    REQUIRE(exact.info() == Eigen::Success);
    CHECK(exact.perturbed_pivots() == 0);
    CHECK((spd * exact.solve(b) - b).norm() <= 1e-12 * b.norm());
}

TEST_CASE("SymmetricPatternLu: fewer factor entries than SparseLU on a chain network") {
    // L and U share the pattern of the Cholesky factor of the symmetric pattern.
    const SparseMatrix a = network(8, 60, 0.01, 0, 3);
    solver::SymmetricPatternLu lu;
    lu.compute(a);
    REQUIRE(lu.info() == Eigen::Success);
    Eigen::SimplicialLDLT<SparseMatrix, Eigen::Lower, Eigen::AMDOrdering<int>> ldlt;
    const SparseMatrix sym = SparseMatrix(0.5 * (a + SparseMatrix(a.transpose())));
    ldlt.compute(sym);
    REQUIRE(ldlt.info() == Eigen::Success);
    // Eigen's L of LDL^T holds the entries below the diagonal, as ours.
    const Index l_entries = ldlt.matrixL().nestedExpression().nonZeros();
    CHECK(lu.nonZeros() == 2 * l_entries + a.rows());
    solver::Lu pivoting;
    pivoting.setPivotThreshold(0.01);
    pivoting.compute(a);
    REQUIRE(pivoting.info() == Eigen::Success);
    CHECK(lu.nonZeros() < pivoting.nnzL() + pivoting.nnzU());
}

TEST_CASE("SymmetricPatternLu: an indefinite symmetric part, an unsymmetric pattern") {
    // Negative diagonal entries: pivots of both signs, no row exchange needed.
    const SparseMatrix a = network(4, 30, 0.05, 12, 5);
    const Vector b = random_vector(a.rows(), 6);
    solver::SymmetricPatternLu lu;
    lu.compute(a);
    REQUIRE(lu.info() == Eigen::Success);
    CHECK((a * lu.solve(b) - b).norm() <= 1e-11 * b.norm());
    // Entries on one side only (a one-sided coupling): the pattern is that of A + A^T.
    std::vector<Triplet> t;
    for (Index c = 0; c < a.outerSize(); ++c) {
        for (SparseMatrix::InnerIterator it(a, c); it; ++it) {
            if (it.row() >= it.col() || (it.row() + it.col()) % 3 != 0) {
                t.emplace_back(static_cast<int>(it.row()), static_cast<int>(c), it.value());
            }
        }
    }
    SparseMatrix one_sided(a.rows(), a.cols());
    one_sided.setFromTriplets(t.begin(), t.end());
    one_sided.makeCompressed();
    REQUIRE(one_sided.nonZeros() < a.nonZeros());
    solver::SymmetricPatternLu lu2;
    lu2.compute(one_sided);
    REQUIRE(lu2.info() == Eigen::Success);
    CHECK(lu2.perturbed_pivots() == 0);
    CHECK((one_sided * lu2.solve(b) - b).norm() <= 1e-11 * b.norm());
}

TEST_CASE("SymmetricPatternLu: supernodes of node blocks, and small patterns against dense LU") {
    // The 9 unknowns of a node share their pattern: at most one supernode per node.
    const SparseMatrix a = network(6, 40, 0.01, 0, 13, true);
    solver::SymmetricPatternLu lu;
    lu.compute(a);
    REQUIRE(lu.info() == Eigen::Success);
    CHECK(lu.supernodes() >= 1);
    CHECK(lu.supernodes() <= a.rows() / 9);
    const Vector rhs = random_vector(a.rows(), 16);
    CHECK((a * lu.solve(rhs) - rhs).norm() <= 1e-12 * rhs.norm());
    // Patterns that make supernodes of every width: a tridiagonal (an elimination tree of
    // single columns), an arrow (a dense last row and column joining every column to it), and
    // random couplings, each unsymmetric in its values; the oracle is a dense LU with full
    // pivoting, and the factor entries are those of the LDL^T of the symmetric pattern.
    std::mt19937 gen(14);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    const int n = 60;
    for (int kind = 0; kind < 3; ++kind) {
        CAPTURE(kind);
        std::vector<Triplet> t;
        for (int i = 0; i < n; ++i) {
            t.emplace_back(i, i, 6.0 + u(gen));
        }
        auto couple = [&](int i, int j) {
            t.emplace_back(i, j, u(gen));
            t.emplace_back(j, i, u(gen));
        };
        for (int i = 0; i + 1 < n; ++i) {
            if (kind == 0) {
                couple(i, i + 1);
            } else if (kind == 1) {
                couple(i, n - 1);
            } else {
                for (int k = 0; k < 2; ++k) {
                    const int j = static_cast<int>(gen() % static_cast<unsigned>(n));
                    if (j != i) {
                        couple(i, j);
                    }
                }
            }
        }
        SparseMatrix m(n, n);
        m.setFromTriplets(t.begin(), t.end());
        m.makeCompressed();
        const Vector b = random_vector(n, 15);
        solver::SymmetricPatternLu small(1e-10, 0);
        small.compute(m);
        REQUIRE(small.info() == Eigen::Success);
        CHECK(small.perturbed_pivots() == 0);
        const Eigen::MatrixXd dense = Eigen::MatrixXd(m);
        const Vector reference = dense.fullPivLu().solve(b);
        CHECK((small.solve(b) - reference).norm() <= 1e-13 * reference.norm());
        Eigen::SimplicialLDLT<SparseMatrix, Eigen::Lower, Eigen::AMDOrdering<int>> ldlt;
        ldlt.compute(SparseMatrix(0.5 * (m + SparseMatrix(m.transpose()))));
        REQUIRE(ldlt.info() == Eigen::Success);
        CHECK(small.nonZeros() == 2 * ldlt.matrixL().nestedExpression().nonZeros() + n);
        CHECK(small.supernodes() >= 1);
        CHECK(small.supernodes() <= n);
    }
}

TEST_CASE("SymmetricPatternLu: the analysis on the compressed graph of node blocks: groups "
          "split where a block is partial, nodes of fewer unknowns, unsorted rows") {
    const SparseMatrix a = network(6, 40, 0.01, 0, 21, true);
    const Index nodes = a.rows() / 9;
    const Vector b = random_vector(a.rows(), 22);
    auto solved = [](const SparseMatrix& m, const Vector& rhs, solver::SymmetricPatternLu& lu) {
        lu.compute(m);
        REQUIRE(lu.info() == Eigen::Success);
        return (m * lu.solve(rhs) - rhs).norm() / rhs.norm();
    };
    solver::SymmetricPatternLu whole;
    CHECK(solved(a, b, whole) <= 1e-12);
    CHECK(whole.groups() == nodes); // a group per node
    // The same pattern analysed column by column (the scalar graph of A + A^T) fills as much:
    // the factor entries are those of the LDL^T of the symmetric pattern in the order found.
    Eigen::SimplicialLDLT<SparseMatrix, Eigen::Lower, Eigen::AMDOrdering<int>> ldlt;
    ldlt.compute(SparseMatrix(0.5 * (a + SparseMatrix(a.transpose()))));
    REQUIRE(ldlt.info() == Eigen::Success);
    const auto scalar = static_cast<double>(2 * ldlt.matrixL().nestedExpression().nonZeros());
    MESSAGE(
        "factor entries: ", whole.nonZeros(), " on the groups, ",
        scalar + static_cast<double>(a.rows()), " with AMD on the unknowns");
    CHECK(static_cast<double>(whole.nonZeros()) <= 1.05 * (scalar + static_cast<double>(a.rows())));

    // One entry gone from the block of two neighbour nodes p (rows) and q (columns): q's
    // columns split around it (three groups), p's rows are partly in that column (p split into
    // its nine unknowns).
    const int p = 10;
    const int q = 11;
    const int row = 9 * p + 4;
    const int col = 9 * q + 4;
    std::vector<Triplet> t;
    for (Index c = 0; c < a.outerSize(); ++c) {
        for (SparseMatrix::InnerIterator it(a, c); it; ++it) {
            if (it.row() != row || c != col) {
                t.emplace_back(static_cast<int>(it.row()), static_cast<int>(c), it.value());
            }
        }
    }
    SparseMatrix partial(a.rows(), a.cols());
    partial.setFromTriplets(t.begin(), t.end());
    partial.makeCompressed();
    REQUIRE(partial.nonZeros() == a.nonZeros() - 1);
    solver::SymmetricPatternLu split;
    CHECK(solved(partial, b, split) <= 1e-12);
    CHECK(split.groups() == nodes - 2 + 3 + 9);

    // Nodes of six unknowns (the last three of every fifth node removed, as constraints remove
    // unknowns): a group per node still.
    std::vector<int> keep;
    for (int k = 0; k < static_cast<int>(a.rows()); ++k) {
        if ((k / 9) % 5 != 0 || k % 9 < 6) {
            keep.push_back(k);
        }
    }
    std::vector<int> new_index(static_cast<std::size_t>(a.rows()), -1);
    for (std::size_t k = 0; k < keep.size(); ++k) {
        new_index[static_cast<std::size_t>(keep[k])] = static_cast<int>(k);
    }
    t.clear();
    for (Index c = 0; c < a.outerSize(); ++c) {
        for (SparseMatrix::InnerIterator it(a, c); it; ++it) {
            const int r = new_index[static_cast<std::size_t>(it.row())];
            const int k = new_index[static_cast<std::size_t>(c)];
            if (r >= 0 && k >= 0) {
                t.emplace_back(r, k, it.value());
            }
        }
    }
    const auto kept = static_cast<Index>(keep.size());
    SparseMatrix reduced(kept, kept);
    reduced.setFromTriplets(t.begin(), t.end());
    reduced.makeCompressed();
    const Vector br = random_vector(kept, 23);
    solver::SymmetricPatternLu smaller;
    CHECK(solved(reduced, br, smaller) <= 1e-12);
    CHECK(smaller.groups() == nodes);

    // The rows of every column in decreasing order: the same groups and factors, the values
    // found through each entry.
    SparseMatrix reversed = a;
    for (Index c = 0; c < reversed.outerSize(); ++c) {
        const int begin = reversed.outerIndexPtr()[c];
        const int end = reversed.outerIndexPtr()[c + 1];
        std::reverse(reversed.innerIndexPtr() + begin, reversed.innerIndexPtr() + end);
        std::reverse(reversed.valuePtr() + begin, reversed.valuePtr() + end);
    }
    solver::SymmetricPatternLu unsorted;
    unsorted.compute(reversed);
    REQUIRE(unsorted.info() == Eigen::Success);
    CHECK(unsorted.groups() == nodes);
    CHECK(unsorted.nonZeros() == whole.nonZeros());
    CHECK((unsorted.solve(b) - whole.solve(b)).norm() <= 1e-13 * whole.solve(b).norm());
}

TEST_CASE("SymmetricPatternLu: a zero pivot is perturbed and the solve refined to A's") {
    // [[0, 1], [1, 0]] on the first two unknowns, coupled to nothing else: whichever comes
    // first in the ordering is a zero pivot.
    const SparseMatrix a = network(2, 10, 0.01, 0, 7);
    const SparseMatrix swap = with_first_block(a, 0.0, 1.0, 1.0, 0.0);
    const Vector b = random_vector(a.rows(), 8);
    solver::SymmetricPatternLu lu;
    lu.compute(swap);
    REQUIRE(lu.info() == Eigen::Success);
    CHECK(lu.perturbed_pivots() == 1);
    const Vector x = lu.solve(b);
    CHECK(lu.info() == Eigen::Success);
    CHECK((swap * x - b).norm() <= 1e-12 * b.norm());
    // The swap block's own solution: x0 = b1, x1 = b0.
    CHECK(x[0] == doctest::Approx(b[1]).epsilon(1e-12));
    CHECK(x[1] == doctest::Approx(b[0]).epsilon(1e-12));
    lu.analyzePattern(a);
    lu.factorize(a);
    CHECK(lu.perturbed_pivots() == 0);
    CHECK((a * lu.solve(b) - b).norm() <= 1e-11 * b.norm());
}

TEST_CASE("SymmetricPatternLu: singular matrices and changed patterns are reported") {
    // A zero row and column: singular for any solver; Factorization names it.
    SparseMatrix a = network(2, 10, 0.01, 0, 9);
    for (Index c = 0; c < a.outerSize(); ++c) {
        for (SparseMatrix::InnerIterator it(a, c); it; ++it) {
            if (it.row() == 5 || c == 5) {
                it.valueRef() = 0;
            }
        }
    }
    solver::Factorization<solver::SymmetricPatternLu> lin;
    CHECK_THROWS_AS(lin.factorize(a, 1), SingularSystem);
    // [[1, 1], [1, 1]]: a zero pivot, perturbed; refinement cannot reach a right-hand side
    // outside the range, and the solve says so.
    const SparseMatrix rank_deficient = with_first_block(network(2, 10, 0.01, 0, 9), 1, 1, 1, 1);
    solver::Factorization<solver::SymmetricPatternLu> lin2;
    lin2.factorize(rank_deficient, 1);
    CHECK(lin2.solver().perturbed_pivots() == 1);
    Vector b = random_vector(rank_deficient.rows(), 10);
    b[0] = 1.0;
    b[1] = -1.0;
    Vector x;
    CHECK_THROWS_AS(lin2.solve(b, x), SingularSystem);
    // In the range (b0 = b1), the perturbed factorisation solves it.
    b[1] = 1.0;
    lin2.factorize(rank_deficient, 1);
    lin2.solve(b, x);
    CHECK((rank_deficient * x - b).norm() <= 1e-10 * b.norm());
    // factorize() with a pattern it has not analysed.
    solver::SymmetricPatternLu lu;
    lu.analyzePattern(network(2, 10, 0.01, 0, 9));
    lu.factorize(network(2, 11, 0.01, 0, 9));
    CHECK(lu.info() == Eigen::InvalidInput);
    SparseMatrix rect(3, 4);
    lu.compute(rect);
    CHECK(lu.info() == Eigen::InvalidInput);
}

TEST_CASE("SymmetricPatternLu: iterative refinement against A") {
    // [[1e-9, 1], [1, 1e-9]]: kept on its diagonal, the block's second pivot is -1e9 (a growth
    // of 1e9), and the unrefined solve loses about 9 digits; refinement recovers them.
    const SparseMatrix a = with_first_block(network(3, 20, 0.05, 0, 11), 1e-9, 1.0, 1.0, 1e-9);
    const Vector b = random_vector(a.rows(), 12);
    solver::SymmetricPatternLu plain(1e-14, 0);
    plain.compute(a);
    solver::SymmetricPatternLu refined(1e-14, 3, 1e-15);
    refined.compute(a);
    REQUIRE(plain.info() == Eigen::Success);
    REQUIRE(refined.info() == Eigen::Success);
    const double r_plain = (a * plain.solve(b) - b).norm() / b.norm();
    const double r_refined = (a * refined.solve(b) - b).norm() / b.norm();
    CHECK(plain.perturbed_pivots() == 0);
    CHECK(r_plain > 1e-12);
    CHECK(r_refined <= 1e-14);
    CHECK(refined.refinements() >= 1);
    CHECK(plain.refinements() == 0);
}

TEST_CASE("SymmetricPatternLu: refinement stops where a correction no longer halves the "
          "residual") {
    // A well-conditioned network: the plain solve is at round-off, below any tolerance a
    // correction could reach (1e-30 here). Corrections stop at the first that does not halve
    // the residual, instead of running the budget of 10, and the best solution is kept.
    const SparseMatrix a = network(4, 30, 0.05, 0, 13);
    const Vector b = random_vector(a.rows(), 14);
    solver::SymmetricPatternLu plain(1e-14, 0);
    plain.compute(a);
    const double r_plain = (a * plain.solve(b) - b).norm() / b.norm();
    solver::SymmetricPatternLu lu(1e-14, 10, 1e-30);
    lu.compute(a);
    const Vector x = lu.solve(b);
    const double r = (a * x - b).norm() / b.norm();
    MESSAGE("plain ", r_plain, ", refined ", r, " after ", lu.refinements(), " corrections");
    CHECK(r_plain < 1e-13);
    CHECK(r <= r_plain);
    CHECK(lu.refinements() >= 1);
    CHECK(lu.refinements() <= 3);
    // The tolerance is out of reach, but the residual is below its square root (1e-15):
    // the solve is not reported as failed.
    CHECK(lu.info() == Eigen::Success);
}

TEST_SUITE_END();

} // namespace TANGLE_TEST_UNIT
