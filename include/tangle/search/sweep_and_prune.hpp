#pragma once
/// @file
/// @brief Sort-and-sweep along x over the image copies of the boxes.

#include <tangle/search/concepts.hpp>
#include <tangle/search/detail/image_copies.hpp>

#include <algorithm>
#include <span>
#include <string_view>
#include <vector>

namespace tangle::search {

/// Sorts the copies by lower x and sweeps: for each copy, the following ones whose lower x is
/// below its upper x are tested. O(N log N + N k) with k the number of copies overlapping in x,
/// which grows like N^(2/3) at fixed density: good for small problems, and an independent
/// second model for the tests.
class SweepAndPrune : detail::SearchInput {
  public:
    static constexpr std::string_view name = "SweepAndPrune";

    void build(
        std::span<const Piece> pieces,
        const geometry::PeriodicCell& cell,
        const SearchSettings& settings = {}) {
        store(pieces, cell, settings);
        detail::make_image_copies(pieces, cell, m_copies);
        std::sort(m_copies.begin(), m_copies.end(), [](const auto& a, const auto& b) {
            return a.box.lo.x() < b.box.lo.x();
        });
    }

    void find_pairs(std::vector<CandidatePair>& out) const {
        const std::size_t n = m_copies.size();
        for (std::size_t p = 0; p < n; ++p) {
            const auto& cp = m_copies[p];
            for (std::size_t q = p + 1; q < n && m_copies[q].box.lo.x() <= cp.box.hi.x(); ++q) {
                const auto& cq = m_copies[q];
                if (cq.box.lo.y() > cp.box.hi.y() || cp.box.lo.y() > cq.box.hi.y()
                    || cq.box.lo.z() > cp.box.hi.z() || cp.box.lo.z() > cq.box.hi.z()) {
                    continue;
                }
                detail::test_copy_pair(cp, cq, m_pieces, m_cell, m_settings, out);
            }
        }
    }

    /// Bytes held by the sorted copies (capacity).
    std::size_t memory_bytes() const noexcept {
        return m_copies.capacity() * sizeof(detail::ImageCopy);
    }

  private:
    std::vector<detail::ImageCopy> m_copies;
};

static_assert(BroadPhase<SweepAndPrune>);

} // namespace tangle::search
