#pragma once
/// @file
/// @brief Sparse LU factorisation without row exchanges on the symmetric pattern of A + A^T,
/// for the nearly symmetric tangents of fibre networks with friction.

#include <tangle/solver/concepts.hpp>

#include <Eigen/OrderingMethods>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <vector>

namespace tangle::solver {

/// A = P^T L D U P with P a fill-reducing permutation (approximate minimum degree on the
/// pattern of A + A^T), L unit lower and U unit upper triangular with the same pattern (that of
/// the Cholesky factor of the symmetric pattern), D diagonal: no row exchanges, so the factors
/// keep the pattern of a symmetric factorisation.
///
/// The tangent of a fibre network with friction is unsymmetric only through the slipping
/// contacts (its skew part is about 1e-3 of it on the paper sample) and has a symmetric
/// pattern; Eigen's SparseLU orders its columns for the pattern of A^T A and pivots by rows,
/// which on the paper sample at 85 % compression (16634 unknowns, 1.4e6 entries) gives factors
/// of 6.4e6 entries where this one has 2 x 1.3e6, factorised in about a third of the time.
///
/// The factorisation is up-looking (row k of L and column k of U from two sparse triangular
/// solves along the elimination tree, as in Davis's LDL, T. A. Davis, ACM TOMS 31(4), 2005,
/// extended to two factors). Without row exchanges a pivot can vanish: one with
/// |d_k| <= pivot_tolerance x s_k, s_k the largest entry of row and column k of A, is replaced by
/// pivot_tolerance x s_k with its sign (static pivoting, as in SuperLU_DIST and PARDISO: X. S. Li
/// and J. W. Demmel, SC 1998; O. Schenk and K. Gaertner, FGCS 20, 2004), perturbed_pivots()
/// counts them, and every solve is refined against A: at most refinement_steps corrections
/// while the relative residual is above refinement_tolerance. A solve whose residual stays
/// above sqrt(refinement_tolerance) after them sets info() to NumericalIssue (the matrix is
/// singular, or too ill-conditioned for this factorisation), as does an empty row and column.
class SymmetricPatternLu {
  public:
    explicit SymmetricPatternLu(
        double pivot_tolerance = 1e-10,
        int refinement_steps = 3,
        double refinement_tolerance = 1e-12)
        : m_pivot_tolerance(pivot_tolerance), m_refinement_steps(refinement_steps),
          m_refinement_tolerance(refinement_tolerance) {}

    void analyzePattern(const SparseMatrix& a) {
        const Index n = a.rows();
        m_n = n;
        m_analyzed = false;
        if (a.cols() != n) {
            m_info = Eigen::InvalidInput;
            return;
        }
        // Ordering on the pattern of A + A^T (Eigen's AMD symmetrises it).
        Eigen::AMDOrdering<int> amd;
        Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> old_of_new;
        amd(a, old_of_new);
        m_new_of_old.assign(static_cast<std::size_t>(n), 0);
        for (Index k = 0; k < n; ++k) {
            m_new_of_old[static_cast<std::size_t>(old_of_new.indices()[k])] = static_cast<int>(k);
        }
        // Entries of C = P A P^T by column k: upper (row i <= k) and lower (C(k, j), j < k),
        // each with the index of its value in a.
        const auto nn = static_cast<std::size_t>(n);
        std::vector<int> up_count(nn + 1, 0);
        std::vector<int> lo_count(nn + 1, 0);
        for (Index c = 0; c < a.outerSize(); ++c) {
            for (SparseMatrix::InnerIterator it(a, c); it; ++it) {
                const int pr = m_new_of_old[static_cast<std::size_t>(it.row())];
                const int pc = m_new_of_old[static_cast<std::size_t>(c)];
                if (pr <= pc) {
                    ++up_count[static_cast<std::size_t>(pc) + 1];
                } else {
                    ++lo_count[static_cast<std::size_t>(pr) + 1];
                }
            }
        }
        for (std::size_t k = 0; k < nn; ++k) {
            up_count[k + 1] += up_count[k];
            lo_count[k + 1] += lo_count[k];
        }
        m_up_ptr = up_count;
        m_lo_ptr = lo_count;
        m_up_index.resize(static_cast<std::size_t>(m_up_ptr[nn]));
        m_up_source.resize(m_up_index.size());
        m_lo_index.resize(static_cast<std::size_t>(m_lo_ptr[nn]));
        m_lo_source.resize(m_lo_index.size());
        const double* base = a.valuePtr();
        for (Index c = 0; c < a.outerSize(); ++c) {
            for (SparseMatrix::InnerIterator it(a, c); it; ++it) {
                const int pr = m_new_of_old[static_cast<std::size_t>(it.row())];
                const int pc = m_new_of_old[static_cast<std::size_t>(c)];
                const int source = static_cast<int>(&it.value() - base);
                if (pr <= pc) {
                    const auto p =
                        static_cast<std::size_t>(up_count[static_cast<std::size_t>(pc)]++);
                    m_up_index[p] = pr;
                    m_up_source[p] = source;
                } else {
                    const auto p =
                        static_cast<std::size_t>(lo_count[static_cast<std::size_t>(pr)]++);
                    m_lo_index[p] = pc;
                    m_lo_source[p] = source;
                }
            }
        }
        // Elimination tree and column counts of the symmetric pattern (Davis's ldl_symbolic).
        m_parent.assign(nn, -1);
        m_flag.assign(nn, -1);
        std::vector<int> count(nn, 0);
        for (int k = 0; k < static_cast<int>(n); ++k) {
            const auto kk = static_cast<std::size_t>(k);
            m_flag[kk] = k;
            auto climb = [&](int i) {
                for (; m_flag[static_cast<std::size_t>(i)] != k;
                     i = m_parent[static_cast<std::size_t>(i)]) {
                    const auto ii = static_cast<std::size_t>(i);
                    if (m_parent[ii] == -1) {
                        m_parent[ii] = k;
                    }
                    ++count[ii];
                    m_flag[ii] = k;
                }
            };
            for (int p = m_up_ptr[kk]; p < m_up_ptr[kk + 1]; ++p) {
                if (m_up_index[static_cast<std::size_t>(p)] < k) {
                    climb(m_up_index[static_cast<std::size_t>(p)]);
                }
            }
            for (int p = m_lo_ptr[kk]; p < m_lo_ptr[kk + 1]; ++p) {
                climb(m_lo_index[static_cast<std::size_t>(p)]);
            }
        }
        m_lp.assign(nn + 1, 0);
        for (std::size_t k = 0; k < nn; ++k) {
            m_lp[k + 1] = m_lp[k] + count[k];
        }
        const auto entries = static_cast<std::size_t>(m_lp[nn]);
        m_li.resize(entries);
        m_lx.resize(entries);
        m_ux.resize(entries);
        m_d.resize(nn);
        m_y.assign(nn, 0.0);
        m_z.assign(nn, 0.0);
        m_pattern.resize(nn);
        m_lnz.resize(nn);
        m_analyzed = true;
        m_info = Eigen::Success;
    }

