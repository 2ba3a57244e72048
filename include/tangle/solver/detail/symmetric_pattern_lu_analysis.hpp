#pragma once
/// @file
/// @brief SymmetricPatternLu: the symbolic analysis on the compressed graph (the groups of
/// columns, their graph, its ordering, elimination tree and postorder, the column counts, the
/// supernodes, the value targets, the schedule of independent subtrees).

#include <tangle/core/error.hpp>
#include <tangle/solver/symmetric_pattern_lu.hpp>

#include <stdexcept>

namespace tangle::solver {

inline void SymmetricPatternLu::find_groups(const SparseMatrix& a) {
    const int n = static_cast<int>(m_n);
    const int* op = a.outerIndexPtr();
    const int* ip = a.innerIndexPtr();
    // joins[j]: column j is in column j - 1's group (the same rows, j among those of the
    // group's first column, as are the group's other columns by induction).
    std::vector<char> joins(at(n), 0);
    m_sorted = true;
    for (int j = 0; j < n && m_sorted; ++j) {
        for (int p = op[j] + 1; p < op[j + 1]; ++p) {
            m_sorted = m_sorted && ip[p - 1] < ip[p];
        }
    }
    std::vector<int> in_first(at(n), -1); // in_first[r] == f: row r is in column f
    int first = 0;
    auto start = [&](int j) {
        first = j;
        for (int p = op[j]; p < op[j + 1]; ++p) {
            in_first[at(ip[p])] = j;
        }
    };
    if (n > 0) {
        start(0);
    }
    for (int j = 1; j < n; ++j) {
        const bool same = in_first[at(first)] == first && in_first[at(j)] == first
                          && op[j + 1] - op[j] == op[j] - op[j - 1]
                          && std::equal(ip + op[j], ip + op[j + 1], ip + op[j - 1]);
        if (same) {
            joins[at(j)] = 1;
        } else {
            start(j);
        }
    }
    m_group_of.resize(at(n));
    std::vector<int> count(at(n), 0), stamp(at(n), -1), touched;
    for (;;) {
        m_group_first.clear();
        for (int j = 0; j < n; ++j) {
            if (j == 0 || joins[at(j)] == 0) {
                m_group_first.push_back(j);
            }
            m_group_of[at(j)] = static_cast<int>(m_group_first.size()) - 1;
        }
        m_group_first.push_back(n);
        m_groups = static_cast<int>(m_group_first.size()) - 1;
        // Each group's rows: every block of its columns (one column tells, they are the same)
        // full or empty; a group whose rows are partly in a column is split.
        bool split = false;
        std::fill(stamp.begin(), stamp.end(), -1);
        for (int g = 0; g < m_groups; ++g) {
            const int c = m_group_first[at(g)];
            touched.clear();
            for (int p = op[c]; p < op[c + 1]; ++p) {
                const int h = m_group_of[at(ip[p])];
                if (stamp[at(h)] != g) {
                    stamp[at(h)] = g;
                    count[at(h)] = 0;
                    touched.push_back(h);
                }
                ++count[at(h)];
            }
            for (const int h : touched) {
                const int f = m_group_first[at(h)];
                const int l = m_group_first[at(h) + 1];
                if (count[at(h)] != l - f) {
                    std::fill(joins.begin() + f + 1, joins.begin() + l, 0);
                    split = split || l - f > 1;
                }
            }
        }
        if (!split) {
            break;
        }
    }
}

inline void SymmetricPatternLu::group_graph(const SparseMatrix& a) {
    const auto ng = at(m_groups);
    const int* op = a.outerIndexPtr();
    const int* ip = a.innerIndexPtr();
    // B's blocks (h, g), h != g, from each group's first column, entered both ways.
    std::vector<int> ptr(ng + 1, 0), stamp(ng, -1);
    for (std::size_t g = 0; g < ng; ++g) {
        const int c = m_group_first[g];
        for (int p = op[c]; p < op[c + 1]; ++p) {
            const int h = m_group_of[at(ip[p])];
            if (at(h) != g && stamp[at(h)] != static_cast<int>(g)) {
                stamp[at(h)] = static_cast<int>(g);
                ++ptr[at(h) + 1];
                ++ptr[g + 1];
            }
        }
    }
    for (std::size_t g = 0; g < ng; ++g) {
        ptr[g + 1] += ptr[g];
    }
    std::vector<int> index(at(ptr[ng]));
    std::vector<int> next(ptr.begin(), ptr.end() - 1);
    std::fill(stamp.begin(), stamp.end(), -1);
    for (std::size_t g = 0; g < ng; ++g) {
        const int c = m_group_first[g];
        for (int p = op[c]; p < op[c + 1]; ++p) {
            const int h = m_group_of[at(ip[p])];
            if (at(h) != g && stamp[at(h)] != static_cast<int>(g)) {
                stamp[at(h)] = static_cast<int>(g);
                index[at(next[at(h)]++)] = static_cast<int>(g);
                index[at(next[g]++)] = h;
            }
        }
    }
    // Sorted, each neighbour once (a block and its transpose both in B give it twice).
    m_graph_ptr.assign(ng + 1, 0);
    m_graph_index.clear();
    m_graph_index.reserve(index.size());
    for (std::size_t g = 0; g < ng; ++g) {
        const auto begin = index.begin() + ptr[g];
        const auto end = index.begin() + ptr[g + 1];
        std::sort(begin, end);
        m_graph_index.insert(m_graph_index.end(), begin, std::unique(begin, end));
        m_graph_ptr[g + 1] = static_cast<int>(m_graph_index.size());
    }
}

inline void SymmetricPatternLu::group_structure() {
    const auto ng = at(m_groups);
    m_up_ptr.assign(ng + 1, 0);
    m_lo_ptr.assign(ng + 1, 0);
    for (std::size_t g = 0; g < ng; ++g) {
        const int pg = m_label[g];
        for (int p = m_graph_ptr[g]; p < m_graph_ptr[g + 1]; ++p) {
            ++(m_label[at(m_graph_index[at(p)])] < pg ? m_up_ptr : m_lo_ptr)[at(pg) + 1];
        }
    }
    for (std::size_t k = 0; k < ng; ++k) {
        m_up_ptr[k + 1] += m_up_ptr[k];
        m_lo_ptr[k + 1] += m_lo_ptr[k];
    }
    m_up_index.resize(at(m_up_ptr[ng]));
    m_lo_index.resize(at(m_lo_ptr[ng]));
    std::vector<int> up_next(m_up_ptr.begin(), m_up_ptr.end() - 1);
    std::vector<int> lo_next(m_lo_ptr.begin(), m_lo_ptr.end() - 1);
    for (std::size_t g = 0; g < ng; ++g) {
        const int pg = m_label[g];
        for (int p = m_graph_ptr[g]; p < m_graph_ptr[g + 1]; ++p) {
            const int ph = m_label[at(m_graph_index[at(p)])];
            if (ph < pg) {
                m_up_index[at(up_next[at(pg)]++)] = ph;
            } else {
                m_lo_index[at(lo_next[at(pg)]++)] = ph;
            }
        }
    }
}

inline void SymmetricPatternLu::order_groups() {
    const auto ng = at(m_groups);
    {
        // Eigen's AMD wants the diagonal (without it, its orderings of these graphs fill four
        // times as much).
        SparseMatrix graph(m_groups, m_groups);
        graph.resizeNonZeros(static_cast<Index>(m_graph_index.size() + ng));
        int* outer = graph.outerIndexPtr();
        int* inner = graph.innerIndexPtr();
        int q = 0;
        for (std::size_t g = 0; g < ng; ++g) {
            outer[g] = q;
            bool diagonal = false;
            for (int p = m_graph_ptr[g]; p < m_graph_ptr[g + 1]; ++p) {
                if (!diagonal && m_graph_index[at(p)] > static_cast<int>(g)) {
                    inner[q++] = static_cast<int>(g);
                    diagonal = true;
                }
                inner[q++] = m_graph_index[at(p)];
            }
            if (!diagonal) {
                inner[q++] = static_cast<int>(g);
            }
        }
        outer[ng] = q;
        std::fill(graph.valuePtr(), graph.valuePtr() + graph.nonZeros(), 1.0);
        Eigen::AMDOrdering<int> amd;
        Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> old_of_new;
        amd(graph, old_of_new);
        m_label.assign(ng, 0);
        for (std::size_t k = 0; k < ng; ++k) {
            m_label[at(old_of_new.indices()[static_cast<Index>(k)])] = static_cast<int>(k);
        }
    }
    group_structure();
    elimination_tree();
    // A postorder is a topological order of the tree: the elimination tree of the reordered
    // graph is the tree relabelled.
    const std::vector<int> post = postorder();
    std::vector<int> new_of_post(ng);
    for (std::size_t k = 0; k < ng; ++k) {
        new_of_post[at(post[k])] = static_cast<int>(k);
    }
    for (int& p : m_label) {
        p = new_of_post[at(p)];
    }
    std::vector<int> parent(ng, -1);
    for (std::size_t k = 0; k < ng; ++k) {
        if (m_parent[k] != -1) {
            parent[at(new_of_post[k])] = new_of_post[at(m_parent[k])];
        }
    }
    m_parent = std::move(parent);
    group_structure();
    m_size.assign(ng, 0);
    for (std::size_t g = 0; g < ng; ++g) {
        m_size[at(m_label[g])] = m_group_first[g + 1] - m_group_first[g];
    }
    m_offset.assign(ng + 1, 0);
    for (std::size_t k = 0; k < ng; ++k) {
        m_offset[k + 1] = m_offset[k] + m_size[k];
    }
    m_new_of_old.resize(static_cast<std::size_t>(m_n));
    for (std::size_t c = 0; c < m_new_of_old.size(); ++c) {
        const auto g = at(m_group_of[c]);
        m_new_of_old[c] = m_offset[at(m_label[g])] + (static_cast<int>(c) - m_group_first[g]);
    }
}

inline void SymmetricPatternLu::elimination_tree() {
    const auto ng = at(m_groups);
    m_parent.assign(ng, -1);
    std::vector<int> ancestor(ng, -1);
    for (int k = 0; k < m_groups; ++k) {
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
    const auto ng = at(m_groups);
    std::vector<int> head(ng, -1), next(ng, -1), stack, post;
    post.reserve(ng);
    for (std::size_t j = ng; j-- > 0;) {
        if (m_parent[j] != -1) {
            next[j] = head[at(m_parent[j])];
            head[at(m_parent[j])] = static_cast<int>(j);
        }
    }
    for (std::size_t root = 0; root < ng; ++root) {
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
    const auto ng = at(m_groups);
    m_count.assign(ng, 0);
    std::vector<int> flag(ng, -1);
    for (int k = 0; k < m_groups; ++k) {
        flag[at(k)] = k;
        for (int p = m_up_ptr[at(k)]; p < m_up_ptr[at(k) + 1]; ++p) {
            for (int i = m_up_index[at(p)]; flag[at(i)] != k; i = m_parent[at(i)]) {
                m_count[at(i)] += m_size[at(k)];
                flag[at(i)] = k;
            }
        }
    }
}

inline void SymmetricPatternLu::find_supernodes() {
    const auto ng = at(m_groups);
    std::vector<int> children(ng, 0);
    for (std::size_t k = 0; k < ng; ++k) {
        if (m_parent[k] != -1) {
            ++children[at(m_parent[k])];
        }
    }
    // Supernodes as ranges of groups (first group of each, then ng) and the group of each.
    std::vector<int> first, super(ng, 0);
    for (std::size_t k = 0; k < ng; ++k) {
        const bool joins = k > 0 && m_parent[k - 1] == static_cast<int>(k) && children[k] == 1
                           && m_count[k - 1] == m_count[k] + m_size[k];
        if (!joins) {
            first.push_back(static_cast<int>(k));
        }
        super[k] = static_cast<int>(first.size()) - 1;
    }
    first.push_back(static_cast<int>(ng));
    const std::size_t ns = first.size() - 1;
    // Groups below each supernode's own: its groups' own neighbours and those of its children
    // supernodes, past its last group (the children come first in a postorder).
    std::vector<int> child_head(ns, -1), child_next(ns, -1);
    for (std::size_t s = ns; s-- > 0;) {
        const int parent = m_parent[at(first[s + 1] - 1)];
        if (parent != -1) {
            const auto t = at(super[at(parent)]);
            child_next[s] = child_head[t];
            child_head[t] = static_cast<int>(s);
        }
    }
    std::vector<int>& below_ptr = m_below_ptr;
    std::vector<int>& below = m_below;
    below_ptr.assign(ns + 1, 0);
    below.clear();
    std::vector<int> mark(ng, -1);
    for (std::size_t s = 0; s < ns; ++s) {
        const int l = first[s + 1];
        const auto start = below.size();
        auto add = [&](int g) {
            if (g >= l && mark[at(g)] != static_cast<int>(s)) {
                mark[at(g)] = static_cast<int>(s);
                below.push_back(g);
            }
        };
        for (int k = first[s]; k < l; ++k) {
            for (int p = m_lo_ptr[at(k)]; p < m_lo_ptr[at(k) + 1]; ++p) {
                add(m_lo_index[at(p)]);
            }
        }
        for (int t = child_head[s]; t != -1; t = child_next[at(t)]) {
            for (int p = below_ptr[at(t)]; p < below_ptr[at(t) + 1]; ++p) {
                add(below[at(p)]);
            }
        }
        std::sort(below.begin() + static_cast<std::ptrdiff_t>(start), below.end());
        below_ptr[s + 1] = static_cast<int>(below.size());
    }
    // The same at the level of the columns: a group is a range of them.
    const auto nn = static_cast<std::size_t>(m_n);
    m_first.resize(ns + 1);
    for (std::size_t s = 0; s <= ns; ++s) {
        m_first[s] = m_offset[at(first[s])];
    }
    m_super.resize(nn);
    for (std::size_t s = 0; s < ns; ++s) {
        std::fill(
            m_super.begin() + m_first[s], m_super.begin() + m_first[s + 1], static_cast<int>(s));
    }
    m_group_super = std::move(super);
    m_row_ptr.assign(ns + 1, 0);
    m_rows.clear();
    m_below_position.resize(below.size());
    for (std::size_t s = 0; s < ns; ++s) {
        for (int c = m_first[s]; c < m_first[s + 1]; ++c) {
            m_rows.push_back(c);
        }
        for (int p = below_ptr[s]; p < below_ptr[s + 1]; ++p) {
            const auto g = at(below[at(p)]);
            m_below_position[at(p)] = static_cast<int>(m_rows.size()) - m_row_ptr[s];
            for (int c = m_offset[g]; c < m_offset[g + 1]; ++c) {
                m_rows.push_back(c);
            }
        }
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

inline int SymmetricPatternLu::group_position(int h, std::size_t s) const {
    const int f = m_first[s];
    const int oh = m_offset[at(h)];
    if (oh >= f && oh < m_first[s + 1]) {
        return oh - f;
    }
    const auto begin = m_below.begin() + m_below_ptr[s];
    const auto end = m_below.begin() + m_below_ptr[s + 1];
    const auto it = std::lower_bound(begin, end, h);
    return m_below_position[at(static_cast<int>(it - m_below.begin()))];
}

inline void SymmetricPatternLu::value_targets(const SparseMatrix& a) {
    // Entry C(r, c) of the group block (h, g) (groups in the new order), r the i-th unknown of
    // h and c the j-th of g: when h >= g or both are in one supernode, it goes to the L block
    // of g's supernode sg, column c - first(sg), at row position(h, sg) + i; otherwise to the
    // U^T block of h's supernode sh, column r - first(sh), at row position(g, sh) + j. The
    // entries of a group block in one column are consecutive (rows sorted) and share their
    // owner and positions, so they are kept as one run (source, target, length, stride); the
    // runs are listed by owner, ascending within each.
    const std::size_t ns = m_first.size() - 1;
    const auto entries = static_cast<std::size_t>(a.nonZeros());
    const std::size_t u_base = m_l_offset.back();
    const int* op = a.outerIndexPtr();
    const int* ip = a.innerIndexPtr();
    auto owner = [&](int h, int g) {
        const int sh = m_group_super[at(h)];
        const int sg = m_group_super[at(g)];
        return h >= g || sh == sg ? sg : sh;
    };
    // A run: the entries of column c from p on in one group block, r = first + i, ...: with
    // sorted rows the rest of the block (full, find_groups()), otherwise the entry alone.
    auto run = [&](int p, int& gr, int& i) {
        gr = m_group_of[at(ip[p])];
        i = ip[p] - m_group_first[at(gr)];
        return m_sorted ? m_group_first[at(gr) + 1] - ip[p] : 1;
    };
    m_entry_ptr.assign(ns + 1, 0);
    for (Index c = 0; c < a.outerSize(); ++c) {
        const int g = m_label[at(m_group_of[static_cast<std::size_t>(c)])];
        for (int p = op[c], gr = 0, i = 0; p < op[c + 1];) {
            const int length = run(p, gr, i);
            ++m_entry_ptr[at(owner(m_label[at(gr)], g)) + 1];
            p += length;
        }
    }
    for (std::size_t t = 0; t < ns; ++t) {
        m_entry_ptr[t + 1] += m_entry_ptr[t];
    }
    m_entries = entries;
    m_entry_runs.resize(m_entry_ptr.back());
    std::vector<std::size_t> next(m_entry_ptr.begin(), m_entry_ptr.end() - 1);
    for (Index c = 0; c < a.outerSize(); ++c) {
        const auto gc = at(m_group_of[static_cast<std::size_t>(c)]);
        const int g = m_label[gc];
        const int j = static_cast<int>(c) - m_group_first[gc];
        const int pc = m_offset[at(g)] + j;
        const auto sg = at(m_group_super[at(g)]);
        const auto mg = static_cast<std::size_t>(m_row_ptr[sg + 1] - m_row_ptr[sg]);
        for (int p = op[c], gr = 0, i = 0; p < op[c + 1];) {
            const int length = run(p, gr, i);
            const int h = m_label[at(gr)];
            const auto own = at(owner(h, g));
            std::size_t base = 0; // the target of the block's unknown i = 0
            std::size_t stride = 1;
            if (own == sg) {
                base = m_l_offset[sg] + at(pc - m_first[sg]) * mg + at(group_position(h, sg));
            } else {
                stride = static_cast<std::size_t>(m_row_ptr[own + 1] - m_row_ptr[own]);
                base = u_base + m_l_offset[own] + at(m_offset[at(h)] - m_first[own]) * stride
                       + at(group_position(g, own) + j);
            }
            m_entry_runs[next[own]++] = {
                base + at(i) * stride, static_cast<std::size_t>(p), static_cast<int>(length),
                static_cast<int>(stride)};
            p += length;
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
    // The forward solve's sums (solve_once()): a subtree's updates of rows outside it go to rows
    // of its root's below the root's diagonal block (the structure of a column holds those of
    // its descendants beyond them), each to its own sum, subtree k's from m_sum_first[k].
    m_row_sum.assign(m_rows.size(), -1);
    m_sum_first.assign(roots.size() + 1, 0);
    std::vector<int> place(static_cast<std::size_t>(m_n), -1);
    for (std::size_t k = 0; k < roots.size(); ++k) {
        const auto root = at(roots[k]);
        const int w_root = m_first[root + 1] - m_first[root];
        const int* rows_root = m_rows.data() + m_row_ptr[root];
        const int m_root = m_row_ptr[root + 1] - m_row_ptr[root];
        for (int p = w_root; p < m_root; ++p) {
            place[at(rows_root[p])] = m_sum_first[k] + p - w_root;
        }
        for (int s = m_subtree_first[k]; s <= roots[k]; ++s) {
            const int w = m_first[at(s) + 1] - m_first[at(s)];
            for (int p = m_row_ptr[at(s)] + w; p < m_row_ptr[at(s) + 1]; ++p) {
                const int row = m_rows[at(p)];
                if (m_super[at(row)] > roots[k]) {
                    // The root's structure holds its descendants' beyond it (find_supernodes():
                    // a supernode's rows below take in its children's).
                    if (place[at(row)] < 0) {
                        throw std::logic_error(tangle::detail::concat(
                            "SymmetricPatternLu: row ", row, " of supernode ", s,
                            " is not among its subtree root's rows"));
                    }
                    m_row_sum[at(p)] = place[at(row)];
                }
            }
        }
        for (int p = w_root; p < m_root; ++p) {
            place[at(rows_root[p])] = -1;
        }
        m_sum_first[k + 1] = m_sum_first[k] + m_root - w_root;
    }
    m_separator_share = total > 0 ? top / total : 0.0;
}

} // namespace tangle::solver
