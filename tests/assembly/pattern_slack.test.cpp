#include <tangle/assembly/dof_map.hpp>
#include <tangle/assembly/sparse_system.hpp>

#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <random>
#include <set>
#include <sstream>
#include <utility>
#include <vector>

// The unity build puts several test files in one translation unit: each file's names stay in
// its own namespace.
namespace TANGLE_TEST_UNIT {

using namespace tangle;
using assembly::DofMap;
using assembly::SparseSystem;
using Entries = std::set<std::pair<Index, Index>>; // (row, column)

TEST_SUITE_BEGIN("assembly");

namespace {

/// A fibre-like chain of kept blocks over the DOFs of nodes of 3 unknowns, and a DOF map with
/// fixed and tied DOFs.
struct Chain {
    static constexpr int n = 72;
    DofMap map{n};
    std::vector<std::vector<Index>> kept;

    Chain() {
        for (int i = 0; i < n; i += 13) {
            map.fix(i, 0.0);
        }
        map.tie(40, 31);
        map.finalize();
        for (int node = 0; node + 1 < n / 3; ++node) {
            std::vector<Index> d(6);
            std::iota(d.begin(), d.end(), Index{3 * node});
            kept.push_back(d);
        }
    }

    /// A contact-like block: the DOFs of two random pairs of neighbouring nodes.
    std::vector<Index> contact(std::mt19937& rng, int spread) const {
        std::uniform_int_distribution<int> first(0, n / 3 - 2);
        std::uniform_int_distribution<int> offset(1, spread);
        const int a = first(rng);
        const int b = std::min(n / 3 - 2, a + offset(rng));
        std::vector<Index> d;
        for (const int node : {a, a + 1, b, b + 1}) {
            for (int k = 0; k < 3; ++k) {
                d.push_back(3 * node + k);
            }
        }
        return d;
    }

