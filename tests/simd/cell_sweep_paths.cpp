// Separate executables: the CellSweep block test compiled for one instruction set (the scalar
// fallback with TANGLE_NO_SIMD, AVX2 with -mavx2; the main suite covers SSE2 on x86-64), checked
// against BruteForce on the soups and corner cases of tests/search/broad_phase.test.cpp.
// Exit status 0: same pair sets; 1: a mismatch; 77: the processor lacks the instruction set.
#include <tangle/search/brute_force.hpp>
#include <tangle/search/cell_sweep.hpp>

#include <algorithm>
#include <array>
#include <cstdio>
#include <support/fibre_soup.hpp>
#include <vector>

namespace {

using namespace tangle;
using namespace tangle::search;

template<class B>
std::vector<CandidatePair> sorted_pairs(
    std::span<const Piece> pieces, const geometry::PeriodicCell& cell, const SearchSettings& s) {
    B bp;
    bp.build(pieces, cell, s);
    std::vector<CandidatePair> out;
    bp.find_pairs(out);
    std::sort(out.begin(), out.end());
    return out;
}

int failures = 0;
int cases = 0;

void check(
    const char* what,
    std::span<const Piece> pieces,
    const geometry::PeriodicCell& cell,
    const SearchSettings& s) {
    const auto expected = sorted_pairs<BruteForce>(pieces, cell, s);
    const auto got = sorted_pairs<CellSweep>(pieces, cell, s);
    ++cases;
    if (got != expected || expected.empty()) {
        ++failures;
        std::printf("MISMATCH %s: %zu pairs, BruteForce %zu\n", what, got.size(), expected.size());
    }
}

} // namespace

int main() {
#if defined(TANGLE_CELL_SWEEP_AVX2)
    if (!__builtin_cpu_supports("avx2")) {
        std::printf("skipped: this processor has no AVX2\n");
        return 77;
    }
#endif
    for (double phi : {0.01, 0.1, 0.3}) {
        for (bool periodic : {true, false}) {
            const auto soup = test::make_soup(1500, phi, periodic, 11);
            SearchSettings s;
            s.exclusion_length = 3 * soup.radius;
            check("soup", soup.pieces, soup.cell, s);
        }
    }
    // Small anisotropic cells with a shifted origin, exactly touching boxes, wide boxes.
    for (const Vec3<double>& side :
         {Vec3<double>(0.2, 0.05, 0.3), Vec3<double>(0.1, 0.12, 0.07), Vec3<double>(3, 0.1, 1)}) {
        for (const std::array<bool, 3> periodic :
             {std::array{true, true, true}, std::array{false, true, false},
              std::array{true, false, true}}) {
            const Vec3<double> origin(-0.3, 1.7, 0.01);
            std::vector<Piece> p = test::small_cell_pieces(side, origin);
            Piece wide;
            wide.box = {origin - side, origin + 0.5 * side};
            wide.chain = 2000;
            p.push_back(wide);
            SearchSettings s;
            s.exclusion_length = 0.01;
            check("small cell", p, geometry::PeriodicCell(side, periodic, origin), s);
        }
    }
    std::printf(
        "CellSweep (%s block test): %d of %d cases give BruteForce's pair set\n",
        std::string(CellSweep::simd()).c_str(), cases - failures, cases);
    return failures == 0 ? 0 : 1;
}
