// The AVX2 half of tangle_cell_sweep_isa (built with -mavx2 -mfma): only the CellSweep runs
// here, and only after the main translation unit has checked that the processor has AVX2.
#include <tangle/search/cell_sweep.hpp>

#include <algorithm>
#include <simd/cell_sweep_isa.hpp>
#include <typeinfo>

#if !defined(__AVX2__)
#error "cell_sweep_isa_avx2.cpp must be compiled with -mavx2"
#endif

namespace tangle::test {

SweepRun sweep_avx2(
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