    /// The exact pattern of the kept blocks and @p later, with every diagonal entry.
    Entries exact(const std::vector<std::vector<Index>>& later) const {
        Entries e;
        for (Index i = 0; i < map.free_size(); ++i) {
            e.insert({i, i});
        }
        for (const auto* set : {&kept, &later}) {
            for (const auto& d : *set) {
                for (const Index j : d) {
                    for (const Index i : d) {
                        if (map.reduced(i) >= 0 && map.reduced(j) >= 0) {
                            e.insert({map.reduced(i), map.reduced(j)});
                        }
                    }
                }
            }
        }
        return e;
    }
};

Entries pattern_of(const SparseSystem::Matrix& a) {
    Entries e;
    for (Index j = 0; j < a.outerSize(); ++j) {
        for (SparseSystem::Matrix::InnerIterator it(a, j); it; ++it) {
            e.insert({it.row(), j});
        }
    }
    return e;
}

bool contains(const Entries& big, const Entries& small) {
    return std::includes(big.begin(), big.end(), small.begin(), small.end());
}

/// Registers the kept blocks of @p c in @p sys, after a reset().
void start(SparseSystem& sys, const Chain& c) {
    sys.reset(c.map);
    for (const auto& d : c.kept) {
        sys.add_block(d);
    }
    sys.keep_blocks();
}

} // namespace

TEST_CASE("SparseSystem: with a pattern slack the pattern is kept while a contact set fits in it "
          "and is widened to the union otherwise, by the factorisation's rules, and assembles "
          "what an exact pattern does") {
    // Rounds of contact-like blocks against the rules worked out on sets of entries: keep P
    // (same version) when E is inside it and |P| <= (1 + s)|E|; otherwise E u P when
    // |E u P| <= (1 + s)|E|, else E. Each round's matrix against a system with the exact
    // pattern: equal values at E's entries, bit for bit, and explicit zeros elsewhere.
    const Chain c;
    for (const double slack : {0.0, 0.1, 0.5}) {
        CAPTURE(slack);
        SparseSystem sys;
        sys.set_pattern_slack(slack);
        start(sys, c);
        std::mt19937 rng(5);
        Entries current;
        std::vector<std::vector<Index>> previous;
        int kept = 0;
        int widened = 0;
        int exact = 0;
        for (int round = 0; round < 40; ++round) {
            CAPTURE(round);
            sys.drop_unkept_blocks(c.map);
            SparseSystem fresh;
            start(fresh, c);
            // Sets that repeat the previous one, lose one of its blocks, or are new (none to
            // 11 blocks, some far apart in the numbering).
            std::vector<std::vector<Index>> later = previous;
            if (round % 5 == 2 && !later.empty()) {
                later.pop_back();
            } else if (round % 5 != 4) {
                later.clear();
                const int count = round % 7 == 3 ? 0 : 2 + (round * 5) % 10;
                for (int b = 0; b < count; ++b) {
                    later.push_back(c.contact(rng, round % 3 == 0 ? 20 : 3));
                }
            }
            previous = later;
            for (const auto& d : later) {
                sys.add_block(d);
                fresh.add_block(d);
            }
            const auto version = sys.pattern_version();
            sys.finalize_pattern();
            fresh.finalize_pattern();
            const Entries e = c.exact(later);
            REQUIRE(pattern_of(fresh.matrix()) == e);
            Entries expected;
            const auto ne = static_cast<double>(e.size());
            if (round > 0 && contains(current, e)
                && !(static_cast<double>(current.size()) > (1 + slack) * ne)) {
                expected = current;
                CHECK(sys.pattern_version() == version);
                ++kept;
            } else {
                Entries u = current;
                u.insert(e.begin(), e.end());
                const bool wide =
                    round > 0 && slack > 0 && !(static_cast<double>(u.size()) > (1 + slack) * ne);
                expected = wide ? u : e;
                CHECK(sys.pattern_version() != version);
                ++(wide ? widened : exact);
            }
            REQUIRE(pattern_of(sys.matrix()) == expected);
            current = expected;
            sys.set_zero(true);
            fresh.set_zero(true);
            Index id = 0;
            std::uniform_real_distribution<double> value(-1, 1);
            for (const auto* set :
                 std::array<const std::vector<std::vector<Index>>*, 2>{&c.kept, &later}) {
                for (const auto& d : *set) {
                    const auto k = static_cast<Index>(d.size());
                    Eigen::VectorXd fe(k);
                    Eigen::MatrixXd ke(k, k);
                    for (Index j = 0; j < k; ++j) {
                        fe[j] = value(rng);
                        for (Index i = 0; i < k; ++i) {
                            ke(i, j) = value(rng);
                        }
                    }
                    sys.add(id, fe, ke);
                    fresh.add(id, fe, ke);
                    ++id;
                }
            }
            bool same = true;
            for (Index j = 0; j < sys.matrix().outerSize(); ++j) {
                for (SparseSystem::Matrix::InnerIterator it(sys.matrix(), j); it; ++it) {
                    const double want =
                        e.count({it.row(), j}) != 0 ? fresh.matrix().coeff(it.row(), j) : 0.0;
                    same = same && it.value() == want;
                }
            }
            CHECK(same);
            CHECK(sys.residual() == fresh.residual());
        }
        CHECK(sys.patterns_kept() == kept);
        // Every branch of the rules is met (slack 0 never widens, and keeps only repeats).
        CHECK(kept > 0);
        CHECK(exact > 0);
        CHECK((widened > 0) == (slack > 0));
    }
    SparseSystem sys;
    CHECK_THROWS_AS(sys.set_pattern_slack(-0.1), InvalidArgument);
    CHECK_THROWS_AS(sys.set_pattern_slack(std::nan("")), InvalidArgument);
}

TEST_CASE("SparseSystem: a saved pattern, restored into a new system, gives the patterns of the "
          "system that saved it, and a malformed pattern is refused") {
    const Chain c;
    std::mt19937 rng(3);
    SparseSystem sys;
    sys.set_pattern_slack(0.5);
    start(sys, c);
    std::stringstream none;
    sys.save_pattern(none); // before any build: none saved
    for (int round = 0; round < 6; ++round) {
        sys.drop_unkept_blocks(c.map);
        for (int b = 0; b < 3 + round; ++b) {
            sys.add_block(c.contact(rng, 3));
        }
        sys.finalize_pattern();
    }
    std::stringstream saved;
    sys.save_pattern(saved);
    SparseSystem restored;
    restored.set_pattern_slack(0.5);
    restored.restore_pattern(saved);
    SparseSystem empty;
    empty.restore_pattern(none); // nothing to adopt
    start(restored, c);          // the adopted pattern outlives a reset() to as many unknowns
    for (int round = 0; round < 4; ++round) {
        sys.drop_unkept_blocks(c.map);
        restored.drop_unkept_blocks(c.map);
        for (int b = 0; b < 2 + 2 * round; ++b) {
            const auto d = c.contact(rng, round == 2 ? 20 : 3);
            sys.add_block(d);
            restored.add_block(d);
        }
        sys.finalize_pattern();
        restored.finalize_pattern();
        CHECK(pattern_of(sys.matrix()) == pattern_of(restored.matrix()));
    }
    SparseSystem bad;
    const std::array<int, 3> outer{0, 2, 3};
    CHECK_THROWS_AS(bad.adopt_pattern(outer, std::array<int, 3>{1, 0, 1}), InvalidArgument);
    CHECK_THROWS_AS(bad.adopt_pattern(outer, std::array<int, 3>{0, 2, 1}), InvalidArgument);
    CHECK_THROWS_AS(bad.adopt_pattern(outer, std::array<int, 2>{0, 1}), InvalidArgument);
    CHECK_NOTHROW(bad.adopt_pattern(outer, std::array<int, 3>{0, 1, 1}));
    std::stringstream cut("section pattern\n1\n4 9\n0 1 2");
    CHECK_THROWS_AS(bad.restore_pattern(cut), InvalidArgument);
}

TEST_SUITE_END();

} // namespace TANGLE_TEST_UNIT
