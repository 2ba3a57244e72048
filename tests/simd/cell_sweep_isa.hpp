#pragma once
// The interface between the two translation units of tangle_cell_sweep_isa: each runs the
// CellSweep compiled for its own instruction set (cell_sweep_isa_avx2.cpp with -mavx2 -mfma,
// cell_sweep_isa_main.cpp with the default flags) on the same pieces.

#include <tangle/search/concepts.hpp>

#include <span>
#include <string>
#include <vector>

namespace tangle::test {

/// What one translation unit's CellSweep found: its sorted pairs, the block test it compiled
/// (CellSweep::simd()) and the name of its type (typeid), which tells the variants apart.
struct SweepRun {
    std::vector<search::CandidatePair> pairs;
    std::string simd;
    std::string type;
};

SweepRun sweep_avx2(
    std::span<const search::Piece> pieces,
    const geometry::PeriodicCell& cell,
    const search::SearchSettings& settings);

SweepRun sweep_default(
    std::span<const search::Piece> pieces,
    const geometry::PeriodicCell& cell,
    const search::SearchSettings& settings);

} // namespace tangle::test
