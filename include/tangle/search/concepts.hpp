#pragma once
/// @file
/// @brief The BroadPhase concept and the helpers its models share.

#include <tangle/core/error.hpp>
#include <tangle/geometry/periodic_cell.hpp>
#include <tangle/search/piece.hpp>

#include <cmath>
#include <concepts>
#include <span>
#include <string_view>
#include <vector>

namespace tangle::search {

/// All pairs of pieces whose boxes overlap, periodic images included, less the pairs of
/// neighbours along a chain (SearchSettings::exclusion_length).
/// build() takes the pieces (kept by reference until the next build) and the cell; it may
/// allocate. find_pairs() appends each pair exactly once (a < b, with its image shift) and does
/// not allocate once its buffers are warm.
/// Semantic: the same sorted pair set as BruteForce. Models: BruteForce, CellSweep, CellGrid,
/// SweepAndPrune, Bvh.
template<class B>
concept BroadPhase = std::default_initializable<B>
                     && requires(
                         B& bp,
                         std::span<const Piece> pieces,
                         const geometry::PeriodicCell& cell,
                         const SearchSettings& settings,
                         std::vector<CandidatePair>& out) {
                            { B::name } -> std::convertible_to<std::string_view>;
                            bp.build(pieces, cell, settings);
                            bp.find_pairs(out);
                        };

namespace detail {

/// Checks piece i of the input of a broad phase: a finite, non-empty box.
inline void check_piece(std::size_t i, const Piece& p) {
    const auto& b = p.box;
    if (!(b.lo.allFinite() && b.hi.allFinite()) || b.empty()) {
        throw InvalidArgument(tangle::detail::concat(
            "broad phase: box of piece ", i, " = [", b.lo.transpose(), "] x [", b.hi.transpose(),
            "]: expected finite corners with lo <= hi"));
    }
}

/// Checks the input of a broad phase: finite, non-empty boxes.
inline void check_pieces(std::span<const Piece> pieces) {
    for (std::size_t i = 0; i < pieces.size(); ++i) {
        check_piece(i, pieces[i]);
    }
}

/// The input every model keeps between build() and find_pairs(): checked pieces (by
/// reference), the cell and the settings. Models derive from it.
class SearchInput {
  protected:
    void store(
        std::span<const Piece> pieces,
        const geometry::PeriodicCell& cell,
        const SearchSettings& settings) {
        check_pieces(pieces);
        m_pieces = pieces;
        m_cell = cell;
        m_settings = settings;
    }

    std::span<const Piece> m_pieces;
    geometry::PeriodicCell m_cell;
    SearchSettings m_settings;
};

/// Range of image shifts k along one axis for which [alo, ahi] meets [blo, bhi] + k L.
inline void
shift_range(double alo, double ahi, double blo, double bhi, double length, int& k0, int& k1) {
    k0 = static_cast<int>(std::ceil((alo - bhi) / length));
    k1 = static_cast<int>(std::floor((ahi - blo) / length));
}

/// The canonical overlap test shared by every model, so that all agree bit for bit.
inline bool overlaps(
    const Piece& a, const Piece& b, const geometry::PeriodicCell& cell, const geometry::Shift& s) {
    return geometry::Aabb::overlap(a.box, b.box, cell.translation(s));
}

/// Appends pair (i, j) with shift s (box i meets box j + s), ordered so that a < b.
inline void
emit(std::vector<CandidatePair>& out, std::int32_t i, std::int32_t j, geometry::Shift s) {
    if (i < j) {
        out.push_back({i, j, s});
    } else {
        out.push_back({j, i, {-s[0], -s[1], -s[2]}});
    }
}

} // namespace detail

} // namespace tangle::search
