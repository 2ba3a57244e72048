#pragma once
/// @file
/// @brief The copies of each box that meet the primary cell, shared by the sweep-and-prune and
/// the BVH. IWYU pragma: private, include <tangle/search.hpp>

#include <tangle/geometry/aabb.hpp>
#include <tangle/geometry/periodic_cell.hpp>
#include <tangle/search/concepts.hpp>
#include <tangle/search/piece.hpp>

#include <array>
#include <cmath>
#include <cstdint>
#include <span>
#include <vector>

namespace tangle::search::detail {

/// A translated copy box - w L of a piece that meets the primary cell [o, o + L) along the
/// periodic axes. inside has bit a set when the copy's lower corner is in the primary cell
/// along periodic axis a (always set on open axes). Every overlapping (pair, image) of the
/// input has exactly one representative pair of copies whose intersection's lower corner lies
/// in the primary cell, i.e. (inside_p | inside_q) == 7.
struct ImageCopy {
    geometry::Aabb box;
    std::int32_t piece;
    std::array<std::int32_t, 3> w;
    std::uint8_t inside;
};

inline void make_image_copies(
    std::span<const Piece> pieces,
    const geometry::PeriodicCell& cell,
    std::vector<ImageCopy>& out) {
    out.clear();
    const Vec3<double>& o = cell.origin();
    const Vec3<double>& len = cell.lengths();
    for (std::size_t i = 0; i < pieces.size(); ++i) {
        const auto& b = pieces[i].box;
        std::array<int, 3> k0{0, 0, 0};
        std::array<int, 3> k1{0, 0, 0};
        for (int a = 0; a < 3; ++a) {
            if (cell.periodic(a)) {
                k0[static_cast<std::size_t>(a)] =
                    static_cast<int>(std::floor((b.lo[a] - o[a]) / len[a]));
                k1[static_cast<std::size_t>(a)] =
                    static_cast<int>(std::floor((b.hi[a] - o[a]) / len[a]));
            }
        }
        for (int kz = k0[2]; kz <= k1[2]; ++kz) {
            for (int ky = k0[1]; ky <= k1[1]; ++ky) {
                for (int kx = k0[0]; kx <= k1[0]; ++kx) {
                    ImageCopy c;
                    c.piece = static_cast<std::int32_t>(i);
                    c.w = {kx, ky, kz};
                    const Vec3<double> t = cell.translation(c.w);
                    c.box.lo = b.lo - t;
                    c.box.hi = b.hi - t;
                    c.inside = static_cast<std::uint8_t>(
                        (kx == k0[0] ? 1 : 0) | (ky == k0[1] ? 2 : 0) | (kz == k0[2] ? 4 : 0));
                    out.push_back(c);
                }
            }
        }
    }
}

/// The decision on two copies whose boxes overlap: canonical representative (lower corner of
/// the intersection in the primary cell), distinct pieces, not chain neighbours, exact overlap
/// under the image shift; appends the pair if all hold.
inline void test_copy_pair(
    const ImageCopy& cp,
    const ImageCopy& cq,
    std::span<const Piece> pieces,
    const geometry::PeriodicCell& cell,
    const SearchSettings& settings,
    std::vector<CandidatePair>& out) {
    if ((cp.inside | cq.inside) != 7 || cp.piece == cq.piece) {
        return;
    }
    const Piece& a = pieces[static_cast<std::size_t>(cp.piece)];
    const Piece& b = pieces[static_cast<std::size_t>(cq.piece)];
    if (excluded(a, b, settings)) {
        return;
    }
    const geometry::Shift s{cp.w[0] - cq.w[0], cp.w[1] - cq.w[1], cp.w[2] - cq.w[2]};
    if (overlaps(a, b, cell, s)) {
        emit(out, cp.piece, cq.piece, s);
    }
}

} // namespace tangle::search::detail
