#pragma once
/// @file
/// @brief SymmetricPatternLu: the numeric factorisation (supernode by supernode, independent subtrees
/// on the threads) and the triangular solves.

#include <tangle/solver/symmetric_pattern_lu.hpp>

namespace tangle::solver {

inline bool SymmetricPatternLu::factorize_without_exchanges(const SparseMatrix& a) {
    const auto nn = static_cast<std::size_t>(m_n);
    const std::size_t ns = m_first.size() - 1;
    const double* ax = a.valuePtr();
    m_perturbed = 0;
    // Largest entry of each row and column of A, then of C = P A P^T.
    m_work.assign(nn, 0.0);
    const int* outer = a.outerIndexPtr();
    const int* inner = a.innerIndexPtr();
    for (Index c = 0; c < a.outerSize(); ++c) {
        const int begin = outer[c];
        const int end = outer[c + 1];
        if (end > begin) {
            const double column =
                Eigen::Map<const Vector>(ax + begin, end - begin).cwiseAbs().maxCoeff();
            double& own = m_work[static_cast<std::size_t>(c)];
            own = std::max(own, column);
        }
        for (int p = begin; p < end; ++p) {
            double& row = m_work[at(inner[p])];
            row = std::max(row, std::abs(ax[p]));
        }
    }
    m_scale.resize(nn);
    for (std::size_t r = 0; r < nn; ++r) {
        m_scale[at(m_new_of_old[r])] = m_work[r];
    }
    const std::size_t subtrees = m_subtree_root.size();
    m_next.assign(ns, -1);
    m_next_row.assign(ns, 0);
    m_heads.assign((subtrees + 1) * ns, -1); // one list head per supernode and subtree
    m_workspaces.resize(static_cast<std::size_t>(std::max(1, parallel::threads())));
    for (auto& w : m_workspaces) {
        w.map.resize(nn);
        w.perturbed = 0;
    }
    m_subtree_ok.assign(subtrees, 1);
    parallel::for_each(
        static_cast<Index>(subtrees),
        [&](Index k) {
            const auto i = at(m_subtree_order[static_cast<std::size_t>(k)]);
            Workspace& w = m_workspaces[static_cast<std::size_t>(parallel::thread_index())];
            int* head = m_heads.data() + (i + 1) * ns;
            for (int s = m_subtree_first[i]; s <= m_subtree_root[i]; ++s) {
                if (!factorize_supernode(ax, at(s), head, w)) {
                    m_subtree_ok[i] = 0;
                    return;
                }
            }
        },
        2);
    bool ok = std::find(m_subtree_ok.begin(), m_subtree_ok.end(), 0) == m_subtree_ok.end();
    // The separators' lists: the updates pending from each subtree, in the subtrees' order.
    int* head = m_heads.data();
    m_tail.assign(ns, -1);
    for (std::size_t i = 0; ok && i < subtrees; ++i) {
        const int* own = m_heads.data() + (i + 1) * ns;
        for (const int t : m_separators) {
            const int h = own[at(t)];
            if (h == -1) {
                continue;
            }
            if (head[at(t)] == -1) {
                head[at(t)] = h;
            } else {
                m_next[at(m_tail[at(t)])] = h;
            }
            int last = h;
            while (m_next[at(last)] != -1) {
                last = m_next[at(last)];
            }
            m_tail[at(t)] = last;
        }
    }
    for (std::size_t k = 0; ok && k < m_separators.size(); ++k) {
        ok = factorize_supernode(ax, at(m_separators[k]), head, m_workspaces.front(), true);
    }
    for (const auto& w : m_workspaces) {
        m_perturbed += w.perturbed;
    }
    return ok;
}

inline bool SymmetricPatternLu::factorize_supernode(
    const double* ax, std::size_t s, int* head, Workspace& ws, bool separator) {
    const std::size_t u_base = m_l_offset.back();
    const int f = m_first[s];
    const int w = m_first[s + 1] - f;
    const int m = m_row_ptr[s + 1] - m_row_ptr[s];
    const int* rows = m_rows.data() + m_row_ptr[s];
    for (int i = 0; i < m; ++i) {
        ws.map[at(rows[i])] = i;
    }
    Block ls(m_values.data() + m_l_offset[s], m, w);
    Block us(m_values.data() + u_base + m_l_offset[s], m, w);
    ls.setZero();
    us.setZero();
    for (std::size_t p = m_entry_ptr[s]; p < m_entry_ptr[s + 1]; ++p) {
        const EntryRun& run = m_entry_runs[p];
        double* target = m_values.data() + run.target;
        const double* source = ax + run.source;
        if (run.stride == 1) {
            for (int q = 0; q < run.length; ++q) {
                target[q] += source[q];
            }
        } else {
            for (int q = 0; q < run.length; ++q) {
                target[static_cast<std::ptrdiff_t>(q) * run.stride] += source[q];
            }
        }
    }
    // A separator wide enough is done in two halves (halved()).
    const bool halves = separator && w >= halves_width;
    // Updates from the supernodes whose next rows fall in this one's columns.
    int d = halves ? -1 : head[s];
    if (halves) {
        update_in_halves(s, head, ws);
    }
    head[s] = -1;
    while (d != -1) {
        const auto dd = at(d);
        const int d_next = m_next[dd];
        const int md = m_row_ptr[dd + 1] - m_row_ptr[dd];
        const int* rows_d = m_rows.data() + m_row_ptr[dd];
        const int p1 = m_next_row[dd];
        int p2 = p1;
        while (p2 < md && rows_d[p2] < f + w) {
            ++p2;
        }
        apply_update(dd, p1, p1, p2, p2, ls, us, ws.map, ws);
        if (p2 < md) {
            m_next_row[dd] = p2;
            const auto t = at(m_super[at(rows_d[p2])]);
            m_next[dd] = head[t];
            head[t] = d;
        }
        d = d_next;
    }
    // The diagonal block: L11 D U11 in place, without exchanges.
    auto diag = ls.topRows(w);
    for (int j = 0; j < w; ++j) {
        double dj = diag(j, j);
        const double floor = m_pivot_tolerance * m_scale[at(f + j)];
        if (!std::isfinite(dj) || !(floor > 0)) {
            // A non-finite entry, or an empty row and column: singular.
            return false;
        }
        if (!(std::abs(dj) > floor)) {
            dj = dj < 0 ? -floor : floor;
            ++ws.perturbed;
        }
        m_d[f + j] = dj;
        const int rest = w - j - 1;
        if (rest > 0) {
            diag.col(j).tail(rest) /= dj;
            // diag(j, j+1..) is U's row times dj: the update uses it before scaling.
            diag.bottomRightCorner(rest, rest).noalias() -=
                diag.col(j).tail(rest) * diag.row(j).tail(rest);
            diag.row(j).tail(rest) /= dj;
        }
    }
    if (m > w) {
        const Vector inverse = m_d.segment(f, w).cwiseInverse();
        // The rows below the diagonal block, from @p first, @p count of them.
        auto solve_rows = [&](int first, int count) {
            auto l21 = ls.middleRows(w + first, count);
            diag.triangularView<Eigen::UnitUpper>().solveInPlace<Eigen::OnTheRight>(l21);
            l21 = l21 * inverse.asDiagonal();
            auto u21 = us.middleRows(w + first, count);
            diag.triangularView<Eigen::UnitLower>().transpose().solveInPlace<Eigen::OnTheRight>(
                u21);
            u21 = u21 * inverse.asDiagonal();
        };
        if (halves) {
            const int upper = (m - w) / 2;
            halved([&](int h, Workspace&) {
                if (h == 0) {
                    solve_rows(0, upper);
                } else {
                    solve_rows(upper, m - w - upper);
                }
            });
        } else {
            solve_rows(0, m - w);
        }
        m_next_row[s] = w;
        const auto t = at(m_super[at(rows[w])]);
        m_next[s] = head[t];
        head[t] = static_cast<int>(s);
    }
    return true;
}

inline void SymmetricPatternLu::apply_update(
    std::size_t dd,
    int p1,
    int c0,
    int c1,
    int p2,
    Block& ls,
    Block& us,
    const std::vector<int>& map,
    Workspace& own) {
    const std::size_t u_base = m_l_offset.back();
    const auto m = static_cast<std::ptrdiff_t>(ls.rows());
    const int fd = m_first[dd];
    const int wd = m_first[dd + 1] - fd;
    const int md = m_row_ptr[dd + 1] - m_row_ptr[dd];
    const int* rows_d = m_rows.data() + m_row_ptr[dd];
    const int k = c1 - c0;
    const int r = md - p1;
    ConstBlock ld(m_values.data() + m_l_offset[dd], md, wd);
    ConstBlock ud(m_values.data() + u_base + m_l_offset[dd], md, wd);
    const auto dv = m_d.segment(fd, wd);
    own.relative.resize(at(r));
    for (int i = 0; i < r; ++i) {
        own.relative[at(i)] = map[at(rows_d[p1 + i])];
    }
    const int* relative = own.relative.data();
    const int* columns = relative + (c0 - p1);
    // L part: C(rows_d[p1..], rows_d[c0..c1]) -= L_d D_d U_d.
    Block scaled = own.scaled.view(k, wd);
    scaled.noalias() = ud.middleRows(c0, k) * dv.asDiagonal();
    Block product = own.product.view(r, k);
    product.noalias() = ld.bottomRows(r) * scaled.transpose();
    for (int c = 0; c < k; ++c) {
        double* column = ls.data() + static_cast<std::ptrdiff_t>(columns[c]) * m;
        const double* update = product.data() + static_cast<std::ptrdiff_t>(c) * r;
        for (int i = 0; i < r; ++i) {
            column[relative[i]] -= update[i];
        }
    }
    if (p2 < md) {
        // U part: C(rows_d[c0..c1], rows_d[p2..]) -= L_d D_d U_d, transposed.
        const int below = md - p2;
        const int* rows_below = relative + (p2 - p1);
        scaled.noalias() = ld.middleRows(c0, k) * dv.asDiagonal();
        Block product_u = own.product.view(below, k);
        product_u.noalias() = ud.bottomRows(below) * scaled.transpose();
        for (int c = 0; c < k; ++c) {
            double* column = us.data() + static_cast<std::ptrdiff_t>(columns[c]) * m;
            const double* update = product_u.data() + static_cast<std::ptrdiff_t>(c) * below;
            for (int i = 0; i < below; ++i) {
                column[rows_below[i]] -= update[i];
            }
        }
    }
}

inline void SymmetricPatternLu::update_in_halves(std::size_t s, int* head, Workspace& ws) {
    const std::size_t u_base = m_l_offset.back();
    const int f = m_first[s];
    const int w = m_first[s + 1] - f;
    const int m = m_row_ptr[s + 1] - m_row_ptr[s];
    const int middle = f + w / 2; // the second half's first column
    // The list in its order, with where each update's rows enter and leave the two halves.
    m_pending.clear();
    for (int d = head[s]; d != -1; d = m_next[at(d)]) {
        const auto dd = at(d);
        const int md = m_row_ptr[dd + 1] - m_row_ptr[dd];
        const int* rows_d = m_rows.data() + m_row_ptr[dd];
        Pending u{d, m_next_row[dd], 0, 0};
        u.p_middle = u.p1;
        while (u.p_middle < md && rows_d[u.p_middle] < middle) {
            ++u.p_middle;
        }
        u.p2 = u.p_middle;
        while (u.p2 < md && rows_d[u.p2] < f + w) {
            ++u.p2;
        }
        m_pending.push_back(u);
    }
    Block ls(m_values.data() + m_l_offset[s], m, w);
    Block us(m_values.data() + u_base + m_l_offset[s], m, w);
    halved([&](int h, Workspace& own) {
        for (const Pending& u : m_pending) {
            const int c0 = h == 0 ? u.p1 : u.p_middle;
            const int c1 = h == 0 ? u.p_middle : u.p2;
            if (c1 > c0) {
                apply_update(at(u.d), u.p1, c0, c1, u.p2, ls, us, ws.map, own);
            }
        }
    });
    // Each update on to the list of the supernode its next rows fall in, in the list's order.
    for (const Pending& u : m_pending) {
        const auto dd = at(u.d);
        const int md = m_row_ptr[dd + 1] - m_row_ptr[dd];
        if (u.p2 < md) {
            m_next_row[dd] = u.p2;
            const auto t = at(m_super[at(m_rows[at(m_row_ptr[dd] + u.p2)])]);
            m_next[dd] = head[t];
            head[t] = u.d;
        }
    }
}

inline Vector SymmetricPatternLu::solve_once(const Vector& b) const {
    const auto nn = static_cast<std::size_t>(m_n);
    const std::size_t u_base = m_l_offset.back();
    Vector w(m_n);
    for (std::size_t r = 0; r < nn; ++r) {
        w[m_new_of_old[r]] = b[static_cast<Index>(r)];
    }
    // L w = y, supernode s's columns solved, its rows below them updated: into w, or, for a
    // subtree's update of a row outside it, into that row's sum for the subtree (added to w
    // after the subtrees, in their order).
    const std::size_t subtrees = m_subtree_root.size();
    m_solve_sums.assign(static_cast<std::size_t>(m_sum_first.back()), 0.0);
    // The heaviest subtrees first on the threads, in their order on one (the subtrees write
    // apart: the same bits either way).
    const bool threaded = parallel::threads() > 1 && subtrees >= 2;
    auto subtree = [&](Index k) {
        return threaded ? at(m_subtree_order[static_cast<std::size_t>(k)])
                        : static_cast<std::size_t>(k);
    };
    auto forward = [&](std::size_t s, Vector& t) {
        const int f = m_first[s];
        const int ws = m_first[s + 1] - f;
        const int m = m_row_ptr[s + 1] - m_row_ptr[s];
        ConstBlock ls(m_values.data() + m_l_offset[s], m, ws);
        auto x = w.segment(f, ws);
        ls.topRows(ws).triangularView<Eigen::UnitLower>().solveInPlace(x);
        if (m > ws) {
            t.noalias() = ls.bottomRows(m - ws) * x;
            const auto below = static_cast<std::size_t>(m_row_ptr[s]) + at(ws);
            const int* rows = m_rows.data() + below;
            const int* sum = m_row_sum.data() + below;
            for (int i = 0; i < m - ws; ++i) {
                if (sum[i] < 0) {
                    w[rows[i]] -= t[i];
                } else {
                    m_solve_sums[at(sum[i])] -= t[i];
                }
            }
        }
    };
    parallel::for_each(
        static_cast<Index>(subtrees),
        [&](Index k) {
            const auto i = subtree(k);
            Vector t;
            for (int s = m_subtree_first[i]; s <= m_subtree_root[i]; ++s) {
                forward(at(s), t);
            }
        },
        2, 1);
    for (std::size_t i = 0; i < subtrees; ++i) {
        const auto root = at(m_subtree_root[i]);
        const int w_root = m_first[root + 1] - m_first[root];
        const int* rows = m_rows.data() + m_row_ptr[root] + w_root;
        const double* sums = m_solve_sums.data() + m_sum_first[i];
        for (int p = 0; p < m_sum_first[i + 1] - m_sum_first[i]; ++p) {
            w[rows[p]] += sums[p];
        }
    }
    {
        Vector t;
        for (const int s : m_separators) {
            forward(at(s), t);
        }
    }
    w.array() /= m_d.array();
    // U w = ..., the off-diagonal rows of U being the columns of the U^T blocks: the separators
    // first (their rows are separators' too), then the subtrees on the threads (each reads
    // rows of its own and of the separators, and writes its own).
    auto backward = [&](std::size_t s, Vector& t) {
        const int f = m_first[s];
        const int ws = m_first[s + 1] - f;
        const int m = m_row_ptr[s + 1] - m_row_ptr[s];
        ConstBlock ls(m_values.data() + m_l_offset[s], m, ws);
        ConstBlock us(m_values.data() + u_base + m_l_offset[s], m, ws);
        auto x = w.segment(f, ws);
        if (m > ws) {
            t.resize(m - ws);
            const int* rows = m_rows.data() + m_row_ptr[s] + ws;
            for (int i = 0; i < m - ws; ++i) {
                t[i] = w[rows[i]];
            }
            x.noalias() -= us.bottomRows(m - ws).transpose() * t;
        }
        ls.topRows(ws).triangularView<Eigen::UnitUpper>().solveInPlace(x);
    };
    {
        Vector t;
        for (std::size_t k = m_separators.size(); k-- > 0;) {
            backward(at(m_separators[k]), t);
        }
    }
    parallel::for_each(
        static_cast<Index>(subtrees),
        [&](Index k) {
            const auto i = subtree(k);
            Vector t;
            for (int s = m_subtree_root[i]; s >= m_subtree_first[i]; --s) {
                backward(at(s), t);
            }
        },
        2, 1);
    Vector x(m_n);
    for (std::size_t r = 0; r < nn; ++r) {
        x[static_cast<Index>(r)] = w[m_new_of_old[r]];
    }
    return x;
}

} // namespace tangle::solver
