#pragma once
/// @file
/// @brief Sparse LU factorisation without row exchanges on the symmetric pattern of A + A^T,
/// for the nearly symmetric tangents of fibre networks with friction.

#include <tangle/core/parallel.hpp>
#include <tangle/solver/concepts.hpp>

#include <Eigen/OrderingMethods>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

namespace tangle::solver {

/// A = P^T L D U P with P a fill-reducing permutation (approximate minimum degree on the
/// pattern of A + A^T, then the postorder of its elimination tree), L unit lower and U unit
/// upper triangular with the same pattern (that of the Cholesky factor of the symmetric
/// pattern), D diagonal: no row exchanges, so the factors keep the pattern of a symmetric
/// factorisation.
///
/// The tangent of a fibre network with friction is unsymmetric only through the slipping
/// contacts (its skew part is about 1e-3 of it on the paper sample) and has a symmetric
/// pattern; Eigen's SparseLU orders its columns for the pattern of A^T A and pivots by rows,
/// which on the paper sample at 85 % compression (16634 unknowns, 1.4e6 entries) gives factors
/// of 6.4e6 entries where this one has 2 x 1.3e6.
///
/// The factorisation is supernodal and left-looking: consecutive columns of L with nested
/// patterns (fundamental supernodes: the 9 unknowns of a beam node and their runs along a
/// fibre) are stored as dense blocks, an L block and a U^T block with the same rows, and each
/// supernode gathers the updates of those below it as dense matrix products (Eigen's GEMM)
/// before its diagonal block is factorised and its off-diagonal blocks solved for (as in
/// CHOLMOD: Y. Chen, T. A. Davis, W. W. Hager and S. Rajamanickam, ACM TOMS 35(3), 2008, with
/// two factors). On the paper sample's tangent at 85 %: 1245 supernodes, 3.6e8 flops,
/// factorised in 38 ms on one core where a column-by-column up-looking LDU (Davis's LDL,
/// ACM TOMS 31(4), 2005, with two factors) took 127-146 ms.
///
/// Without row exchanges a pivot can vanish: one with |d_k| <= pivot_tolerance x s_k, s_k the
/// largest entry of row and column k of A, is replaced by pivot_tolerance x s_k with its sign
/// (static pivoting, as in SuperLU_DIST and PARDISO: X. S. Li and J. W. Demmel, SC 1998;
/// O. Schenk and K. Gaertner, FGCS 20, 2004), perturbed_pivots() counts them, and every solve is
/// refined against A: at most refinement_steps corrections while the relative residual is
/// above refinement_tolerance and each correction halves it. A solve whose residual stays
/// above sqrt(refinement_tolerance) after them sets info() to NumericalIssue (the matrix is
/// singular, or too ill-conditioned for this factorisation), as does an empty row and column.
/// solve() records its corrections (refinements()) and that outcome (info()), so it is not
/// const: one thread at a time per solver.
class SymmetricPatternLu {
  public:
    explicit SymmetricPatternLu(
        double pivot_tolerance = 1e-10,
        int refinement_steps = 3,
        double refinement_tolerance = 1e-12)
        : m_pivot_tolerance(pivot_tolerance), m_refinement_steps(refinement_steps),
          m_refinement_tolerance(refinement_tolerance) {}

    void analyzePattern(const SparseMatrix& a) {
        if (!a.isCompressed()) {
            SparseMatrix compressed = a;
            compressed.makeCompressed();
            analyzePattern(compressed);
            return;
        }
        const Index n = a.rows();
        m_n = n;
        m_analyzed = false;
        if (a.cols() != n) {
            m_info = Eigen::InvalidInput;
            return;
        }
        const auto nn = static_cast<std::size_t>(n);
        // Ordering on the pattern of A + A^T (Eigen's AMD symmetrises it), then the postorder
        // of its elimination tree, which keeps the fill and makes every supernode a range of
        // consecutive columns.
        Eigen::AMDOrdering<int> amd;
        Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> old_of_new;
        amd(a, old_of_new);
        m_new_of_old.assign(nn, 0);
        for (Index k = 0; k < n; ++k) {
            m_new_of_old[static_cast<std::size_t>(old_of_new.indices()[k])] = static_cast<int>(k);
        }
        symmetric_structure(a);
        elimination_tree();
        {
            const std::vector<int> post = postorder();
            std::vector<int> new_of_post(nn);
            for (std::size_t k = 0; k < nn; ++k) {
                new_of_post[static_cast<std::size_t>(post[k])] = static_cast<int>(k);
            }
            for (int& p : m_new_of_old) {
                p = new_of_post[static_cast<std::size_t>(p)];
            }
        }
        symmetric_structure(a);
        elimination_tree();
        column_counts();
        find_supernodes();
        schedule_subtrees();
        value_targets(a);
        m_a = a; // the pattern of the refinement's residuals; factorize() copies the values
        m_d.resize(n);
        m_analyzed = true;
        m_info = Eigen::Success;
    }

