#include <tangle/search/brute_force.hpp>
#include <tangle/search/bvh.hpp>
#include <tangle/search/cell_grid.hpp>
#include <tangle/search/cell_sweep.hpp>
#include <tangle/search/sweep_and_prune.hpp>
#include <tangle/search/verlet_list.hpp>

#include <doctest/doctest.h>

#include <algorithm>
#include <random>
#include <support/fibre_soup.hpp>
#include <vector>

// The unity build puts several test files in one translation unit: each file's names stay in
// its own namespace.
namespace TANGLE_TEST_UNIT {

using namespace tangle;
using namespace tangle::search;

TEST_SUITE_BEGIN("search");

namespace {

template<class B>
std::vector<CandidatePair> sorted_pairs(
    B& bp,
    std::span<const Piece> pieces,
    const geometry::PeriodicCell& cell,
    const SearchSettings& s) {
    bp.build(pieces, cell, s);
    std::vector<CandidatePair> out;
    bp.find_pairs(out);
    std::sort(out.begin(), out.end());
    return out;
}

template<class B>
void check_same_as_brute_force(
    std::span<const Piece> pieces,
    const geometry::PeriodicCell& cell,
    const SearchSettings& s = {}) {
    BruteForce oracle;
    const auto expected = sorted_pairs(oracle, pieces, cell, s);
    B bp;
    const auto got = sorted_pairs(bp, pieces, cell, s);
    CAPTURE(expected.size());
    CHECK(got.size() == expected.size());
    CHECK(std::adjacent_find(got.begin(), got.end()) == got.end()); // no duplicates
    CHECK(got == expected);
}

Piece piece(
    Vec3<double> lo, Vec3<double> hi, std::int32_t chain = 0, double s0 = 0, double s1 = 0) {
    Piece p;
    p.box = {lo, hi};
    p.chain = chain;
    p.s0 = s0;
    p.s1 = s1;
    return p;
}

} // namespace

TEST_CASE_TEMPLATE(
    "BroadPhase: same sorted pair set as BruteForce on random soups",
    B,
    CellGrid,
    CellSweep,
    SweepAndPrune,
    Bvh) {
    for (double phi : {0.01, 0.02, 0.1, 0.3}) {
        for (bool periodic : {true, false}) {
            CAPTURE(phi);
            CAPTURE(periodic);
            const auto soup = test::make_soup(1500, phi, periodic, 11);
            SearchSettings s;
            s.exclusion_length = 3 * soup.radius;
            check_same_as_brute_force<B>(soup.pieces, soup.cell, s);
            BruteForce bf;
            CHECK(sorted_pairs(bf, soup.pieces, soup.cell, s).size() > 100);
        }
    }
}

TEST_CASE_TEMPLATE("BroadPhase: corner cases", B, CellGrid, CellSweep, SweepAndPrune, Bvh) {
    const geometry::PeriodicCell cell(Vec3<double>(1.0, 2.0, 0.5));
    SUBCASE("empty input") {
        B bp;
        std::vector<Piece> none;
        bp.build(none, cell, {});
        std::vector<CandidatePair> out;
        bp.find_pairs(out);
        CHECK(out.empty());
    }
    SUBCASE("everything in one cell") {
        std::vector<Piece> p;
        for (int i = 0; i < 20; ++i) {
            const double d = 1e-3 * i;
            p.push_back(piece({0.5 + d, 0.5, 0.2}, {0.51 + d, 0.52, 0.21}, i));
        }
        check_same_as_brute_force<B>(p, cell);
    }
    SUBCASE("pieces longer than a cell, and than the whole box") {
        std::vector<Piece> p;
        p.push_back(piece({-0.3, 0.1, 0.1}, {0.9, 0.15, 0.12}, 0)); // almost the box length
        p.push_back(piece({0.2, 0.12, 0.05}, {0.25, 0.3, 0.3}, 1));
        p.push_back(piece({0.1, -1.5, 0.1}, {0.12, 2.9, 0.11}, 2)); // longer than the box in y
        p.push_back(piece({0.11, 0.5, 0.09}, {0.2, 0.6, 0.2}, 3));
        const auto soup = test::make_soup(200, 0.1, true, 5);
        // Scale a soup into this cell to mix small pieces in.
        for (auto q : soup.pieces) {
            const double k = 1.0 / soup.cell.lengths().x();
            q.box.lo = q.box.lo.cwiseProduct(Vec3<double>(k, 2 * k, 0.5 * k));
            q.box.hi = q.box.hi.cwiseProduct(Vec3<double>(k, 2 * k, 0.5 * k));
            q.chain += 10;
            p.push_back(q);
        }
        check_same_as_brute_force<B>(p, cell);
    }
    SUBCASE("pieces crossing several faces and far outside the primary cell") {
        std::vector<Piece> p;
        p.push_back(piece({0.95, 1.95, 0.45}, {1.05, 2.05, 0.55}, 0)); // a corner: 8 images
        p.push_back(piece({-0.02, -0.03, -0.01}, {0.01, 0.02, 0.03}, 1));
        p.push_back(piece({3.97, -4.05, 2.48}, {4.02, -3.98, 2.52}, 2)); // same corner, far away
        p.push_back(piece({0.4, 0.9, 0.2}, {0.6, 1.1, 0.3}, 3));
        check_same_as_brute_force<B>(p, cell);
        BruteForce bf;
        const auto pairs = sorted_pairs(bf, p, cell, {});
        // Pieces 0, 1 and 2 all sit on the corner: three pairs, each under one image.
        CHECK(pairs.size() == 3);
        for (const auto& q : pairs) {
            CHECK(q.b <= 2);
        }
    }
    SUBCASE("neighbours along a chain are excluded, far parts of one chain are not") {
        std::vector<Piece> p;
        p.push_back(piece({0, 0, 0}, {0.1, 0.1, 0.1}, 7, 0.0, 0.1));
        p.push_back(piece({0.05, 0, 0}, {0.15, 0.1, 0.1}, 7, 0.1, 0.2)); // neighbour
        p.push_back(
            piece({0.08, 0.05, 0}, {0.12, 0.12, 0.1}, 7, 5.0, 5.1)); // same chain, far along it
        SearchSettings s;
        s.exclusion_length = 0.05;
        check_same_as_brute_force<B>(p, cell, s);
        BruteForce bf;
        const auto pairs = sorted_pairs(bf, p, cell, s);
        CHECK(pairs.size() == 2);
        CHECK(std::find(pairs.begin(), pairs.end(), CandidatePair{0, 1, {0, 0, 0}}) == pairs.end());
    }
}

TEST_CASE_TEMPLATE(
    "BroadPhase: few columns, wide boxes, touching boxes, shifted origin", B, CellGrid, CellSweep) {
    // Soups scaled into small, anisotropic cells (one or two columns per axis), a cell whose
    // origin is not zero, boxes that touch exactly (decided by the exact test), and boxes far
    // wider than the others (kept out of the columns).
    for (const Vec3<double>& side :
         {Vec3<double>(0.2, 0.05, 0.3), Vec3<double>(0.1, 0.12, 0.07), Vec3<double>(3, 0.1, 1)}) {
        CAPTURE(side.transpose());
        for (const std::array<bool, 3> periodic :
             {std::array{true, true, true}, std::array{false, true, false},
              std::array{true, false, true}}) {
            CAPTURE(periodic[0]);
            CAPTURE(periodic[1]);
            const Vec3<double> origin(-0.3, 1.7, 0.01);
            std::vector<Piece> p = test::small_cell_pieces(side, origin);
            // Wide boxes.
            p.push_back(
                piece(origin, origin + side.cwiseProduct(Vec3<double>(0.3, 0.9, 0.2)), 2000));
            p.push_back(piece(origin - side, origin + 0.5 * side, 2001));
            const geometry::PeriodicCell cell(side, periodic, origin);
            SearchSettings s;
            s.exclusion_length = 0.01;
            check_same_as_brute_force<B>(p, cell, s);
        }
    }
}

TEST_CASE("BroadPhase: bad input is a clear error") {
    CHECK_THROWS_WITH_AS(
        geometry::PeriodicCell(Vec3<double>(1.0, 0.0, 1.0)), doctest::Contains("axis 1 = 0"),
        InvalidArgument);
    CHECK_THROWS_WITH_AS(
        geometry::PeriodicCell(Vec3<double>(1.0, 1.0, -2.0)), doctest::Contains("expected > 0"),
        InvalidArgument);
    std::vector<Piece> p{piece({0, 0, 0}, {-1, 1, 1})};
    CellGrid grid;
    CHECK_THROWS_WITH_AS(
        grid.build(p, geometry::PeriodicCell(Vec3<double>::Ones()), {}),
        doctest::Contains("box of piece 0"), InvalidArgument);
    CellSweep sweep;
    CHECK_THROWS_WITH_AS(
        sweep.build(p, geometry::PeriodicCell(Vec3<double>::Ones()), {}),
        doctest::Contains("box of piece 0"), InvalidArgument);
    p[0].box.hi = Vec3<double>(1, std::nan(""), 1);
    BruteForce bf;
    CHECK_THROWS_AS(bf.build(p, geometry::PeriodicCell(Vec3<double>::Ones()), {}), InvalidArgument);
}

TEST_SUITE_END();

TEST_SUITE_BEGIN("search");

TEST_CASE("VerletList: reuses its pairs while pieces move less than half the margin") {
    auto soup = test::make_soup(2000, 0.1, true, 3);
    const double margin = 0.5 * soup.radius;
    SearchSettings s;
    s.exclusion_length = 3 * soup.radius;
    VerletList<CellGrid> verlet(margin);
    CHECK(verlet.update(soup.pieces, soup.cell, s));
    std::mt19937_64 g(9);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    int rebuilt = 0;
    for (int step = 0; step < 40; ++step) {
        // Random motion of each piece by up to margin / 8 per step.
        for (auto& p : soup.pieces) {
            const Vec3<double> d = Vec3<double>(u(g), u(g), u(g)) * (margin / 8);
            p.box.lo += d;
            p.box.hi += d;
        }
        rebuilt += verlet.update(soup.pieces, soup.cell, s) ? 1 : 0;
        // Every actual pair is in the list.
        BruteForce bf;
        bf.build(soup.pieces, soup.cell, s);
        std::vector<CandidatePair> actual;
        bf.find_pairs(actual);
        std::vector<CandidatePair> listed = verlet.pairs();
        std::sort(listed.begin(), listed.end());
        std::size_t missing = 0;
        for (const auto& p : actual) {
            missing += std::binary_search(listed.begin(), listed.end(), p) ? 0 : 1;
        }
        CHECK(missing == 0);
        CHECK(listed.size() >= actual.size());
    }
    // Moves of margin/8 per step (a box corner moves at most margin/8 per step): the list
    // survives at least 4 steps between rebuilds.
    CHECK(rebuilt >= 1);
    CHECK(rebuilt <= 10);
    CHECK(verlet.rebuilds() == static_cast<std::size_t>(rebuilt) + 1);
}

TEST_SUITE_END();

} // namespace TANGLE_TEST_UNIT
