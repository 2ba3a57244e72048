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
            // A postorder is a topological order of the tree: the elimination tree of the
            // reordered pattern is the tree relabelled.
            std::vector<int> parent(nn, -1);
            for (std::size_t k = 0; k < nn; ++k) {
                if (m_parent[k] != -1) {
                    parent[at(new_of_post[k])] = new_of_post[at(m_parent[k])];
                }
            }
            m_parent = std::move(parent);
        }
        symmetric_structure(a);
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
    void symmetric_structure(const SparseMatrix& a);

    /// Elimination tree of the symmetric pattern (Liu's algorithm with path compression, as in
    /// T. A. Davis, Direct Methods for Sparse Linear Systems, SIAM 2006, section 4.1).
    void elimination_tree();

    /// post[k]: the column numbered k in a depth-first postorder of the elimination tree.
    std::vector<int> postorder() const;

    /// m_count[k]: entries of column k of L below the diagonal, from the row subtrees
    /// (Davis's ldl_symbolic).
    void column_counts();

    /// Fundamental supernodes (column j joins j - 1's when it is j - 1's parent and only child
    /// and has its pattern less one row), their rows (the diagonal block's, then those below it,
    /// increasing) and the offsets of their dense blocks.
    void find_supernodes();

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
    void value_targets(const SparseMatrix& a);

    /// The supernodal elimination tree cut into independent subtrees (factorised on the threads)
    /// and the separators above them (factorised after, in postorder): the heaviest subtree is
    /// replaced by its children, its root becoming a separator, until none holds more than a
    /// 1/subtree_share of the work (the updates a supernode sends, m^2 w, and its own
    /// factorisation, w^3). The cut depends on the pattern alone, not on the threads: so do the
    /// order of the updates and the factors.
    void schedule_subtrees();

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
    bool factorize_without_exchanges(const SparseMatrix& a);

    /// Supernode s: A's entries, the updates of the supernodes on its list (head[s]), then its
    /// diagonal block factorised and its off-diagonal blocks solved for; it then joins the list
    /// of the supernode its next rows fall in. False when a pivot is not finite or a row and
    /// column are empty.
    bool factorize_supernode(const double* ax, std::size_t s, int* head, Workspace& ws);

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

// The definitions of the larger member functions.
#include <tangle/solver/detail/symmetric_pattern_lu_analysis.hpp>
#include <tangle/solver/detail/symmetric_pattern_lu_numeric.hpp>
