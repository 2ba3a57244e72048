#pragma once
/// @file
/// @brief SymmetricPatternLu: the symbolic analysis (the symmetric structure, the elimination tree and
/// its postorder, the column counts, the supernodes, the value targets, the schedule of
/// independent subtrees).

#include <tangle/solver/symmetric_pattern_lu.hpp>

namespace tangle::solver {

inline void SymmetricPatternLu::symmetric_structure(const SparseMatrix& a) {
    const auto nn = static_cast<std::size_t>(m_n);
    m_up_ptr.assign(nn + 1, 0);
    m_lo_ptr.assign(nn + 1, 0);
    for (Index c = 0; c < a.outerSize(); ++c) {
        const int pc = m_new_of_old[static_cast<std::size_t>(c)];
        for (SparseMatrix::InnerIterator it(a, c); it; ++it) {
            const int pr = m_new_of_old[static_cast<std::size_t>(it.row())];
            if (pr != pc) {
                ++m_up_ptr[at(std::max(pr, pc)) + 1];
                ++m_lo_ptr[at(std::min(pr, pc)) + 1];
            }
        }
    }
    for (std::size_t k = 0; k < nn; ++k) {
        m_up_ptr[k + 1] += m_up_ptr[k];
        m_lo_ptr[k + 1] += m_lo_ptr[k];
    }
    m_up_index.resize(at(m_up_ptr[nn]));
    m_lo_index.resize(at(m_lo_ptr[nn]));
    std::vector<int> up_next(m_up_ptr.begin(), m_up_ptr.end() - 1);
    std::vector<int> lo_next(m_lo_ptr.begin(), m_lo_ptr.end() - 1);
    for (Index c = 0; c < a.outerSize(); ++c) {
        const int pc = m_new_of_old[static_cast<std::size_t>(c)];
        for (SparseMatrix::InnerIterator it(a, c); it; ++it) {
            const int pr = m_new_of_old[static_cast<std::size_t>(it.row())];
            if (pr != pc) {
                const int lo = std::min(pr, pc);
                const int hi = std::max(pr, pc);
                m_up_index[at(up_next[at(hi)]++)] = lo;
                m_lo_index[at(lo_next[at(lo)]++)] = hi;
            }
        }
    }
}

inline void SymmetricPatternLu::elimination_tree() {
    const auto nn = static_cast<std::size_t>(m_n);
    m_parent.assign(nn, -1);
    std::vector<int> ancestor(nn, -1);
    for (int k = 0; k < static_cast<int>(m_n); ++k) {
        for (int p = m_up_ptr[at(k)]; p < m_up_ptr[at(k) + 1]; ++p) {
            for (int i = m_up_index[at(p)]; i != -1 && i < k;) {
                const int next = ancestor[at(i)];
                ancestor[at(i)] = k;
                if (next == -1) {
                    m_parent[at(i)] = k;
                }
                i = next;
            }
        }
    }
}

inline std::vector<int> SymmetricPatternLu::postorder() const {
    const auto nn = static_cast<std::size_t>(m_n);
    std::vector<int> head(nn, -1), next(nn, -1), stack, post;
    post.reserve(nn);
    for (std::size_t j = nn; j-- > 0;) {
        if (m_parent[j] != -1) {
            next[j] = head[at(m_parent[j])];
            head[at(m_parent[j])] = static_cast<int>(j);
        }
    }
    for (std::size_t root = 0; root < nn; ++root) {
        if (m_parent[root] != -1) {
            continue;
        }
        stack.push_back(static_cast<int>(root));
        while (!stack.empty()) {
            const int top = stack.back();
            const int child = head[at(top)];
            if (child == -1) {
                stack.pop_back();
                post.push_back(top);
            } else {
                head[at(top)] = next[at(child)];
                stack.push_back(child);
            }
        }
    }
    return post;
}

inline void SymmetricPatternLu::column_counts() {
    const auto nn = static_cast<std::size_t>(m_n);
    m_count.assign(nn, 0);
    std::vector<int> flag(nn, -1);
    for (int k = 0; k < static_cast<int>(m_n); ++k) {
        flag[at(k)] = k;
        for (int p = m_up_ptr[at(k)]; p < m_up_ptr[at(k) + 1]; ++p) {
            for (int i = m_up_index[at(p)]; flag[at(i)] != k; i = m_parent[at(i)]) {
                ++m_count[at(i)];
                flag[at(i)] = k;
            }
        }
    }
}

inline void SymmetricPatternLu::find_supernodes() {
    const auto nn = static_cast<std::size_t>(m_n);
    std::vector<int> children(nn, 0);
    for (std::size_t j = 0; j < nn; ++j) {
        if (m_parent[j] != -1) {
            ++children[at(m_parent[j])];
        }
    }
    m_first.clear();
    m_super.assign(nn, 0);
    for (std::size_t j = 0; j < nn; ++j) {
        const bool joins = j > 0 && m_parent[j - 1] == static_cast<int>(j) && children[j] == 1
                           && m_count[j - 1] == m_count[j] + 1;
        if (!joins) {
            m_first.push_back(static_cast<int>(j));
        }
        m_super[j] = static_cast<int>(m_first.size()) - 1;
    }
    m_first.push_back(static_cast<int>(nn));
    const std::size_t ns = m_first.size() - 1;
    // Rows below each supernode's diagonal block: its columns' own rows and those of its
    // children supernodes, past its last column (the children come first in a postorder).
    std::vector<int> child_head(ns, -1), child_next(ns, -1);
    for (std::size_t s = ns; s-- > 0;) {
        const int parent = m_parent[at(m_first[s + 1] - 1)];
        if (parent != -1) {
            const auto t = at(m_super[at(parent)]);
            child_next[s] = child_head[t];
            child_head[t] = static_cast<int>(s);
        }
    }
    m_row_ptr.assign(ns + 1, 0);
    m_rows.clear();
    std::vector<int> mark(nn, -1);
    for (std::size_t s = 0; s < ns; ++s) {
        const int f = m_first[s];
        const int l = m_first[s + 1];
        for (int c = f; c < l; ++c) {
            m_rows.push_back(c);
        }
        const auto below = m_rows.size();
        auto add = [&](int r) {
            if (r >= l && mark[at(r)] != static_cast<int>(s)) {
                mark[at(r)] = static_cast<int>(s);
                m_rows.push_back(r);
            }
        };
        for (int c = f; c < l; ++c) {
            for (int p = m_lo_ptr[at(c)]; p < m_lo_ptr[at(c) + 1]; ++p) {
                add(m_lo_index[at(p)]);
            }
        }
        for (int t = child_head[s]; t != -1; t = child_next[at(t)]) {
            for (int p = m_row_ptr[at(t)] + m_first[at(t) + 1] - m_first[at(t)];
                 p < m_row_ptr[at(t) + 1]; ++p) {
                add(m_rows[at(p)]);
            }
        }
        std::sort(m_rows.begin() + static_cast<std::ptrdiff_t>(below), m_rows.end());
        m_row_ptr[s + 1] = static_cast<int>(m_rows.size());
    }
    m_l_offset.assign(ns + 1, 0);
    for (std::size_t s = 0; s < ns; ++s) {
        const auto w = static_cast<std::size_t>(m_first[s + 1] - m_first[s]);
        const auto m = static_cast<std::size_t>(m_row_ptr[s + 1] - m_row_ptr[s]);
        m_l_offset[s + 1] = m_l_offset[s] + m * w;
    }
    m_values.resize(2 * m_l_offset[ns]);
}

inline void SymmetricPatternLu::value_targets(const SparseMatrix& a) {
    // Each entry is owned by the supernode whose block receives it; it is placed by its column
    // offset in that supernode and the position of its other index among the supernode's rows.
    // The entries are sorted by owner (ascending entry within each), then each supernode's rows
    // are scattered into a map once and its entries placed through it.
    const std::size_t ns = m_first.size() - 1;
    const auto entries = static_cast<std::size_t>(a.nonZeros());
    const std::size_t u_base = m_l_offset.back();
    std::vector<int> owner(entries);
    std::vector<int> other(entries); // the row (L block) or the column (U^T block) in the new order
    std::vector<int> column(entries); // the column offset in the owner, negative for U^T
    m_entry_ptr.assign(ns + 1, 0);
    for (Index c = 0; c < a.outerSize(); ++c) {
        const int pc = m_new_of_old[static_cast<std::size_t>(c)];
        for (SparseMatrix::InnerIterator it(a, c); it; ++it) {
            const int pr = m_new_of_old[static_cast<std::size_t>(it.row())];
            const auto e = static_cast<std::size_t>(&it.value() - a.valuePtr());
            const int sr = m_super[at(pr)];
            const int sc = m_super[at(pc)];
            if (pr >= pc || sr == sc) {
                owner[e] = sc;
                other[e] = pr;
                column[e] = pc - m_first[at(sc)];
            } else {
                owner[e] = sr;
                other[e] = pc;
                column[e] = -1 - (pr - m_first[at(sr)]);
            }
            ++m_entry_ptr[at(owner[e]) + 1];
        }
    }
    for (std::size_t t = 0; t < ns; ++t) {
        m_entry_ptr[t + 1] += m_entry_ptr[t];
    }
    m_entry_source.resize(entries);
    {
        std::vector<std::size_t> next(m_entry_ptr.begin(), m_entry_ptr.end() - 1);
        for (std::size_t e = 0; e < entries; ++e) {
            m_entry_source[next[at(owner[e])]++] = e;
        }
    }
    m_entry_target.resize(entries);
    std::vector<int> pos(static_cast<std::size_t>(m_n));
    for (std::size_t s = 0; s < ns; ++s) {
        const int f = m_first[s];
        const int l = m_first[s + 1];
        for (int r = f; r < l; ++r) {
            pos[at(r)] = r - f;
        }
        for (int p = m_row_ptr[s] + (l - f); p < m_row_ptr[s + 1]; ++p) {
            pos[at(m_rows[at(p)])] = p - m_row_ptr[s];
        }
        const auto m = static_cast<std::size_t>(m_row_ptr[s + 1] - m_row_ptr[s]);
        for (std::size_t k = m_entry_ptr[s]; k < m_entry_ptr[s + 1]; ++k) {
            const std::size_t e = m_entry_source[k];
            const int col = column[e];
            const auto where = at(pos[at(other[e])]);
            m_entry_target[k] = col >= 0 ? m_l_offset[s] + at(col) * m + where
                                         : u_base + m_l_offset[s] + at(-1 - col) * m + where;
        }
    }
}

inline void SymmetricPatternLu::schedule_subtrees() {
    constexpr double subtree_share = 24;
    const std::size_t ns = m_first.size() - 1;
    std::vector<int> parent(ns, -1);
    std::vector<double> cost(ns, 0.0);
    for (std::size_t s = 0; s < ns; ++s) {
        const int w = m_first[s + 1] - m_first[s];
        const int m = m_row_ptr[s + 1] - m_row_ptr[s];
        cost[s] = static_cast<double>(m) * m * w + static_cast<double>(w) * w * w;
        if (m > w) {
            parent[s] = m_super[at(m_rows[at(m_row_ptr[s] + w)])];
        }
    }
    // Subtree costs and first supernodes (children come before their parent).
    std::vector<double> subtree(cost);
    std::vector<int> first(ns);
    for (std::size_t s = 0; s < ns; ++s) {
        first[s] = static_cast<int>(s);
    }
    for (std::size_t s = 0; s < ns; ++s) {
        if (parent[s] != -1) {
            const auto t = at(parent[s]);
            subtree[t] += subtree[s];
            first[t] = std::min(first[t], first[s]);
        }
    }
    std::vector<int> child_head(ns, -1), child_next(ns, -1);
    double total = 0;
    std::vector<int> open; // the subtrees still to cut, as a max-heap on their cost
    for (std::size_t s = ns; s-- > 0;) {
        if (parent[s] == -1) {
            open.push_back(static_cast<int>(s));
            total += subtree[s];
        } else {
            child_next[s] = child_head[at(parent[s])];
            child_head[at(parent[s])] = static_cast<int>(s);
        }
    }
    auto lighter = [&](int x, int y) {
        return subtree[at(x)] < subtree[at(y)] || (subtree[at(x)] == subtree[at(y)] && x < y);
    };
    std::make_heap(open.begin(), open.end(), lighter);
    std::vector<char> separator(ns, 0);
    std::vector<int> roots;
    while (!open.empty() && subtree[at(open.front())] > total / subtree_share) {
        std::pop_heap(open.begin(), open.end(), lighter);
        const int s = open.back();
        open.pop_back();
        if (child_head[at(s)] == -1) {
            roots.push_back(s); // a heavy leaf stays whole
            continue;
        }
        separator[at(s)] = 1;
        for (int c = child_head[at(s)]; c != -1; c = child_next[at(c)]) {
            open.push_back(c);
            std::push_heap(open.begin(), open.end(), lighter);
        }
    }
    roots.insert(roots.end(), open.begin(), open.end());
    std::sort(roots.begin(), roots.end());
    m_subtree_root = roots;
    m_subtree_first.resize(roots.size());
    for (std::size_t k = 0; k < roots.size(); ++k) {
        m_subtree_first[k] = first[at(roots[k])];
    }
    // The heaviest first on the threads.
    m_subtree_order.resize(roots.size());
    for (std::size_t k = 0; k < roots.size(); ++k) {
        m_subtree_order[k] = static_cast<int>(k);
    }
    std::stable_sort(m_subtree_order.begin(), m_subtree_order.end(), [&](int x, int y) {
        return subtree[at(roots[at(x)])] > subtree[at(roots[at(y)])];
    });
    m_separators.clear();
    double top = 0;
    for (std::size_t s = 0; s < ns; ++s) {
        if (separator[s] != 0) {
            m_separators.push_back(static_cast<int>(s));
            top += cost[s];
        }
    }
    m_separator_share = total > 0 ? top / total : 0.0;
}

} // namespace tangle::solver
