#pragma once
/// @file
/// @brief The O(N^2) oracle: every pair, every image.

#include <tangle/search/concepts.hpp>

#include <span>
#include <string_view>
#include <vector>

namespace tangle::search {

/// Tests every pair of pieces under every image shift for which their boxes can meet
/// (computed per axis from the box bounds, so pieces anywhere in space and pieces longer than
/// the cell are handled). The reference the other models are tested against.
class BruteForce : detail::SearchInput {
  public:
    static constexpr std::string_view name = "BruteForce";

    void build(
        std::span<const Piece> pieces,
        const geometry::PeriodicCell& cell,
        const SearchSettings& settings = {}) {
        store(pieces, cell, settings);
    }

    void find_pairs(std::vector<CandidatePair>& out) const {
        const auto n = static_cast<std::int32_t>(m_pieces.size());
        const Vec3<double>& len = m_cell.lengths();
        for (std::int32_t i = 0; i < n; ++i) {
            const Piece& a = m_pieces[static_cast<std::size_t>(i)];
            for (std::int32_t j = i + 1; j < n; ++j) {
                const Piece& b = m_pieces[static_cast<std::size_t>(j)];
                if (excluded(a, b, m_settings)) {
                    continue;
                }
                int lo[3];
                int hi[3];
                for (int ax = 0; ax < 3; ++ax) {
                    if (m_cell.periodic(ax)) {
                        detail::shift_range(
                            a.box.lo[ax], a.box.hi[ax], b.box.lo[ax], b.box.hi[ax], len[ax], lo[ax],
                            hi[ax]);
                    } else {
                        lo[ax] = 0;
                        hi[ax] = 0;
                    }
                }
                for (int kx = lo[0]; kx <= hi[0]; ++kx) {
                    for (int ky = lo[1]; ky <= hi[1]; ++ky) {
                        for (int kz = lo[2]; kz <= hi[2]; ++kz) {
                            const geometry::Shift s{kx, ky, kz};
                            if (detail::overlaps(a, b, m_cell, s)) {
                                out.push_back({i, j, s});
                            }
                        }
                    }
                }
            }
        }
    }

  private:
};

static_assert(BroadPhase<BruteForce>);

} // namespace tangle::search
