#pragma once
/// @file
/// @brief SparseSystem: the pattern builders (the pattern of a set of blocks, the merge of later
/// blocks into the kept ones' pattern, the pattern slack's placing and widening, and the
/// pattern written to and read from a checkpoint).

#include <tangle/assembly/sparse_system.hpp>

namespace tangle::assembly {

inline void SparseSystem::adopt_pattern(std::span<const int> outer, std::span<const int> rows) {
    const auto n = outer.size() - (outer.empty() ? 0 : 1);
    bool ok = !outer.empty() && outer.front() == 0 && outer.back() == static_cast<int>(rows.size());
    for (std::size_t j = 0; ok && j < n; ++j) {
        ok = outer[j] <= outer[j + 1];
        for (int k = outer[j]; ok && k < outer[j + 1]; ++k) {
            const int r = rows[static_cast<std::size_t>(k)];
            ok = r >= 0 && static_cast<std::size_t>(r) < n
                 && (k == outer[j] || rows[static_cast<std::size_t>(k) - 1] < r);
        }
    }
    require(
        ok, "SparseSystem::adopt_pattern: pattern", "malformed",
        "column pointers from 0 to the entries, sorted rows below the size in each column");
    m_prev_outer.assign(outer.begin(), outer.end());
    m_prev_rows.assign(rows.begin(), rows.end());
    m_adopted = true;
    m_memory.forget();
    m_pattern_ready = false;
}

inline void SparseSystem::save_pattern(std::ostream& out) const {
    const bool adopted = m_adopted;
    const bool have = adopted || m_memory.known();
    const auto& outer = adopted ? m_prev_outer : m_outer;
    const auto& rows = adopted ? m_prev_rows : m_rows;
    io::write_section(out, "pattern");
    out << (have ? 1 : 0) << '\n';
    if (!have) {
        return;
    }
    out << outer.size() - 1 << ' ' << rows.size() << '\n';
    for (std::size_t j = 0; j < outer.size(); ++j) {
        out << outer[j] << (j + 1 == outer.size() ? '\n' : ' ');
    }
    for (std::size_t k = 0; k < rows.size(); ++k) {
        out << rows[k] << (k + 1 == rows.size() ? '\n' : ' ');
    }
    if (rows.empty()) {
        out << '\n';
    }
}

inline void SparseSystem::restore_pattern(std::istream& in) {
    io::read_section(in, "pattern", "SparseSystem::restore_pattern");
    int have = -1;
    in >> have;
    require(
        static_cast<bool>(in) && (have == 0 || have == 1), "SparseSystem: saved pattern", have,
        "0 (none) or 1");
    if (have == 0) {
        return;
    }
    long long n = -1;
    long long nnz = -1;
    in >> n >> nnz;
    require(
        static_cast<bool>(in) && n > 0 && nnz >= 0, "SparseSystem: saved pattern size",
        tangle::detail::concat(n, " unknowns, ", nnz, " entries"),
        "a positive size and a count of entries");
    std::vector<int> outer(static_cast<std::size_t>(n) + 1);
    std::vector<int> rows(static_cast<std::size_t>(nnz));
    for (int& o : outer) {
        in >> o;
    }
    for (int& r : rows) {
        in >> r;
    }
    require(
        static_cast<bool>(in), "SparseSystem: saved pattern", "truncated",
        "its column pointers and rows");
    adopt_pattern(outer, rows);
}

inline void SparseSystem::finalize_pattern() {
    const Index nb = blocks();
    if (m_kept == 0) {
        build(nb, m_outer, m_rows, m_slots);
    } else {
        if (!m_kept_valid) {
            build(m_kept, m_kept_outer, m_kept_rows, m_kept_slots);
            m_kept_valid = true;
            m_memory.forget();
        }
        if (m_memory.known() && place_unkept()) {
            ++m_patterns_kept;
            m_pattern_ready = true;
            return;
        }
        const bool widen = m_slack > 0 && (m_memory.known() || m_adopted);
        if (m_memory.known()) {
            m_prev_outer.swap(m_outer);
            m_prev_rows.swap(m_rows);
        }
        merge_unkept();
        if (widen && m_prev_outer.size() == m_outer.size()) {
            widen_to_previous();
        }
        m_adopted = false;
        m_memory.record(m_outer, m_rows, m_kept_outer, m_kept_rows);
    }
    const auto nnz = static_cast<Index>(m_rows.size());
    m_matrix.resize(m_n, m_n);
    m_matrix.resizeNonZeros(nnz);
    std::copy(m_outer.begin(), m_outer.end(), m_matrix.outerIndexPtr());
    std::copy(m_rows.begin(), m_rows.end(), m_matrix.innerIndexPtr());
    std::fill_n(m_matrix.valuePtr(), nnz, 0.0);
    m_pattern_ready = true;
    m_pattern_version = next_pattern_version();
}

inline void SparseSystem::build(
    Index last, std::vector<int>& outer, std::vector<int>& rows, std::vector<int>& slots) {
    const auto n = static_cast<std::size_t>(m_n);
    incidence(0, last);
    m_marker.assign(n, -1);
    rows.clear();
    outer.assign(n + 1, 0);
    for (std::size_t j = 0; j < n; ++j) {
        const auto col_start = rows.size();
        m_marker[j] = static_cast<Index>(j);
        rows.push_back(static_cast<int>(j));
        gather_rows(j, rows);
        std::sort(rows.begin() + static_cast<std::ptrdiff_t>(col_start), rows.end());
        outer[j + 1] = static_cast<int>(rows.size());
    }
    slot_layout();
    slots.assign(static_cast<std::size_t>(m_slot_start[static_cast<std::size_t>(last)]), -1);
    for (std::size_t j = 0; j < n; ++j) {
        for (int s = outer[j]; s < outer[j + 1]; ++s) {
            m_marker[static_cast<std::size_t>(rows[static_cast<std::size_t>(s)])] = s;
        }
        fill_slots(j, slots.data());
    }
}

inline void SparseSystem::incidence(Index first, Index last) {
    const auto n = static_cast<std::size_t>(m_n);
    m_col_count.assign(n + 1, 0);
    for (Index b = first; b < last; ++b) {
        for (const Index j : block(b)) {
            if (j >= 0) {
                ++m_col_count[static_cast<std::size_t>(j) + 1];
            }
        }
    }
    for (std::size_t j = 0; j < n; ++j) {
        m_col_count[j + 1] += m_col_count[j];
    }
    m_col_blocks.resize(m_col_count[n]);
    m_fill = m_col_count;
    for (Index b = first; b < last; ++b) {
        const auto d = block(b);
        for (std::size_t a = 0; a < d.size(); ++a) {
            if (d[a] >= 0) {
                m_col_blocks[m_fill[static_cast<std::size_t>(d[a])]++] = {
                    static_cast<int>(b), static_cast<int>(a)};
            }
        }
    }
}

inline void SparseSystem::gather_rows(std::size_t j, std::vector<int>& rows) {
    for (std::size_t k = m_col_count[j]; k < m_col_count[j + 1]; ++k) {
        for (const Index i : block(m_col_blocks[k].block)) {
            if (i >= 0 && m_marker[static_cast<std::size_t>(i)] != static_cast<Index>(j)) {
                m_marker[static_cast<std::size_t>(i)] = static_cast<Index>(j);
                rows.push_back(static_cast<int>(i));
            }
        }
    }
}

inline void SparseSystem::slot_layout() {
    const Index nb = blocks();
    m_slot_start.resize(static_cast<std::size_t>(nb) + 1);
    m_slot_start[0] = 0;
    for (Index b = 0; b < nb; ++b) {
        const auto size = static_cast<Index>(block(b).size());
        m_slot_start[static_cast<std::size_t>(b) + 1] =
            m_slot_start[static_cast<std::size_t>(b)] + size * size;
    }
}

inline void SparseSystem::fill_slots(std::size_t j, int* slots) {
    for (std::size_t k = m_col_count[j]; k < m_col_count[j + 1]; ++k) {
        const auto [b, a] = m_col_blocks[k];
        const auto d = block(b);
        int* slot = slots + m_slot_start[static_cast<std::size_t>(b)]
                    + static_cast<std::ptrdiff_t>(a) * static_cast<std::ptrdiff_t>(d.size());
        for (std::size_t i = 0; i < d.size(); ++i) {
            if (d[i] >= 0) {
                slot[i] = static_cast<int>(m_marker[static_cast<std::size_t>(d[i])]);
            }
        }
    }
}

inline void SparseSystem::merge_unkept() {
    const auto n = static_cast<std::size_t>(m_n);
    incidence(m_kept, blocks());
    m_marker.assign(n, -1);
    m_rows.clear();
    m_outer.assign(n + 1, 0);
    m_kept_position.resize(m_kept_rows.size());
    for (std::size_t j = 0; j < n; ++j) {
        const auto col_start = m_rows.size();
        const auto ks = static_cast<std::size_t>(m_kept_outer[j]);
        const auto ke = static_cast<std::size_t>(m_kept_outer[j + 1]);
        if (m_col_count[j] == m_col_count[j + 1]) {
            const auto from = m_kept_rows.begin() + static_cast<std::ptrdiff_t>(ks);
            m_rows.insert(m_rows.end(), from, from + static_cast<std::ptrdiff_t>(ke - ks));
            const auto at = m_kept_position.begin() + static_cast<std::ptrdiff_t>(ks);
            std::iota(at, at + static_cast<std::ptrdiff_t>(ke - ks), static_cast<int>(col_start));
        } else {
            for (std::size_t s = ks; s < ke; ++s) {
                m_marker[static_cast<std::size_t>(m_kept_rows[s])] = static_cast<Index>(j);
                m_rows.push_back(m_kept_rows[s]);
            }
            gather_rows(j, m_rows);
            std::sort(m_rows.begin() + static_cast<std::ptrdiff_t>(col_start), m_rows.end());
            // Both sorted: each kept row's place in the merged column.
            auto at = col_start;
            for (std::size_t s = ks; s < ke; ++s) {
                while (m_rows[at] != m_kept_rows[s]) {
                    ++at;
                }
                m_kept_position[s] = static_cast<int>(at++);
            }
        }
        m_outer[j + 1] = static_cast<int>(m_rows.size());
    }
    slot_layout();
    m_slots.resize(static_cast<std::size_t>(m_slot_start.back()));
    for (std::size_t t = 0; t < m_kept_slots.size(); ++t) {
        const int k = m_kept_slots[t];
        m_slots[t] = k >= 0 ? m_kept_position[static_cast<std::size_t>(k)] : -1;
    }
    std::fill(
        m_slots.begin() + static_cast<std::ptrdiff_t>(m_kept_slots.size()), m_slots.end(), -1);
    for (std::size_t j = 0; j < n; ++j) {
        if (m_col_count[j] == m_col_count[j + 1]) {
            continue;
        }
        for (int s = m_outer[j]; s < m_outer[j + 1]; ++s) {
            m_marker[static_cast<std::size_t>(m_rows[static_cast<std::size_t>(s)])] = s;
        }
        fill_slots(j, m_slots.data());
    }
}

inline bool SparseSystem::place_unkept() {
    slot_layout();
    m_slots.resize(static_cast<std::size_t>(m_slot_start.back()));
    m_memory.begin();
    for (Index b = m_kept; b < blocks(); ++b) {
        int* slot = m_slots.data() + m_slot_start[static_cast<std::size_t>(b)];
        if (!m_memory.place(block(b), m_outer.data(), m_rows.data(), slot)) {
            return false;
        }
    }
    return !(
        static_cast<double>(m_rows.size())
        > (1 + m_slack) * static_cast<double>(m_memory.exact_entries()));
}

inline void SparseSystem::widen_to_previous() {
    detail::pattern_union(
        m_outer, m_rows, m_prev_outer, m_prev_rows, m_union_outer, m_union_rows, m_union_position);
    if (static_cast<double>(m_union_rows.size())
        > (1 + m_slack) * static_cast<double>(m_rows.size())) {
        return;
    }
    for (int& s : m_slots) {
        if (s >= 0) {
            s = m_union_position[static_cast<std::size_t>(s)];
        }
    }
    m_outer.swap(m_union_outer);
    m_rows.swap(m_union_rows);
}

} // namespace tangle::assembly
