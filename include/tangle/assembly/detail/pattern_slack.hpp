#pragma once
/// @file
/// @brief The memory of a SparseSystem's pattern that lets a new set of blocks be placed in it
/// (SparseSystem::set_pattern_slack()): which columns repeat the previous one, which entries the
/// kept blocks hold, and the union of a new exact pattern with the previous one.

#include <tangle/core/types.hpp>

#include <algorithm>
#include <cstddef>
#include <span>
#include <vector>

namespace tangle::assembly::detail {

/// A compressed column pattern (column pointers, sorted rows per column) that a SparseSystem
/// keeps while a new set of blocks fits in it, with what placing blocks in it needs. Usage:
/// record() after each build; then, for a new set of blocks, begin(), place() each block, and
/// exact_entries() is the entry count of the exact pattern of the kept blocks and the placed
/// ones.
class PatternMemory {
  public:
    /// Forgets the pattern (a new DOF map).
    void forget() noexcept { m_known = false; }
    /// Whether record() described the current pattern since the last forget().
    bool known() const noexcept { return m_known; }

    /// Records the pattern (@p outer, @p rows) and the kept blocks' exact pattern
    /// (@p kept_outer, @p kept_rows, contained in it).
    void record(
        const std::vector<int>& outer,
        const std::vector<int>& rows,
        const std::vector<int>& kept_outer,
        const std::vector<int>& kept_rows) {
        const std::size_t n = outer.size() - 1;
        m_same.assign(n, 0);
        for (std::size_t j = 1; j < n; ++j) {
            const int len = outer[j + 1] - outer[j];
            m_same[j] = len == outer[j] - outer[j - 1]
                        && std::equal(
                            rows.begin() + outer[j], rows.begin() + outer[j + 1],
                            rows.begin() + outer[j - 1]);
        }
        m_kept.assign(rows.size(), 0);
        for (std::size_t j = 0; j < n; ++j) {
            int s = outer[j];
            for (int k = kept_outer[j]; k < kept_outer[j + 1]; ++k) {
                while (rows[static_cast<std::size_t>(s)]
                       != kept_rows[static_cast<std::size_t>(k)]) {
                    ++s;
                }
                m_kept[static_cast<std::size_t>(s++)] = 1;
            }
        }
        m_kept_entries = static_cast<Index>(kept_rows.size());
        m_stamp.assign(rows.size(), 0);
        m_round = 0;
        m_known = true;
    }

    /// Starts placing a new set of blocks in the recorded pattern.
    void begin() noexcept {
        ++m_round;
        m_new_entries = 0;
    }

    /// The slots of a block of reduced DOFs @p d (-1 for prescribed ones) in the recorded
    /// pattern (@p outer, @p rows, the arrays given to record()), column-major (as
    /// SparseSystem::add() reads them), into @p slot; false when an entry is outside the pattern. A
    /// column that follows the block's previous one in the numbering and repeats its rows (the
    /// unknowns of one node) is the previous one's slots shifted; in other columns, a row that
    /// follows the block's previous row is looked for next to it before a binary search.
    bool place(std::span<const Index> d, const int* outer, const int* rows, int* slot) {
        const auto n = d.size();
        for (std::size_t a = 0; a < n; ++a) {
            int* col = slot + a * n;
            const Index j = d[a];
            if (j < 0) {
                std::fill_n(col, n, -1);
                continue;
            }
            const auto uj = static_cast<std::size_t>(j);
            if (a > 0 && (d[a - 1] == j || (d[a - 1] == j - 1 && m_same[uj] != 0))) {
                const int shift = d[a - 1] == j ? 0 : outer[uj] - outer[uj - 1];
                const int* prev = col - n;
                for (std::size_t i = 0; i < n; ++i) {
                    col[i] = prev[i] >= 0 ? prev[i] + shift : -1;
                }
            } else if (!place_column(d, outer, rows, uj, col)) {
                return false;
            }
            count(col, n);
        }
        return true;
    }

    /// Entries of the exact pattern of the kept blocks and the blocks placed since begin().
    Index exact_entries() const noexcept { return m_kept_entries + m_new_entries; }

  private:
    static bool place_column(
        std::span<const Index> d, const int* outer, const int* rows, std::size_t j, int* col) {
        const int* first = rows + outer[j];
        const int* last = rows + outer[j + 1];
        for (std::size_t i = 0; i < d.size(); ++i) {
            const Index r = d[i];
            if (r < 0) {
                col[i] = -1;
                continue;
            }
            if (i > 0 && col[i - 1] >= 0) {
                const int p = col[i - 1];
                if (d[i - 1] == r) {
                    col[i] = p;
                    continue;
                }
                if (d[i - 1] == r - 1 && p + 1 < outer[j + 1] && rows[p + 1] == r) {
                    col[i] = p + 1;
                    continue;
                }
            }
            const int* at = std::lower_bound(first, last, static_cast<int>(r));
            if (at == last || *at != r) {
                return false;
            }
            col[i] = static_cast<int>(at - rows);
        }
        return true;
    }

    /// Counts the entries of @p col not held by the kept blocks and not met since begin().
    void count(const int* col, std::size_t n) {
        for (std::size_t i = 0; i < n; ++i) {
            const int s = col[i];
            if (s >= 0 && m_kept[static_cast<std::size_t>(s)] == 0
                && m_stamp[static_cast<std::size_t>(s)] != m_round) {
                m_stamp[static_cast<std::size_t>(s)] = m_round;
                ++m_new_entries;
            }
        }
    }

    bool m_known = false;
    std::vector<char> m_same; ///< per column: its rows are those of the column before
    std::vector<char> m_kept; ///< per entry: a kept block holds it
    std::vector<int> m_stamp; ///< per entry: the round of begin() that last counted it
    int m_round = 0;
    Index m_kept_entries = 0;
    Index m_new_entries = 0;
};

/// The union of the exact pattern (@p outer, @p rows) with a previous one (@p prev_outer,
/// @p prev_rows, the same size), into (@p union_outer, @p union_rows), and each exact entry's
/// place in it (@p position).
inline void pattern_union(
    const std::vector<int>& outer,
    const std::vector<int>& rows,
    const std::vector<int>& prev_outer,
    const std::vector<int>& prev_rows,
    std::vector<int>& union_outer,
    std::vector<int>& union_rows,
    std::vector<int>& position) {
    const std::size_t n = outer.size() - 1;
    union_outer.assign(n + 1, 0);
    union_rows.clear();
    position.resize(rows.size());
    for (std::size_t j = 0; j < n; ++j) {
        auto p = static_cast<std::size_t>(outer[j]);
        const auto pe = static_cast<std::size_t>(outer[j + 1]);
        auto q = static_cast<std::size_t>(prev_outer[j]);
        const auto qe = static_cast<std::size_t>(prev_outer[j + 1]);
        while (p < pe || q < qe) {
            if (q >= qe || (p < pe && rows[p] <= prev_rows[q])) {
                if (q < qe && rows[p] == prev_rows[q]) {
                    ++q;
                }
                position[p] = static_cast<int>(union_rows.size());
                union_rows.push_back(rows[p++]);
            } else {
                union_rows.push_back(prev_rows[q++]);
            }
        }
        union_outer[j + 1] = static_cast<int>(union_rows.size());
    }
}

} // namespace tangle::assembly::detail