    void factorize(const SparseMatrix& a) {
        // The value indices of the analysis hold for the same pattern only; a different count of
        // entries is caught here, a different pattern with the same count is the caller's error.
        if (!m_analyzed || a.rows() != m_n || a.cols() != m_n
            || a.nonZeros() != static_cast<Index>(m_up_index.size() + m_lo_index.size())) {
            m_info = Eigen::InvalidInput;
            return;
        }
        m_a = a;
        m_info = factorize_without_exchanges(a) ? Eigen::Success : Eigen::NumericalIssue;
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

    /// x = A^-1 b, refined against A.
    Vector solve(const Vector& b) const {
        Vector x = solve_once(b);
        const double bn = b.norm();
        if (!(bn > 0) || m_info != Eigen::Success) {
            return x;
        }
        double rn = 0;
        for (int step = 0;; ++step) {
            const Vector r = b - m_a * x;
            rn = r.norm();
            if (!(rn > m_refinement_tolerance * bn) || step == m_refinement_steps) {
                break;
            }
            x += solve_once(r);
        }
        if (!(rn <= std::sqrt(m_refinement_tolerance) * bn)) {
            m_info = Eigen::NumericalIssue;
        }
        return x;
    }

    /// Entries of L and U (without their unit diagonals) and of D.
    Index nonZeros() const { return 2 * static_cast<Index>(m_li.size()) + m_n; }

    /// Pivots of the last factorisation replaced by +-pivot_tolerance x their row and column's
    /// largest entry.
    int perturbed_pivots() const noexcept { return m_perturbed; }

  private:
    bool factorize_without_exchanges(const SparseMatrix& a) {
        const auto n = static_cast<int>(m_n);
        const double* ax = a.valuePtr();
        m_perturbed = 0;
        // Largest entry of each row and column of C = P A P^T.
        m_scale.assign(static_cast<std::size_t>(n), 0.0);
        for (Index c = 0; c < a.outerSize(); ++c) {
            const auto pc = static_cast<std::size_t>(m_new_of_old[static_cast<std::size_t>(c)]);
            for (SparseMatrix::InnerIterator it(a, c); it; ++it) {
                const auto pr =
                    static_cast<std::size_t>(m_new_of_old[static_cast<std::size_t>(it.row())]);
                const double v = std::abs(it.value());
                m_scale[pc] = std::max(m_scale[pc], v);
                m_scale[pr] = std::max(m_scale[pr], v);
            }
        }
        std::fill(m_lnz.begin(), m_lnz.end(), 0);
        std::fill(m_flag.begin(), m_flag.end(), -1);
        int* pattern = m_pattern.data();
        double* y = m_y.data();
        double* z = m_z.data();
        const int* li = m_li.data();
        for (int k = 0; k < n; ++k) {
            const auto kk = static_cast<std::size_t>(k);
            int top = n;
            m_flag[kk] = k;
            auto reach = [&](int i) {
                int len = 0;
                for (; m_flag[static_cast<std::size_t>(i)] != k;
                     i = m_parent[static_cast<std::size_t>(i)]) {
                    pattern[len++] = i;
                    m_flag[static_cast<std::size_t>(i)] = k;
                }
                while (len > 0) {
                    pattern[--top] = pattern[--len];
                }
            };
            double akk = 0;
            for (int p = m_up_ptr[kk]; p < m_up_ptr[kk + 1]; ++p) {
                const int i = m_up_index[static_cast<std::size_t>(p)];
                const double v = ax[m_up_source[static_cast<std::size_t>(p)]];
                if (i == k) {
                    akk += v;
                } else {
                    y[i] += v;
                    reach(i);
                }
            }
            for (int p = m_lo_ptr[kk]; p < m_lo_ptr[kk + 1]; ++p) {
                const int j = m_lo_index[static_cast<std::size_t>(p)];
                z[j] += ax[m_lo_source[static_cast<std::size_t>(p)]];
                reach(j);
            }
            double d = akk;
            for (; top < n; ++top) {
                const int i = pattern[top];
                const auto ii = static_cast<std::size_t>(i);
                const double yi = y[i];
                const double zi = z[i];
                y[i] = 0;
                z[i] = 0;
                const int p0 = m_lp[ii];
                const int p2 = p0 + m_lnz[ii];
                const double* lx = m_lx.data();
                const double* ux = m_ux.data();
                for (int p = p0; p < p2; ++p) {
                    const int r = li[p];
                    y[r] -= lx[p] * yi;
                    z[r] -= ux[p] * zi;
                }
                const double di = m_d[ii];
                const double lki = zi / di;
                d -= lki * yi;
                m_li[static_cast<std::size_t>(p2)] = k;
                m_lx[static_cast<std::size_t>(p2)] = lki;
                m_ux[static_cast<std::size_t>(p2)] = yi / di;
                ++m_lnz[ii];
            }
            const double floor = m_pivot_tolerance * m_scale[kk];
            if (!std::isfinite(d) || !(floor > 0)) {
                // A non-finite entry, or an empty row and column: singular.
                std::fill(m_y.begin(), m_y.end(), 0.0);
                std::fill(m_z.begin(), m_z.end(), 0.0);
                return false;
            }
            if (!(std::abs(d) > floor)) {
                d = d < 0 ? -floor : floor;
                ++m_perturbed;
            }
            m_d[kk] = d;
        }
        return true;
    }

    Vector solve_once(const Vector& b) const {
        const auto n = static_cast<std::size_t>(m_n);
        Vector w(m_n);
        for (std::size_t r = 0; r < n; ++r) {
            w[m_new_of_old[r]] = b[static_cast<Index>(r)];
        }
        // L w = y, column by column.
        for (std::size_t j = 0; j < n; ++j) {
            const double wj = w[static_cast<Index>(j)];
            if (wj != 0) {
                for (int p = m_lp[j]; p < m_lp[j + 1]; ++p) {
                    w[m_li[static_cast<std::size_t>(p)]] -= m_lx[static_cast<std::size_t>(p)] * wj;
                }
            }
        }
        for (std::size_t j = 0; j < n; ++j) {
            w[static_cast<Index>(j)] /= m_d[j];
        }
        // U w = ..., row j of U being column j of U^T.
        for (std::size_t j = n; j-- > 0;) {
            double s = w[static_cast<Index>(j)];
            for (int p = m_lp[j]; p < m_lp[j + 1]; ++p) {
                s -= m_ux[static_cast<std::size_t>(p)] * w[m_li[static_cast<std::size_t>(p)]];
            }
            w[static_cast<Index>(j)] = s;
        }
        Vector x(m_n);
        for (std::size_t r = 0; r < n; ++r) {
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
    mutable Eigen::ComputationInfo m_info = Eigen::InvalidInput;
    SparseMatrix m_a;
    std::vector<int> m_new_of_old;
    std::vector<int> m_up_ptr, m_up_index, m_up_source;
    std::vector<int> m_lo_ptr, m_lo_index, m_lo_source;
    std::vector<int> m_parent, m_flag, m_lp, m_lnz, m_li, m_pattern;
    std::vector<double> m_lx, m_ux, m_d, m_y, m_z, m_scale;
};

static_assert(LinearSolver<SymmetricPatternLu>);

} // namespace tangle::solver
