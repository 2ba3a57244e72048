// ElasticFibres' travel measure of the section outlines (solver::NewtonOptions::travel): a
// translation counts by its largest component, a turn of the sections by how far it moves
// their outlines, tied DOFs once, prescribed DOFs not at all. Its assembly on threads (runs of
// elements by colour) and SparseSystem::add_blocks() against the blocks added one by one.
#include <tangle/assembly/dof_map.hpp>
#include <tangle/assembly/elastic_fibres.hpp>
#include <tangle/beam/fibre.hpp>
#include <tangle/core/parallel.hpp>
#include <tangle/solver/newton.hpp>

#include <doctest/doctest.h>

#include <array>
#include <cmath>
#include <memory>
#include <random>
#include <tuple>
#include <vector>

// The unity build puts several test files in one translation unit: each file's names stay in
// its own namespace.
namespace TANGLE_TEST_UNIT {

using namespace tangle;

TEST_SUITE_BEGIN("assembly");

TEST_CASE("ElasticFibres::surface_travel: centre-line motions at weight 1, section vectors at "
          "the fibre radius, tied DOFs once, prescribed ones left out") {
    using Element = beam::QuadraticBeam;
    const beam::TwoLawKirchhoff<double> mat(1.0, 0.3);
    const double ra = 0.02;
    const double rb = 0.05;
    std::vector<beam::Fibre<Element>> list;
    list.push_back(beam::make_straight_fibre<Element>(
        Vec3<double>::Zero(), Vec3<double>(1, 0, 0), 2, ra, mat, Vec3<double>::UnitY()));
    list.push_back(beam::make_straight_fibre<Element>(
        Vec3<double>(0, 1, 0), Vec3<double>(1, 1, 0), 2, rb, mat, Vec3<double>::UnitY()));
    assembly::ElasticFibres<Element> fibres(std::move(list));
    const Vector ref = fibres.reference();
    assembly::DofMap dofs(fibres.dofs());
    // Fibre 0's first node held; the g1_x of fibre 1's last node tied to fibre 0's last node.
    for (int c = 0; c < 9; ++c) {
        dofs.fix(fibres.dof(0, 0, c), ref[fibres.dof(0, 0, c)]);
    }
    const int last = fibres.fibre(1).nodes() - 1;
    dofs.tie(fibres.dof(1, last, 3), fibres.dof(0, last, 3), 0.0);
    dofs.finalize();
    const auto w = fibres.surface_travel(dofs);
    const solver::MaxAbsOver travel{w.indices, w.weights};
    REQUIRE(w.indices.size() == w.weights.size());
    // Every free or tied DOF once: 9 per node, less the 9 held, less the tied one.
    const auto nodes = static_cast<std::size_t>(fibres.nodes());
    CHECK(w.indices.size() == 9 * nodes - 9 - 1);
    CHECK(static_cast<Index>(w.indices.size()) == dofs.free_size());

    // A rigid translation of fibre 1 by (0, 0, 0.003): travel 0.003.
    Vector dq = Vector::Zero(dofs.free_size());
    for (int n = 0; n < fibres.fibre(1).nodes(); ++n) {
        dq[dofs.reduced(fibres.dof(1, n, 2))] = 0.003;
    }
    CHECK(travel(dq) == doctest::Approx(0.003));
    // Fibre 1's sections turned by 0.1 rad about its axis: g1 = y moves by about 0.1 along z,
    // the outline by rb times that.
    dq.setZero();
    for (int n = 0; n < fibres.fibre(1).nodes(); ++n) {
        dq[dofs.reduced(fibres.dof(1, n, 5))] = std::sin(0.1);
        dq[dofs.reduced(fibres.dof(1, n, 7))] = -std::sin(0.1);
    }
    CHECK(travel(dq) == doctest::Approx(rb * std::sin(0.1)));
    // The tied DOF counts once, at the larger radius of the two nodes it carries.
    dq.setZero();
    dq[dofs.reduced(fibres.dof(0, last, 3))] = 0.2;
    CHECK(travel(dq) == doctest::Approx(rb * 0.2));
    // The positions alone (reduced_position_dofs) do not see a turn.
    const solver::MaxAbsOver positions{fibres.reduced_position_dofs(dofs), {}};
    CHECK(positions(dq) == 0.0);
}

namespace {

using Element = beam::QuadraticBeam;

/// Fibres of 3 to 41 elements along wavy lines, one straight across the others' ends.
std::vector<beam::Fibre<Element>> wavy_fibres() {
    const beam::TwoLawKirchhoff<double> mat(1.0, 0.3);
    std::vector<beam::Fibre<Element>> list;
    for (const int elements : {41, 3, 17, 33}) {
        std::vector<Vec3<double>> points;
        const double shift = static_cast<double>(list.size());
        for (int k = 0; k <= 2 * elements; ++k) {
            const double t = static_cast<double>(k) / (2 * elements);
            points.emplace_back(t, 0.1 * std::sin(7 * t + shift), 0.05 * std::cos(5 * t) + shift);
        }
        list.push_back(beam::make_fibre_from_nodes<Element>(points, 0.01, mat));
    }
    return list;
}

/// A configuration near the reference, perturbed at random (the same for every call).
Vector perturbed(const assembly::ElasticFibres<Element>& fibres) {
    Vector q = fibres.reference();
    std::mt19937 gen(7);
    std::uniform_real_distribution<double> u(-1e-3, 1e-3);
    for (Index i = 0; i < q.size(); ++i) {
        q[i] += u(gen);
    }
    return q;
}

/// Fibre 0's first node held; fibre 1's last node tied to fibre 2's first, and fibre 3's last
/// to the same node (three elements then share those unknowns).
assembly::DofMap constraints(const assembly::ElasticFibres<Element>& fibres, const Vector& q) {
    assembly::DofMap dofs(fibres.dofs());
    for (int c = 0; c < 9; ++c) {
        dofs.fix(fibres.dof(0, 0, c), q[fibres.dof(0, 0, c)]);
    }
    const int last1 = fibres.fibre(1).nodes() - 1;
    const int last3 = fibres.fibre(3).nodes() - 1;
    for (int c = 0; c < 9; ++c) {
        dofs.tie(fibres.dof(1, last1, c), fibres.dof(2, 0, c));
        dofs.tie(fibres.dof(3, last3, c), fibres.dof(2, 0, c));
    }
    dofs.finalize();
    return dofs;
}

} // namespace

TEST_CASE("ElasticFibres: the assembly on threads, by runs of elements, is the same bit for bit "
          "on one thread and on two, and that of the elements added one by one") {
    assembly::ElasticFibres<Element> fibres(wavy_fibres());
    const Vector q = perturbed(fibres);
    const assembly::DofMap dofs = constraints(fibres, q);
    auto assemble = [&](int threads, bool matrix) {
        const parallel::ScopedThreads scope(threads);
        assembly::SparseSystem sys;
        sys.reset(dofs);
        sys.collect_full_residual(true);
        fibres.declare(sys);
        sys.finalize_pattern();
        sys.set_zero(matrix);
        fibres.add_to(q, 0.0, sys);
        return std::tuple(
            matrix ? Eigen::MatrixXd(sys.matrix()) : Eigen::MatrixXd(), Vector(sys.residual()),
            Vector(sys.full_residual()));
    };
    // The elements one by one, in their order.
    assembly::SparseSystem ref;
    ref.reset(dofs);
    ref.collect_full_residual(true);
    std::vector<assembly::BlockId> blocks;
    std::array<Index, Element::dofs> d{};
    for (std::size_t f = 0; f < fibres.fibres(); ++f) {
        for (int e = 0; e < fibres.fibre(f).elements(); ++e) {
            for (int i = 0; i < Element::dofs; ++i) {
                d[static_cast<std::size_t>(i)] = fibres.dof(f, 2 * e, 0) + i;
            }
            blocks.push_back(ref.add_block(d));
        }
    }
    ref.finalize_pattern();
    ref.set_zero(true);
    std::size_t b = 0;
    for (std::size_t f = 0; f < fibres.fibres(); ++f) {
        for (int e = 0; e < fibres.fibre(f).elements(); ++e, ++b) {
            Element::NodalVector fe;
            Element::NodalMatrix ke;
            fibres.fibre(f).element(e).tangent(fibres.element_vector(q, f, e), fe, ke);
            ref.add(blocks[b], fe, ke);
        }
    }
    const Eigen::MatrixXd k_ref(ref.matrix());
    const auto [k1, r1, full1] = assemble(1, true);
    const auto [k2, r2, full2] = assemble(2, true);
    // The same bits on one thread and on two.
    CHECK((k1.array() == k2.array()).all());
    CHECK((r1.array() == r2.array()).all());
    CHECK((full1.array() == full2.array()).all());
    // The elements' sums: bit for bit where two elements share an entry; the three that share
    // the tied node may sum in another order, to round-off.
    REQUIRE(k1.rows() == k_ref.rows());
    CHECK((k1 - k_ref).norm() <= 1e-14 * k_ref.norm());
    CHECK((r1 - ref.residual()).norm() <= 1e-14 * ref.residual().norm());
    CHECK((full1 - ref.full_residual()).norm() <= 1e-14 * ref.full_residual().norm());
    std::vector<char> tied(static_cast<std::size_t>(dofs.free_size()), 0);
    for (int c = 0; c < 9; ++c) {
        tied[static_cast<std::size_t>(dofs.reduced(fibres.dof(2, 0, c)))] = 1;
    }
    Index differing = 0;
    Index elsewhere = 0;
    for (Index j = 0; j < k1.cols(); ++j) {
        for (Index i = 0; i < k1.rows(); ++i) {
            if (k1(i, j) != k_ref(i, j)) {
                ++differing;
                elsewhere +=
                    tied[static_cast<std::size_t>(i)] != 0 && tied[static_cast<std::size_t>(j)] != 0
                        ? 0
                        : 1;
            }
        }
    }
    CAPTURE(differing);
    CHECK(elsewhere == 0);
    // The residual alone, on two threads: the same bits as with the matrix.
    const auto [none, r_only, full_only] = assemble(2, false);
    CHECK((r_only.array() == r1.array()).all());
    CHECK((full_only.array() == full1.array()).all());
}

TEST_CASE("SparseSystem::add_blocks: the matrix, residual and reactions of blocks added one by "
          "one, bit for bit, on one thread and on two") {
    // Random blocks over 60 DOFs, some held (their reactions tracked), some tied.
    assembly::DofMap dofs(60);
    for (const Index i : {3, 17, 41}) {
        dofs.fix(i, 0.0);
    }
    dofs.tie(20, 5);
    dofs.tie(33, 5);
    dofs.finalize();
    std::mt19937 gen(3);
    std::uniform_int_distribution<Index> pick(0, 59);
    std::uniform_real_distribution<double> value(-1, 1);
    using Block = Eigen::Matrix<double, 6, 6>;
    using Forces = Eigen::Matrix<double, 6, 1>;
    std::vector<std::array<Index, 6>> dof_sets(200);
    std::vector<Block> k(dof_sets.size());
    std::vector<Forces> f(dof_sets.size());
    for (std::size_t b = 0; b < dof_sets.size(); ++b) {
        for (auto& i : dof_sets[b]) {
            i = pick(gen);
        }
        k[b] = Block::NullaryExpr([&](Index, Index) { return value(gen); });
        f[b] = Forces::NullaryExpr([&](Index) { return value(gen); });
    }
    const std::array<Index, 3> held{3, 17, 41};
    auto system = [&](std::vector<assembly::BlockId>& ids) {
        auto sys = std::make_unique<assembly::SparseSystem>();
        sys->reset(dofs);
        sys->track_reactions(held);
        for (const auto& d : dof_sets) {
            ids.push_back(sys->add_block(d));
        }
        sys->finalize_pattern();
        sys->set_zero(true);
        return sys;
    };
    std::vector<assembly::BlockId> ids;
    auto ref = system(ids);
    for (std::size_t b = 0; b < dof_sets.size(); ++b) {
        if (b % 7 != 3) { // every seventh block left out
            ref->add(ids[b], f[b], k[b]);
        }
    }
    using Terms = assembly::SparseSystem::BlockTerms<Forces, Block>;
    for (const int threads : {1, 2}) {
        CAPTURE(threads);
        const parallel::ScopedThreads scope(threads);
        std::vector<assembly::BlockId> own;
        auto sys = system(own);
        sys->add_blocks(static_cast<Index>(dof_sets.size()), [&](Index b) {
            const auto ub = static_cast<std::size_t>(b);
            return ub % 7 != 3 ? Terms{own[ub], &f[ub], &k[ub]} : Terms{};
        });
        const Eigen::MatrixXd a(sys->matrix());
        const Eigen::MatrixXd e(ref->matrix());
        CHECK((a.array() == e.array()).all());
        CHECK((sys->residual().array() == ref->residual().array()).all());
        CHECK((sys->reactions().array() == ref->reactions().array()).all());
        CHECK(ref->reactions().norm() > 0);
    }
}

TEST_SUITE_END();

} // namespace TANGLE_TEST_UNIT
