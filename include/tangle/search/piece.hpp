#pragma once
/// @file
/// @brief What the broad phase sees: boxes with an identity along a chain of fibres, and the
/// candidate pairs it returns.

#include <tangle/geometry/aabb.hpp>
#include <tangle/geometry/periodic_cell.hpp>

#include <algorithm>
#include <compare>
#include <cstdint>

namespace tangle::search {

/// An inflated bounding box of a piece of fibre (an element, or part of one). chain identifies
/// the (possibly infinite, periodic) line the piece belongs to and [s0, s1] its arc-length range
/// along it, so that neighbouring pieces of one line can be excluded from the pairs.
struct Piece {
    geometry::Aabb box;
    std::int32_t chain = 0;
    double s0 = 0;
    double s1 = 0;
};

/// Pieces a and b (a < b, indices into the input) whose boxes overlap when b is translated by
/// the image shift: box(a) meets box(b) + shift * lengths.
struct CandidatePair {
    std::int32_t a = 0;
    std::int32_t b = 0;
    geometry::Shift shift{0, 0, 0};

    friend auto operator<=>(const CandidatePair&, const CandidatePair&) = default;
};

/// Settings shared by every broad phase.
struct SearchSettings {
    /// Pieces of the same chain whose arc-length ranges are closer than this are not paired
    /// (neighbours along a fibre always touch). Negative: pair everything.
    double exclusion_length = 0.0;
};

/// Whether two pieces are excluded as neighbours along one chain.
inline bool excluded(const Piece& p, const Piece& q, const SearchSettings& s) noexcept {
    if (p.chain != q.chain || s.exclusion_length < 0) {
        return false;
    }
    const double gap = std::max(p.s0, q.s0) - std::min(p.s1, q.s1);
    return gap < s.exclusion_length;
}

} // namespace tangle::search
