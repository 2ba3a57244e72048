// One program, two instruction sets: this translation unit (default flags, SSE2 on x86-64)
// and cell_sweep_isa_avx2.cpp (-mavx2 -mfma) both include cell_sweep.hpp. Each must run its
// own CellSweep (distinct types, the block test of its flags) and find BruteForce's pairs on
// the same random pieces; were the variants one entity, the linker would keep one definition
// of their inline functions for both.
// Exit status 0: distinct variants, same pair sets; 1: a failure; 77: no AVX2 on this processor.
#include <tangle/search/brute_force.hpp>
#include <tangle/search/cell_sweep.hpp>

#include <algorithm>
#include <array>
#include <cstdio>
#include <simd/cell_sweep_isa.hpp>
#include <support/fibre_soup.hpp>
#include <typeinfo>
#include <vector>

namespace tangle::test {

SweepRun sweep_default(
    std::span<const search::Piece> pieces,
    const geometry::PeriodicCell& cell,
    const search::SearchSettings& settings) {
    search::CellSweep sweep;
    sweep.build(pieces, cell, settings);
    SweepRun run;
    sweep.find_pairs(run.pairs);
    std::sort(run.pairs.begin(), run.pairs.end());
    run.simd = std::string(search::CellSweep::simd());
    run.type = typeid(search::CellSweep).name();
    return run;
}

} // namespace tangle::test

namespace {

using namespace tangle;
using namespace tangle::search;

int failures = 0;
int cases = 0;

void fail(const char* what) {
    ++failures;
    std::printf("FAILED: %s\n", what);
}

void check(
    const char* what,
    std::span<const Piece> pieces,
    const geometry::PeriodicCell& cell,
    const SearchSettings& s) {
    BruteForce brute;
    brute.build(pieces, cell, s);
    std::vector<CandidatePair> expected;
    brute.find_pairs(expected);
    std::sort(expected.begin(), expected.end());
    const test::SweepRun avx2 = test::sweep_avx2(pieces, cell, s);
    const test::SweepRun plain = test::sweep_default(pieces, cell, s);
    ++cases;
    std::printf(
        "%s: BruteForce %zu pairs, %s %zu, %s %zu\n", what, expected.size(), avx2.simd.c_str(),
        avx2.pairs.size(), plain.simd.c_str(), plain.pairs.size());
    if (expected.empty()) {
        fail("no pairs to compare");
    }
    if (avx2.pairs != expected) {
        fail("the -mavx2 translation unit's pairs differ from BruteForce's");
    }
    if (plain.pairs != expected) {
        fail("the default translation unit's pairs differ from BruteForce's");
    }
    if (avx2.simd != "avx2") {
        fail("the -mavx2 translation unit does not run the AVX2 block test");
    }
    if (plain.simd == "avx2") {
        fail("the default translation unit runs the AVX2 block test");
    }
    if (avx2.type == plain.type) {
        fail("both translation units name the same CellSweep type");
    }
}

} // namespace

int main() {
    if (!__builtin_cpu_supports("avx2")) {
        std::printf("skipped: this processor has no AVX2\n");
        return 77;
    }
    for (double phi : {0.01, 0.1, 0.3}) {
        for (bool periodic : {true, false}) {
            const auto soup = test::make_soup(1500, phi, periodic, 23);
            SearchSettings s;
            s.exclusion_length = 3 * soup.radius;
            check(periodic ? "periodic soup" : "open soup", soup.pieces, soup.cell, s);
        }
    }
    const Vec3<double> side(0.2, 0.05, 0.3);
    const Vec3<double> origin(-0.3, 1.7, 0.01);
    const std::vector<Piece> small = test::small_cell_pieces(side, origin);
    SearchSettings s;
    s.exclusion_length = 0.01;
    check(
        "small cell", small, geometry::PeriodicCell(side, std::array{true, false, true}, origin),
        s);
    std::printf("%d cases, %d failures\n", cases, failures);
    return failures == 0 ? 0 : 1;
}