    void factorize(const SparseMatrix& a) {
        // The value targets of the analysis hold for the same pattern only; a different count of
        // entries is caught here, a different pattern with the same count is the caller's error.
        if (!m_analyzed || a.rows() != m_n || a.cols() != m_n
            || a.nonZeros() != static_cast<Index>(m_entry_source.size())) {
            m_info = Eigen::InvalidInput;
            return;
        }
        if (!a.isCompressed()) {
            SparseMatrix compressed = a;
            compressed.makeCompressed();
            factorize(compressed);
            return;
        }
        // The analysed pattern is kept (analyzePattern()): only the values are copied.
        std::copy(a.valuePtr(), a.valuePtr() + a.nonZeros(), m_a.valuePtr());
        m_info = factorize_without_exchanges(m_a) ? Eigen::Success : Eigen::NumericalIssue;
    }

    void compute(const SparseMatrix& a) {
        analyzePattern(a);
        if (m_info == Eigen::Success) {
            factorize(a);
        }
    }

    /// Success, or NumericalIssue after a factorisation with an empty row and column or a
    /// solve that refinement could not bring to sqrt(refinement_tolerance).
    Eigen::ComputationInfo info() const noexcept { return m_info; }

    /// x = A^-1 b, refined against A: corrections while the relative residual is above
    /// refinement_tolerance, at most refinement_steps, and only while each one at least halves
    /// the residual (the best x is returned). Where the factors are as accurate as the
    /// residual can tell, a correction gains nothing: on the paper sample's tangent at 86 %
    /// (17328 unknowns) the residual of a plain solve is 1.3e-12 and three corrections left it
    /// there, quadrupling the solve's time (5 to 21 ms).
    Vector solve(const Vector& b) {
        Vector x = solve_once(b);
        m_refinements = 0;
        const double bn = b.norm();
        if (!(bn > 0) || m_info != Eigen::Success) {
            return x;
        }
        Vector r = b - m_a * x;
        double rn = r.norm();
        while (rn > m_refinement_tolerance * bn && m_refinements < m_refinement_steps) {
            const Vector y = x + solve_once(r);
            Vector ry = b - m_a * y;
            const double ryn = ry.norm();
            ++m_refinements;
            if (!(ryn < rn)) {
                break; // no gain: keep x
            }
            const bool halved = ryn <= 0.5 * rn;
            x = y;
            r = std::move(ry);
            rn = ryn;
            if (!halved) {
                break;
            }
        }
        if (!(rn <= std::sqrt(m_refinement_tolerance) * bn)) {
            m_info = Eigen::NumericalIssue;
        }
        return x;
    }

    /// Corrections made by the last solve().
    int refinements() const noexcept { return m_refinements; }

    /// Entries of L and U (without their unit diagonals) and of D: those of the Cholesky
    /// factor of the symmetric pattern, twice, plus n.
    Index nonZeros() const {
        Index entries = 0;
        for (std::size_t s = 0; s + 1 < m_first.size(); ++s) {
            const Index w = m_first[s + 1] - m_first[s];
            const Index m = m_row_ptr[s + 1] - m_row_ptr[s];
            entries += m * w - w * (w + 1) / 2;
        }
        return 2 * entries + m_n;
    }

    /// Supernodes: ranges of consecutive columns of L with the same pattern below their
    /// diagonal block, factorised as dense blocks.
    Index supernodes() const noexcept {
        return m_first.empty() ? 0 : static_cast<Index>(m_first.size()) - 1;
    }

