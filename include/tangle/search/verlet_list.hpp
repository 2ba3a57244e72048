#pragma once
/// @file
/// @brief A pair list reused while no piece has moved more than half the margin.

#include <tangle/search/concepts.hpp>

#include <algorithm>
#include <cmath>
#include <span>
#include <vector>

namespace tangle::search {

/// Wraps a broad phase with a Verlet skin. At a rebuild every box is inflated by margin / 2 and
/// the pairs of the inflated boxes are kept; they remain a superset of the pairs of the actual
/// boxes as long as no box corner has moved by more than margin / 2 (two boxes then approach
/// by at most the margin) and the cell lengths have not changed by more than that either.
/// update() rebuilds only when that no longer holds, so across Newton iterations and small
/// increments the search costs one O(N) displacement check.
template<BroadPhase B>
class VerletList {
  public:
    explicit VerletList(double margin = 0.0) : m_margin(margin) {
        require(std::isfinite(margin) && margin >= 0, "VerletList: margin", margin, ">= 0");
    }

    /// Brings the pair list up to date for the current boxes; returns whether it rebuilt.
    bool update(
        std::span<const Piece> pieces,
        const geometry::PeriodicCell& cell,
        const SearchSettings& settings = {}) {
        if (!needs_rebuild(pieces, cell)) {
            return false;
        }
        m_reference.assign(pieces.begin(), pieces.end());
        m_inflated = m_reference;
        for (auto& p : m_inflated) {
            p.box.inflate(0.5 * m_margin);
        }
        m_cell = cell;
        m_phase.build(m_inflated, cell, settings);
        m_pairs.clear();
        m_phase.find_pairs(m_pairs);
        ++m_rebuilds;
        return true;
    }

    /// Candidate pairs: every pair whose current boxes overlap is among them.
    const std::vector<CandidatePair>& pairs() const noexcept { return m_pairs; }
    std::size_t rebuilds() const noexcept { return m_rebuilds; }
    double margin() const noexcept { return m_margin; }
    /// Forces a rebuild at the next update.
    void invalidate() noexcept { m_reference.clear(); }

  private:
    bool needs_rebuild(std::span<const Piece> pieces, const geometry::PeriodicCell& cell) const {
        if (m_reference.empty() || pieces.size() != m_reference.size()) {
            return true;
        }
        for (int a = 0; a < 3; ++a) {
            if (cell.periodic(a) != m_cell.periodic(a)) {
                return true;
            }
        }
        const double limit = 0.5 * m_margin;
        double moved = (cell.lengths() - m_cell.lengths()).cwiseAbs().maxCoeff()
                       + (cell.origin() - m_cell.origin()).cwiseAbs().maxCoeff();
        for (std::size_t i = 0; i < pieces.size() && moved <= limit; ++i) {
            const auto& a = pieces[i].box;
            const auto& b = m_reference[i].box;
            moved = std::max(
                moved,
                std::max((a.lo - b.lo).cwiseAbs().maxCoeff(), (a.hi - b.hi).cwiseAbs().maxCoeff()));
        }
        return moved > limit;
    }

    double m_margin;
    B m_phase;
    geometry::PeriodicCell m_cell;
    std::vector<Piece> m_reference;
    std::vector<Piece> m_inflated;
    std::vector<CandidatePair> m_pairs;
    std::size_t m_rebuilds = 0;
};

} // namespace tangle::search
