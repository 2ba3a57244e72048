#include <tangle/assembly/dof_map.hpp>
#include <tangle/assembly/sparse_system.hpp>

#include <doctest/doctest.h>

#include <array>
#include <numeric>
#include <random>
#include <utility>
#include <vector>

// The unity build puts several test files in one translation unit: each file's names stay in
// its own namespace.
namespace TANGLE_TEST_UNIT {

using namespace tangle;
using assembly::DofMap;

TEST_SUITE_BEGIN("assembly");

namespace {

/// A block of 1 to max_size DOFs drawn uniformly among n, repeats allowed.
std::vector<Index> random_dofs(std::mt19937& rng, int n, int max_size) {
    std::uniform_int_distribution<int> dof(0, n - 1);
    std::uniform_int_distribution<int> size(1, max_size);
    std::vector<Index> d(static_cast<std::size_t>(size(rng)));
    for (auto& i : d) {
        i = dof(rng);
    }
    return d;
}

/// A block's force and stiffness with entries uniform in [-1, 1].
std::pair<Eigen::VectorXd, Eigen::MatrixXd> random_block(std::mt19937& rng, Index k) {
    std::uniform_real_distribution<double> value(-1, 1);
    Eigen::MatrixXd ke(k, k);
    Eigen::VectorXd fe(k);
    for (Index j = 0; j < k; ++j) {
        fe[j] = value(rng);
        for (Index i = 0; i < k; ++i) {
            ke(i, j) = value(rng);
        }
    }
    return {fe, ke};
}

} // namespace

TEST_CASE("DofMap: fixed, tied and chained DOFs expand and reduce consistently") {
    DofMap m(6);
    m.fix(0, 1.0, 2.0);        // q0 = 1 + 2 lambda
    m.tie(1, 2, 0.5);          // q1 = q2 + 0.5
    m.tie(3, 1, 0.25, 1.0);    // q3 = q1 + 0.25 + lambda = q2 + 0.75 + lambda
    m.tie(4, 0, -1.0);         // q4 = q0 - 1: fixed through its root
    CHECK(m.free_size() == 2); // q2 and q5
    CHECK(m.reduced(1) == m.reduced(2));
    CHECK(m.reduced(3) == m.reduced(2));
    CHECK(m.reduced(0) == -1);
    CHECK(m.reduced(4) == -1);
    Vector red(2);
    red << 10.0, 20.0;
    Vector full;
    m.expand(red, 0.5, full);
    CHECK(full[0] == doctest::Approx(2.0));
    CHECK(full[1] == doctest::Approx(10.5));
    CHECK(full[2] == doctest::Approx(10.0));
    CHECK(full[3] == doctest::Approx(11.25));
    CHECK(full[4] == doctest::Approx(1.0));
    CHECK(full[5] == doctest::Approx(20.0));
    Vector back;
    m.restrict_to_free(full, back);
    CHECK((back - red).norm() == doctest::Approx(0.0));
    // T^T r: tied entries add into their master's unknown.
    Vector r = Vector::Ones(6);
    Vector rr = Vector::Zero(2);
    m.reduce_add(r, rr);
    CHECK(rr[m.reduced(2)] == doctest::Approx(3.0));
    CHECK(rr[m.reduced(5)] == doctest::Approx(1.0));
}

TEST_CASE("DofMap: bad constraints are rejected with the DOF named") {
    DofMap m(3);
    CHECK_THROWS_WITH_AS(m.fix(3, 0.0), doctest::Contains("DOF index = 3"), InvalidArgument);
    CHECK_THROWS_AS(m.tie(1, 1), InvalidArgument);
    m.tie(0, 1);
    CHECK_THROWS_WITH_AS(m.fix(0, 1.0), doctest::Contains("already tied"), InvalidArgument);
    m.tie(1, 2);
    m.tie(2, 0); // 0 -> 1 -> 2 -> 0
    CHECK_THROWS_WITH_AS(m.finalize(), doctest::Contains("cycle"), InvalidArgument);
    DofMap n(2);
    CHECK_THROWS_AS(n.fix(0, std::nan("")), InvalidArgument);
}

TEST_CASE("SparseSystem: reused pattern assembles the same matrix as dense scatter") {
    DofMap m(5);
    m.fix(4, 0.0);
    m.tie(3, 0);
    assembly::SparseSystem sys;
    sys.reset(m);
    const std::array<Index, 3> b0{0, 1, 2};
    const std::array<Index, 3> b1{2, 3, 4};
    const auto id0 = sys.add_block(b0);
    const auto id1 = sys.add_block(b1);
    sys.finalize_pattern();
    Eigen::Matrix3d k0;
    k0 << 4, 1, 2, 1, 5, 3, 2, 3, 6;
    Eigen::Matrix3d k1;
    k1 << 7, 1, 1, 1, 8, 2, 1, 2, 9;
    const Eigen::Vector3d f0(1, 2, 3);
    const Eigen::Vector3d f1(4, 5, 6);
    for (int pass = 0; pass < 2; ++pass) {
        sys.set_zero(true);
        sys.add(id0, f0, k0);
        sys.add(id1, f1, k1);
        // Dense reference: T^T K T with T mapping full -> reduced (q3 = q0, q4 fixed).
        Eigen::MatrixXd t = Eigen::MatrixXd::Zero(5, 3);
        t(0, 0) = t(1, 1) = t(2, 2) = t(3, 0) = 1;
        Eigen::MatrixXd kf = Eigen::MatrixXd::Zero(5, 5);
        Eigen::VectorXd ff = Eigen::VectorXd::Zero(5);
        for (int i = 0; i < 3; ++i) {
            ff[b0[i]] += f0[i];
            ff[b1[i]] += f1[i];
            for (int j = 0; j < 3; ++j) {
                kf(b0[i], b0[j]) += k0(i, j);
                kf(b1[i], b1[j]) += k1(i, j);
            }
        }
        const Eigen::MatrixXd kr = t.transpose() * kf * t;
        CHECK((Eigen::MatrixXd(sys.matrix()) - kr).norm() == doctest::Approx(0.0));
        CHECK((sys.residual() - t.transpose() * ff).norm() == doctest::Approx(0.0));
    }
    CHECK_THROWS_AS(sys.add_block(std::array<Index, 1>{7}), InvalidArgument);
}

TEST_CASE("SparseSystem: the pattern of random blocks (tied and fixed DOFs, repeated unknowns) "
          "is their structural union plus the diagonal, rebuilt after the blocks change, and "
          "assembles what a dense scatter gives") {
    const int n = 40;
    DofMap m(n);
    for (int i = 0; i < n; i += 7) {
        m.fix(i, 0.0);
    }
    for (const auto& [follower, leader] :
         std::array<std::pair<int, int>, 4>{{{5, 3}, {16, 13}, {27, 25}, {38, 36}}}) {
        m.tie(follower, leader);
    }
    m.finalize();
    const Index nr = m.free_size();
    assembly::SparseSystem sys;
    std::mt19937 rng(7);
    for (int round = 0; round < 3; ++round) {
        // A new set of blocks each round (contact elements change between rounds).
        sys.reset(m);
        std::vector<std::vector<Index>> blocks;
        for (int b = 0; b < 25 + 10 * round; ++b) {
            const std::vector<Index> d = random_dofs(rng, n, 9);
            blocks.push_back(d);
            sys.add_block(d);
        }
        const auto version = sys.pattern_version();
        sys.finalize_pattern();
        CHECK(sys.pattern_version() != version);
        CHECK(sys.pattern_version() != 0);
        Eigen::MatrixXd dense = Eigen::MatrixXd::Zero(nr, nr);
        Eigen::MatrixXi structure = Eigen::MatrixXi::Identity(nr, nr);
        sys.set_zero(true);
        for (std::size_t b = 0; b < blocks.size(); ++b) {
            const auto& d = blocks[b];
            const auto k = static_cast<Index>(d.size());
            const auto [fe, ke] = random_block(rng, k);
            sys.add(static_cast<assembly::BlockId>(b), fe, ke);
            for (Index j = 0; j < k; ++j) {
                const Index rj = m.reduced(d[static_cast<std::size_t>(j)]);
                for (Index i = 0; i < k; ++i) {
                    const Index ri = m.reduced(d[static_cast<std::size_t>(i)]);
                    if (ri >= 0 && rj >= 0) {
                        dense(ri, rj) += ke(i, j);
                        structure(ri, rj) = 1;
                    }
                }
            }
        }
        CHECK(sys.matrix().isCompressed());
        CHECK(sys.nonzeros() == structure.sum());
        for (Index j = 0; j < nr; ++j) {
            for (typename assembly::SparseSystem::Matrix::InnerIterator it(sys.matrix(), j); it;
                 ++it) {
                CHECK(structure(it.row(), j) == 1);
            }
        }
        CHECK((Eigen::MatrixXd(sys.matrix()) - dense).cwiseAbs().maxCoeff() <= 1e-14);
    }
}

TEST_CASE("SparseSystem: kept blocks and later ones that change give the pattern, slots and "
          "matrix of a build from scratch") {
    // Kept blocks (a fibre's elements: chains of overlapping blocks) and rounds of later
    // random blocks (contact elements), some rounds with none, against a system that registers
    // the same blocks after a reset(): the same compressed pattern and, added in the same
    // order, the same values to the last bit.
    const int n = 60;
    DofMap m(n);
    for (int i = 0; i < n; i += 11) {
        m.fix(i, 0.0);
    }
    m.tie(20, 17);
    m.finalize();
    std::vector<std::vector<Index>> kept;
    for (int first = 0; first + 6 <= n; first += 4) {
        std::vector<Index> d(6);
        std::iota(d.begin(), d.end(), Index{first});
        kept.push_back(d);
    }
    assembly::SparseSystem sys;
    sys.reset(m);
    for (const auto& d : kept) {
        sys.add_block(d);
    }
    sys.keep_blocks();
    CHECK(sys.kept_blocks() == static_cast<Index>(kept.size()));
    std::mt19937 rng(11);
    for (int round = 0; round < 5; ++round) {
        sys.drop_unkept_blocks(m);
        CHECK(sys.blocks() == static_cast<Index>(kept.size()));
        assembly::SparseSystem fresh;
        fresh.reset(m);
        for (const auto& d : kept) {
            fresh.add_block(d);
        }
        std::vector<std::vector<Index>> later;
        for (int b = 0; b < (round == 2 ? 0 : 4 + 6 * round); ++b) {
            const std::vector<Index> d = random_dofs(rng, n, 8);
            later.push_back(d);
            CHECK(sys.add_block(d) == fresh.add_block(d));
        }
        sys.finalize_pattern();
        fresh.finalize_pattern();
        const auto& a = sys.matrix();
        const auto& b = fresh.matrix();
        REQUIRE(a.nonZeros() == b.nonZeros());
        CHECK(std::equal(
            a.outerIndexPtr(), a.outerIndexPtr() + a.outerSize() + 1, b.outerIndexPtr()));
        CHECK(std::equal(a.innerIndexPtr(), a.innerIndexPtr() + a.nonZeros(), b.innerIndexPtr()));
        sys.set_zero(true);
        fresh.set_zero(true);
        Index id = 0;
        for (const auto* set : {&kept, &later}) {
            for (const auto& d : *set) {
                const auto [fe, ke] = random_block(rng, static_cast<Index>(d.size()));
                sys.add(id, fe, ke);
                fresh.add(id, fe, ke);
                ++id;
            }
        }
        CHECK(std::equal(a.valuePtr(), a.valuePtr() + a.nonZeros(), b.valuePtr()));
        CHECK(sys.residual() == fresh.residual());
    }
    // Another DOF map than reset()'s is refused; reset() forgets the kept blocks.
    DofMap other(n + 1);
    other.finalize();
    CHECK_THROWS_AS(sys.drop_unkept_blocks(other), InvalidArgument);
    sys.reset(m);
    CHECK(sys.kept_blocks() == 0);
}

TEST_SUITE_END();

} // namespace TANGLE_TEST_UNIT