    /// Pivots of the last factorisation replaced by +-pivot_tolerance x their row and column's
    /// largest entry.
    int perturbed_pivots() const noexcept { return m_perturbed; }

    /// Independent subtrees of the analysed elimination tree, factorised on the threads.
    Index subtrees() const noexcept { return static_cast<Index>(m_subtree_root.size()); }
    /// Share of the factorisation's work (by its flop estimate) in the separators above the
    /// subtrees, factorised on one thread.
    double separator_share() const noexcept { return m_separator_share; }

  private:
    using Matrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic>;
    using Block = Eigen::Map<Matrix>;
    using ConstBlock = Eigen::Map<const Matrix>;

    static std::size_t at(int i) noexcept { return static_cast<std::size_t>(i); }

    /// The pattern of C + C^T, C = P A P^T, off the diagonal: rows i < k of column k (upper)
    /// and rows i > k of column k (lower), with repetitions where both C(i, k) and C(k, i) are
    /// entries.
    void symmetric_structure(const SparseMatrix& a) {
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

    /// Elimination tree of the symmetric pattern (Liu's algorithm with path compression, as in
    /// T. A. Davis, Direct Methods for Sparse Linear Systems, SIAM 2006, section 4.1).
    void elimination_tree() {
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

    /// post[k]: the column numbered k in a depth-first postorder of the elimination tree.
    std::vector<int> postorder() const {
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

    /// m_count[k]: entries of column k of L below the diagonal, from the row subtrees
    /// (Davis's ldl_symbolic).
    void column_counts() {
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

    /// Fundamental supernodes (column j joins j - 1's when it is j - 1's parent and only child
    /// and has its pattern less one row), their rows (the diagonal block's, then those below it,
    /// increasing) and the offsets of their dense blocks.
    void find_supernodes() {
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

    /// Position of row r in supernode s's rows.
    int position(std::size_t s, int r) const {
        const int f = m_first[s];
        const int l = m_first[s + 1];
        if (r < l) {
            return r - f;
        }
        const auto begin = m_rows.begin() + m_row_ptr[s] + (l - f);
        const auto end = m_rows.begin() + m_row_ptr[s + 1];
        return (l - f) + static_cast<int>(std::lower_bound(begin, end, r) - begin);
    }

    /// Where the entries of A go in the blocks, supernode by supernode (each supernode's blocks
    /// are filled just before it is factorised, while they are in cache). Entry C(r, c), r >= c or
    /// both in one supernode, goes to the L block (its column-major m x w array) of c's supernode;
    /// C(r, c) with r < c and c past r's supernode goes to the U^T block of r's supernode, at row
    /// c, column r.
    void value_targets(const SparseMatrix& a) {
        const std::size_t ns = m_first.size() - 1;
        const auto entries = static_cast<std::size_t>(a.nonZeros());
        const std::size_t u_base = m_l_offset.back();
        std::vector<std::size_t> target(entries);
        std::vector<int> owner(entries);
        m_entry_ptr.assign(ns + 1, 0);
        for (Index c = 0; c < a.outerSize(); ++c) {
            const int pc = m_new_of_old[static_cast<std::size_t>(c)];
            for (SparseMatrix::InnerIterator it(a, c); it; ++it) {
                const int pr = m_new_of_old[static_cast<std::size_t>(it.row())];
                const auto e = static_cast<std::size_t>(&it.value() - a.valuePtr());
                const auto sr = at(m_super[at(pr)]);
                const auto sc = at(m_super[at(pc)]);
                if (pr >= pc || sr == sc) {
                    const auto m = static_cast<std::size_t>(m_row_ptr[sc + 1] - m_row_ptr[sc]);
                    target[e] = m_l_offset[sc] + at(pc - m_first[sc]) * m + at(position(sc, pr));
                    owner[e] = static_cast<int>(sc);
                } else {
                    const auto m = static_cast<std::size_t>(m_row_ptr[sr + 1] - m_row_ptr[sr]);
                    target[e] =
                        u_base + m_l_offset[sr] + at(pr - m_first[sr]) * m + at(position(sr, pc));
                    owner[e] = static_cast<int>(sr);
                }
                ++m_entry_ptr[at(owner[e]) + 1];
            }
        }
        for (std::size_t t = 0; t < ns; ++t) {
            m_entry_ptr[t + 1] += m_entry_ptr[t];
        }
        std::vector<std::size_t> next(m_entry_ptr.begin(), m_entry_ptr.end() - 1);
        std::vector<std::size_t> order(entries);
        for (std::size_t e = 0; e < entries; ++e) {
            order[next[at(owner[e])]++] = e;
        }
        m_entry_target.resize(entries);
        m_entry_source.resize(entries);
        for (std::size_t p = 0; p < entries; ++p) {
            m_entry_target[p] = target[order[p]];
            m_entry_source[p] = order[p];
        }
    }

    /// The supernodal elimination tree cut into independent subtrees (factorised on the threads)
    /// and the separators above them (factorised after, in postorder): the heaviest subtree is
    /// replaced by its children, its root becoming a separator, until none holds more than a
    /// 1/subtree_share of the work (the updates a supernode sends, m^2 w, and its own
    /// factorisation, w^3). The cut depends on the pattern alone, not on the threads: so do the
    /// order of the updates and the factors.
    void schedule_subtrees() {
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

    /// Work space of one thread of the factorisation.
    struct Workspace {
        std::vector<int> map;      ///< row -> position in the supernode being factorised
        std::vector<int> relative; ///< positions of an update's rows
        Matrix scaled, product;
        int perturbed = 0;
    };

    /// Left-looking supernodal factorisation: each supernode gathers the updates of the
    /// supernodes below it that reach its columns (linked lists as in CHOLMOD: Y. Chen,
    /// T. A. Davis, W. W. Hager and S. Rajamanickam, ACM TOMS 35(3), 2008), as dense products,
    /// then factorises its diagonal block and solves for its off-diagonal blocks. The subtrees
    /// of schedule_subtrees() go on the threads (parallel::for_each), each with lists of its
    /// own; the separators follow on the calling thread, with the subtrees' pending updates
    /// joined in the subtrees' order.
    bool factorize_without_exchanges(const SparseMatrix& a) {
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
            ok = factorize_supernode(ax, at(m_separators[k]), head, m_workspaces.front());
        }
        for (const auto& w : m_workspaces) {
            m_perturbed += w.perturbed;
        }
        return ok;
    }

    /// Supernode s: A's entries, the updates of the supernodes on its list (head[s]), then its
    /// diagonal block factorised and its off-diagonal blocks solved for; it then joins the list
    /// of the supernode its next rows fall in. False when a pivot is not finite or a row and
    /// column are empty.
    bool factorize_supernode(const double* ax, std::size_t s, int* head, Workspace& ws) {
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
            m_values[m_entry_target[p]] += ax[m_entry_source[p]];
        }
        // Updates from the supernodes whose next rows fall in this one's columns.
        int d = head[s];
        head[s] = -1;
        while (d != -1) {
            const auto dd = at(d);
            const int d_next = m_next[dd];
            const int fd = m_first[dd];
            const int wd = m_first[dd + 1] - fd;
            const int md = m_row_ptr[dd + 1] - m_row_ptr[dd];
            const int* rows_d = m_rows.data() + m_row_ptr[dd];
            const int p1 = m_next_row[dd];
            int p2 = p1;
            while (p2 < md && rows_d[p2] < f + w) {
                ++p2;
            }
            const int k = p2 - p1;
            const int r = md - p1;
            ConstBlock ld(m_values.data() + m_l_offset[dd], md, wd);
            ConstBlock ud(m_values.data() + u_base + m_l_offset[dd], md, wd);
            const auto dv = m_d.segment(fd, wd);
            // L part: C(rows_d[p1..], rows_d[p1..p2]) -= L_d D_d U_d.
            ws.scaled = ud.middleRows(p1, k) * dv.asDiagonal();
            ws.product.noalias() = ld.bottomRows(r) * ws.scaled.transpose();
            ws.relative.resize(at(r));
            for (int i = 0; i < r; ++i) {
                ws.relative[at(i)] = ws.map[at(rows_d[p1 + i])];
            }
            const int* relative = ws.relative.data();
            for (int c = 0; c < k; ++c) {
                double* column = ls.data() + static_cast<std::ptrdiff_t>(relative[c]) * m;
                const double* update = ws.product.data() + static_cast<std::ptrdiff_t>(c) * r;
                for (int i = 0; i < r; ++i) {
                    column[relative[i]] -= update[i];
                }
            }
            if (p2 < md) {
                // U part: C(rows_d[p1..p2], rows_d[p2..]) -= L_d D_d U_d, transposed.
                ws.scaled = ld.middleRows(p1, k) * dv.asDiagonal();
                ws.product.noalias() = ud.bottomRows(md - p2) * ws.scaled.transpose();
                const int below = md - p2;
                for (int c = 0; c < k; ++c) {
                    double* column = us.data() + static_cast<std::ptrdiff_t>(relative[c]) * m;
                    const double* update =
                        ws.product.data() + static_cast<std::ptrdiff_t>(c) * below;
                    for (int i = 0; i < below; ++i) {
                        column[relative[k + i]] -= update[i];
                    }
                }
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
            auto l21 = ls.bottomRows(m - w);
            diag.triangularView<Eigen::UnitUpper>().solveInPlace<Eigen::OnTheRight>(l21);
            l21 = l21 * inverse.asDiagonal();
            auto u21 = us.bottomRows(m - w);
            diag.triangularView<Eigen::UnitLower>().transpose().solveInPlace<Eigen::OnTheRight>(
                u21);
            u21 = u21 * inverse.asDiagonal();
            m_next_row[s] = w;
            const auto t = at(m_super[at(rows[w])]);
            m_next[s] = head[t];
            head[t] = static_cast<int>(s);
        }
        return true;
    }

    Vector solve_once(const Vector& b) const {
        const auto nn = static_cast<std::size_t>(m_n);
        const std::size_t ns = m_first.size() - 1;
        const std::size_t u_base = m_l_offset.back();
        Vector w(m_n);
        for (std::size_t r = 0; r < nn; ++r) {
            w[m_new_of_old[r]] = b[static_cast<Index>(r)];
        }
        Vector t;
        // L w = y, supernode by supernode.
        for (std::size_t s = 0; s < ns; ++s) {
            const int f = m_first[s];
            const int ws = m_first[s + 1] - f;
            const int m = m_row_ptr[s + 1] - m_row_ptr[s];
            ConstBlock ls(m_values.data() + m_l_offset[s], m, ws);
            auto x = w.segment(f, ws);
            ls.topRows(ws).triangularView<Eigen::UnitLower>().solveInPlace(x);
            if (m > ws) {
                t.noalias() = ls.bottomRows(m - ws) * x;
                const int* rows = m_rows.data() + m_row_ptr[s] + ws;
                for (int i = 0; i < m - ws; ++i) {
                    w[rows[i]] -= t[i];
                }
            }
        }
        w.array() /= m_d.array();
        // U w = ..., the off-diagonal rows of U being the columns of the U^T blocks.
        for (std::size_t s = ns; s-- > 0;) {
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
        }
        Vector x(m_n);
        for (std::size_t r = 0; r < nn; ++r) {
            x[static_cast<Index>(r)] = w[m_new_of_old[r]];
        }
        return x;
    }

    double m_pivot_tolerance;
    int m_refinement_steps;
    double m_refinement_tolerance;
    Index m_n = 0;
    bool m_analyzed = false;
    int m_perturbed = 0;
    int m_refinements = 0;
    Eigen::ComputationInfo m_info = Eigen::InvalidInput;
    SparseMatrix m_a;
    std::vector<int> m_new_of_old;
    std::vector<int> m_up_ptr, m_up_index, m_lo_ptr, m_lo_index;
    std::vector<int> m_parent, m_count, m_super, m_first, m_row_ptr, m_rows;
    std::vector<std::size_t> m_l_offset, m_entry_ptr, m_entry_target, m_entry_source;
    std::vector<double> m_values, m_scale, m_work;
    Vector m_d;
    // The factorisation's schedule (schedule_subtrees()) and work space.
    std::vector<int> m_subtree_root, m_subtree_first, m_subtree_order, m_separators;
    double m_separator_share = 0;
    std::vector<int> m_heads, m_next, m_next_row, m_tail;
    std::vector<char> m_subtree_ok;
    std::vector<Workspace> m_workspaces;
};

static_assert(LinearSolver<SymmetricPatternLu>);

} // namespace tangle::solver
