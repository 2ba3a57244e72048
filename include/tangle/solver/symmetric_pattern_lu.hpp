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
/// The symbolic analysis runs on the compressed graph of A + A^T: consecutive columns with the
/// same pattern (the unknowns of a beam node) are one vertex, every block between two of them
/// full or empty (C. Ashcraft, SIAM J. Sci. Comput. 16(6), 1995); the ordering, the elimination
/// tree, the column counts and the supernodes come from that graph, nine times smaller than
/// A's, and only the placement of A's entries in the factors sees every entry. On network
/// tangents of 17010 unknowns and 0.5e6 entries (bench_linear_solve) it takes 1.8-2.6 ms
/// where the same analysis on the unknowns took 12-15 ms, with the same fill.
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
        // The analysis runs on the compressed graph: consecutive columns with the same pattern
        // (the unknowns of a beam node) are one vertex, and A's pattern is the blocks between
        // them (C. Ashcraft, SIAM J. Sci. Comput. 16(6), 1995). Ordering, elimination tree,
        // column counts and supernodes come from that graph; only the value targets see every
        // entry.
        find_groups(a);
        group_graph(a);
        order_groups();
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
            || a.nonZeros() != static_cast<Index>(m_entries)) {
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

    /// Vertices of the compressed graph the last analysis ran on: groups of consecutive columns
    /// of A with the same pattern (a beam node's unknowns), every block between two groups
    /// full or empty.
    Index groups() const noexcept { return m_groups; }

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
    /// subtrees, factorised after them, the wider ones in two halves on two threads.
    double separator_share() const noexcept { return m_separator_share; }
    /// Separators factorised in two halves (at least halves_width columns).
    Index halved_separators() const noexcept {
        return std::count_if(m_separators.begin(), m_separators.end(), [&](int t) {
            return m_first[at(t) + 1] - m_first[at(t)] >= halves_width;
        });
    }

  private:
    using Matrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic>;
    using Block = Eigen::Map<Matrix>;
    using ConstBlock = Eigen::Map<const Matrix>;

    static std::size_t at(int i) noexcept { return static_cast<std::size_t>(i); }

    /// Groups of consecutive columns of A with the same rows, holding their own diagonal block,
    /// whose rows also have the same pattern (every block of A between two groups full or
    /// empty): m_group_first (first column of each group, then n) and m_group_of (the group of
    /// each column). A group whose rows differ is split into single columns.
    void find_groups(const SparseMatrix& a);

    /// The pattern of B + B^T off the diagonal, B the pattern of A's blocks between groups
    /// (m_graph_ptr, m_graph_index: sorted neighbours of each group).
    void group_graph(const SparseMatrix& a);

    /// The groups' order: approximate minimum degree on the graph, then the postorder of its
    /// elimination tree (m_label: the position of each group; m_size, m_offset: the groups'
    /// sizes and first columns in that order; m_parent, and m_up / m_lo: the neighbours before
    /// and after each group, in that order; m_new_of_old for the columns).
    void order_groups();

    /// m_up / m_lo from the graph and m_label.
    void group_structure();

    /// Elimination tree of the graph in m_label's order (Liu's algorithm with path
    /// compression, as in T. A. Davis, Direct Methods for Sparse Linear Systems, SIAM 2006,
    /// section 4.1).
    void elimination_tree();

    /// post[k]: the group numbered k in a depth-first postorder of the elimination tree.
    std::vector<int> postorder() const;

    /// m_count[k]: the unknowns of the groups below group k in the factor's pattern (row
    /// subtrees, as Davis's ldl_symbolic, weighted by the groups' sizes).
    void column_counts();

    /// Fundamental supernodes (group k joins k - 1's when it is k - 1's parent and only child
    /// and has its pattern less its own unknowns; a group's own columns always form one), their
    /// rows (the diagonal block's, then those below it, increasing) and the offsets of their
    /// dense blocks.
    void find_supernodes();

    /// Where the entries of A go in the blocks, supernode by supernode (each supernode's blocks
    /// are filled just before it is factorised, while they are in cache). Entry C(r, c), r >= c or
    /// both in one supernode, goes to the L block (its column-major m x w array) of c's supernode;
    /// C(r, c) with r < c and c past r's supernode goes to the U^T block of r's supernode, at row
    /// c, column r.
    void value_targets(const SparseMatrix& a);

    /// Position of the first unknown of group h (new order) among supernode s's rows (h among
    /// them).
    int group_position(int h, std::size_t s) const;

    /// The supernodal elimination tree cut into independent subtrees (factorised on the threads)
    /// and the separators above them (factorised after, in postorder): the heaviest subtree is
    /// replaced by its children, its root becoming a separator, until none holds more than a
    /// 1/subtree_share of the work (the updates a supernode sends, m^2 w, and its own
    /// factorisation, w^3). The cut depends on the pattern alone, not on the threads: so do the
    /// order of the updates and the factors.
    void schedule_subtrees();

    /// Work space of one thread of the factorisation.
    /// Storage for dense products that grows to the largest asked and is never freed while
    /// the factorisation runs: a Matrix resized to every update's shape went back to the
    /// allocator each time (and, above its mmap threshold, to the kernel, faulting its pages
    /// in again).
    struct Buffer {
        std::vector<double> data;
        Block view(int rows, int cols) {
            const auto size = static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols);
            if (data.size() < size) {
                data.resize(size);
            }
            return Block(data.data(), rows, cols);
        }
    };

    struct Workspace {
        std::vector<int> map;      ///< row -> position in the supernode being factorised
        std::vector<int> relative; ///< positions of an update's rows
        Buffer scaled, product;
        int perturbed = 0;
    };

    /// Left-looking supernodal factorisation: each supernode gathers the updates of the
    /// supernodes below it that reach its columns (linked lists as in CHOLMOD: Y. Chen,
    /// T. A. Davis, W. W. Hager and S. Rajamanickam, ACM TOMS 35(3), 2008), as dense products,
    /// then factorises its diagonal block and solves for its off-diagonal blocks. The subtrees
    /// of schedule_subtrees() go on the threads (parallel::for_each), each with lists of its
    /// own; the separators follow, with the subtrees' pending updates joined in the subtrees'
    /// order, the wide ones in two halves on two threads (halved()).
    bool factorize_without_exchanges(const SparseMatrix& a);

    /// Supernode s: A's entries, the updates of the supernodes on its list (head[s]), then its
    /// diagonal block factorised and its off-diagonal blocks solved for; it then joins the list
    /// of the supernode its next rows fall in. False when a pivot is not finite or a row and
    /// column are empty.
    bool factorize_supernode(
        const double* ax, std::size_t s, int* head, Workspace& ws, bool separator = false);

    /// A separator at least this wide is factorised in two halves (halved()).
    static constexpr int halves_width = 16;

    /// Calls part(h, workspace) for the halves h = 0, 1 of a separator's work: on two threads
    /// when there are (parallel::for_each_part), one after the other otherwise. The halves are
    /// cut by the pattern alone (the separator's columns for its updates, the rows below its
    /// diagonal block for its solves), each with its own dense products, so that the factors
    /// are the same bit for bit for any number of threads.
    template<class Part>
    void halved(Part&& part) {
        Workspace& second = m_half_workspace;
        parallel::for_each_part([&](Index p, Index parts) {
            if (parts == 1) {
                part(0, m_workspaces.front());
                part(1, second);
            } else if (p < 2) {
                part(static_cast<int>(p), p == 0 ? m_workspaces.front() : second);
            }
        });
    }

    /// The updates of separator s (its list, head[s]) in two halves of its columns, on the
    /// threads (halved()), each update's product cut at the halves' boundary and summed in the
    /// list's order; the updates then join their next supernodes' lists, in that order.
    void update_in_halves(std::size_t s, int* head, Workspace& ws);

    /// One update of a supernode's columns by supernode dd: the product L_d D_d U_d over dd's
    /// rows from p1 (those in the supernode's columns run to p2) for the columns of its rows
    /// c0 to c1 (p1 to p2: all of them; a half's, update_in_halves()), subtracted from the
    /// supernode's L (all the rows from p1) and U blocks (the rows from p2), @p map taking a row
    /// to its position there; @p own holds the products.
    void apply_update(
        std::size_t dd,
        int p1,
        int c0,
        int c1,
        int p2,
        Block& ls,
        Block& us,
        const std::vector<int>& map,
        Workspace& own);

    /// An update on a separator's list (update_in_halves()): its supernode d, and its rows that
    /// fall in the separator's columns, p1 to p_middle in the first half, to p2 in the second.
    struct Pending {
        int d;
        int p1;
        int p_middle;
        int p2;
    };

    /// One solve with the factors: forward by supernodes, the subtrees on the threads (the
    /// updates they send to rows outside them summed apart, subtree by subtree, and added in
    /// the subtrees' order), then the separators; backward, the separators, then the subtrees on
    /// the threads. The same bits for any number of threads.
    Vector solve_once(const Vector& b) const;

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
    // The compressed graph (group level; m_groups groups).
    int m_groups = 0;
    bool m_sorted = true; ///< rows increasing in every column of the analysed pattern
    std::vector<int> m_group_first, m_group_of, m_graph_ptr, m_graph_index, m_label, m_size,
        m_offset;
    std::vector<int> m_up_ptr, m_up_index, m_lo_ptr, m_lo_index, m_parent, m_count;
    // The supernodes: of each group, and the groups below each supernode's own (m_below, from
    // m_below_ptr) with the positions of their first unknowns among its rows.
    std::vector<int> m_group_super, m_below_ptr, m_below, m_below_position;
    // The supernodes at the level of the columns.
    std::vector<int> m_super, m_first, m_row_ptr, m_rows;
    /// Consecutive entries of A (from source in its values) that go to target, target + stride,
    /// ... of the factors' values: the entries of a group block in one column.
    struct EntryRun {
        std::size_t target;
        std::size_t source;
        int length;
        int stride;
    };
    std::vector<std::size_t> m_l_offset, m_entry_ptr; ///< m_entry_ptr: runs of each supernode
    std::vector<EntryRun> m_entry_runs;
    std::size_t m_entries = 0; ///< entries of the analysed pattern
    std::vector<double> m_values, m_scale, m_work;
    Vector m_d;
    // The factorisation's schedule (schedule_subtrees()) and work space.
    std::vector<int> m_subtree_root, m_subtree_first, m_subtree_order, m_separators;
    double m_separator_share = 0;
    std::vector<int> m_heads, m_next, m_next_row, m_tail;
    std::vector<char> m_subtree_ok;
    std::vector<Workspace> m_workspaces;
    // The forward solve's sums (schedule_subtrees(), solve_once()): per entry of m_rows, the
    // sum its update goes to (-1: into the solution), and the first sum of each subtree.
    std::vector<int> m_row_sum, m_sum_first;
    mutable std::vector<double> m_solve_sums;
    Workspace m_half_workspace;     ///< the second half's (halved())
    std::vector<Pending> m_pending; ///< update_in_halves()
};

static_assert(LinearSolver<SymmetricPatternLu>);

} // namespace tangle::solver

// The definitions of the larger member functions.
#include <tangle/solver/detail/symmetric_pattern_lu_analysis.hpp>
#include <tangle/solver/detail/symmetric_pattern_lu_numeric.hpp>
