// MUMPS as a LinearSolver model (solver/mumps.hpp), when the build found it: network tangents
// solved as SymmetricPatternLu solves them, new values on the analysed pattern, a singular
// matrix reported, the analysis reused through Factorization, and the small sample's
// compression on the same curve.
#ifdef TANGLE_HAVE_MUMPS

#include <tangle/experiment/compression.hpp>
#include <tangle/solver/linear_solvers.hpp>
#include <tangle/solver/mumps.hpp>
#include <tangle/solver/symmetric_pattern_lu.hpp>

#include <doctest/doctest.h>

#include <cmath>
#include <random>
#include <support/chain_network.hpp>
#include <vector>

namespace TANGLE_TEST_UNIT {

using namespace tangle;

namespace {

solver::SparseMatrix chains(int count, int nodes, int negative, unsigned seed) {
    return test::chain_network({count, nodes, 3, false, negative}, seed);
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

TEST_CASE("MUMPS: network tangents solved as SymmetricPatternLu solves them, new values on the "
          "analysed pattern") {
    const solver::SparseMatrix a = chains(8, 40, 10, 31);
    const Vector b = random_vector(a.rows(), 32);
    solver::Mumps mumps;
    mumps.compute(a);
    INFO(mumps.message());
    REQUIRE(mumps.info() == Eigen::Success);
    const Vector x = mumps.solve(b);
    REQUIRE(mumps.info() == Eigen::Success);
    CHECK((a * x - b).norm() <= 1e-12 * b.norm());
    solver::SymmetricPatternLu lu;
    lu.compute(a);
    REQUIRE(lu.info() == Eigen::Success);
    CHECK((x - lu.solve(b)).norm() <= 1e-10 * x.norm());
    CHECK(mumps.factor_entries() > static_cast<double>(a.nonZeros()) / 2);
    // Twice the matrix on the same pattern: half the solution, without a new analysis.
    const solver::SparseMatrix twice = 2.0 * a;
    mumps.factorize(twice);
    REQUIRE(mumps.info() == Eigen::Success);
    CHECK((2.0 * mumps.solve(b) - x).norm() <= 1e-12 * x.norm());
    // Another pattern without a new analysis is refused, not factorised.
    const solver::SparseMatrix other = chains(8, 40, 0, 33);
    mumps.factorize(other);
    CHECK(mumps.info() == Eigen::InvalidInput);
}

TEST_CASE("MUMPS: a singular matrix is reported with MUMPS's error") {
    solver::SparseMatrix a = chains(2, 10, 0, 34);
    // A zero column and row: structurally present, numerically singular.
    for (Index c = 0; c < a.outerSize(); ++c) {
        for (solver::SparseMatrix::InnerIterator it(a, c); it; ++it) {
            if (it.row() == 5 || c == 5) {
                it.valueRef() = 0.0;
            }
        }
    }
    solver::Mumps mumps;
    mumps.compute(a);
    CHECK(mumps.info() != Eigen::Success);
    CHECK(mumps.message().find("INFOG(1) = -10") != std::string::npos);
    solver::Factorization<solver::Mumps> f;
    CHECK_THROWS_AS(f.factorize(a, 1), SingularSystem);
}

TEST_CASE("MUMPS: the small sample's compression on SymmetricPatternLu's curve") {
    experiment::CompressionSettings s;
    s.sample.box = Vec3<double>::Constant(0.5);
    s.sample.seed = 2;
    s.element_length = 0.05;
    s.compression = 0.3;
    s.initial_step = 0.01;
    s.max_step = 0.02;
    s.output_every = 0;
    s.checkpoint_every = 0;
    s.output = std::filesystem::path{};
    const auto a = experiment::run_compression(s);
    const auto b = experiment::run_compression<beam::QuadraticBeam, solver::Mumps>(s);
    INFO(b.message);
    REQUIRE(a.completed);
    REQUIRE(b.completed);
    REQUIRE(a.rows.size() == b.rows.size());
    double worst = 0;
    for (std::size_t i = 0; i < a.rows.size(); ++i) {
        CHECK(a.rows[i].active_elements == b.rows[i].active_elements);
        worst = std::max(worst, std::abs(a.rows[i].load - b.rows[i].load));
    }
    MESSAGE("largest load difference ", worst, " (final load ", a.rows.back().load, ")");
    CHECK(worst <= 1e-8 * std::abs(a.rows.back().load));
    CHECK(b.linear.analyses < b.linear.factorizations); // the analysis reused
}

TEST_SUITE_END();

} // namespace TANGLE_TEST_UNIT

#endif // TANGLE_HAVE_MUMPS
