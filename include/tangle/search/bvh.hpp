#pragma once
/// @file
/// @brief A bounding-volume hierarchy over the image copies of the boxes (median splits).

#include <tangle/search/concepts.hpp>
#include <tangle/search/detail/image_copies.hpp>

#include <algorithm>
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

namespace tangle::search {

/// Binary tree built top-down by splitting the copies at the median of the longest axis of
/// their centres, leaves of at most 4 copies. find_pairs() queries every copy against the tree
/// and keeps partners of higher index (each pair once). O(N log N) build and query; robust
/// to very uneven densities where a uniform grid is not.
class Bvh : detail::SearchInput {
  public:
    static constexpr std::string_view name = "Bvh";

    void build(
        std::span<const Piece> pieces,
        const geometry::PeriodicCell& cell,
        const SearchSettings& settings = {}) {
        store(pieces, cell, settings);
        detail::make_image_copies(pieces, cell, m_copies);
        m_nodes.clear();
        if (m_copies.empty()) {
            return;
        }
        m_nodes.reserve(2 * m_copies.size() / leaf_size + 2);
        m_nodes.push_back({});
        build_into(0, 0, static_cast<std::int32_t>(m_copies.size()));
    }

    void find_pairs(std::vector<CandidatePair>& out) {
        if (m_nodes.empty()) {
            return;
        }
        for (std::size_t p = 0; p < m_copies.size(); ++p) {
            const auto& cp = m_copies[p];
            m_stack.clear();
            m_stack.push_back(0);
            while (!m_stack.empty()) {
                const Node& node = m_nodes[static_cast<std::size_t>(m_stack.back())];
                m_stack.pop_back();
                if (!geometry::Aabb::overlap(node.box, cp.box)
                    || node.last <= static_cast<std::int32_t>(p)) {
                    continue;
                }
                if (node.left < 0) {
                    for (std::int32_t q = std::max(node.first, static_cast<std::int32_t>(p) + 1);
                         q < node.last; ++q) {
                        test(cp, m_copies[static_cast<std::size_t>(q)], out);
                    }
                } else {
                    m_stack.push_back(node.left);
                    m_stack.push_back(node.left + 1);
                }
            }
        }
    }

    /// Bytes held by the tree's buffers (capacity).
    std::size_t memory_bytes() const noexcept {
        return m_copies.capacity() * sizeof(detail::ImageCopy) + m_nodes.capacity() * sizeof(Node)
               + m_stack.capacity() * sizeof(std::int32_t);
    }

  private:
    static constexpr std::int32_t leaf_size = 4;

    struct Node {
        geometry::Aabb box;
        std::int32_t first;
        std::int32_t last;
        std::int32_t left; ///< index of the left child (right = left + 1), -1 for a leaf
    };

    void test(
        const detail::ImageCopy& cp,
        const detail::ImageCopy& cq,
        std::vector<CandidatePair>& out) const {
        if (geometry::Aabb::overlap(cp.box, cq.box)) {
            detail::test_copy_pair(cp, cq, m_pieces, m_cell, m_settings, out);
        }
    }

    /// Fills node @p slot over copies [first, last). The two children of a node are stored
    /// next to each other, so the left index identifies both.
    void build_into(std::int32_t slot, std::int32_t first, std::int32_t last) {
        geometry::Aabb box;
        geometry::Aabb centres;
        for (std::int32_t i = first; i < last; ++i) {
            box.expand(m_copies[static_cast<std::size_t>(i)].box);
            centres.expand(m_copies[static_cast<std::size_t>(i)].box.centre());
        }
        m_nodes[static_cast<std::size_t>(slot)] = {box, first, last, -1};
        if (last - first <= leaf_size) {
            return;
        }
        int axis = 0;
        centres.extent().maxCoeff(&axis);
        const std::int32_t mid = first + (last - first) / 2;
        std::nth_element(
            m_copies.begin() + first, m_copies.begin() + mid, m_copies.begin() + last,
            [axis](const auto& a, const auto& b) {
                return a.box.centre()[axis] < b.box.centre()[axis];
            });
        const auto left = static_cast<std::int32_t>(m_nodes.size());
        m_nodes.push_back({});
        m_nodes.push_back({});
        build_into(left, first, mid);
        build_into(left + 1, mid, last);
        m_nodes[static_cast<std::size_t>(slot)].left = left;
    }

    std::vector<detail::ImageCopy> m_copies;
    std::vector<Node> m_nodes;
    std::vector<std::int32_t> m_stack;
};

static_assert(BroadPhase<Bvh>);

} // namespace tangle::search
