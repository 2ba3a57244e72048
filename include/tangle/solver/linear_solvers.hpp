#pragma once
/// @file
/// @brief Factorisation with singularity checks around any LinearSolver.

#include <tangle/core/error.hpp>
#include <tangle/io/checkpoint.hpp>
#include <tangle/solver/concepts.hpp>

#include <Eigen/SparseCholesky>
#include <Eigen/SparseLU>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <istream>
#include <ostream>
#include <string>
#include <vector>

namespace tangle::solver {

/// The default solver for symmetric tangents.
using Ldlt = Eigen::SimplicialLDLT<SparseMatrix, Eigen::Lower, Eigen::AMDOrdering<int>>;
/// The default solver for unsymmetric tangents.
using Lu = Eigen::SparseLU<SparseMatrix, Eigen::COLAMDOrdering<int>>;

static_assert(LinearSolver<Ldlt>);
static_assert(LinearSolver<Lu>);

/// Sparsity fingerprint of a: its size, entry count and a 64-bit FNV-1a hash of each column's
/// row indices. Two different patterns share one with probability about 2^-64.
inline std::uint64_t pattern_fingerprint(const SparseMatrix& a) noexcept {
    std::uint64_t h = 0xcbf29ce484222325ull;
    const auto mix = [&h](std::uint64_t v) {
        h ^= v;
        h *= 0x100000001b3ull;
    };
    mix(static_cast<std::uint64_t>(a.rows()));
    mix(static_cast<std::uint64_t>(a.cols()));
    mix(static_cast<std::uint64_t>(a.nonZeros()));
    const int* outer = a.outerIndexPtr();
    const int* inner = a.innerIndexPtr();
    const int* counts = a.innerNonZeroPtr();
    for (Index j = 0; j < a.outerSize(); ++j) {
        const int begin = outer[j];
        const int end = counts != nullptr ? begin + counts[j] : outer[j + 1];
        mix(static_cast<std::uint64_t>(end - begin));
        for (int k = begin; k < end; ++k) {
            mix(static_cast<std::uint64_t>(inner[k]));
        }
    }
    return h;
}

/// What a Factorization did so far: counts and wall time of its phases.
struct LinearStats {
    long factorizations = 0;
    long analyses = 0;     ///< symbolic analyses (ordering, elimination tree, supernodes)
    long new_patterns = 0; ///< factorisations of a pattern other than the previous one
    long embedded = 0;     ///< of those, factorised on the analysis of a superset pattern
    long solves = 0;
    double analysis_seconds = 0;
    double factorization_seconds = 0; ///< the numeric factorisations (and the value scatter)
    double solve_seconds = 0;
    Index analysed_entries = 0; ///< entries of the pattern last analysed
    Index matrix_entries = 0;   ///< entries of the matrix last factorised
};

/// Factorises a with solver s, reusing the symbolic analysis of an earlier matrix while it
/// applies. For solvers that split analyzePattern/factorize:
///
/// - the same pattern reuses the analysis: the same pattern version
///   (SparseSystem::pattern_version(), unique in the process), or, for a caller that does not
///   track patterns and passes version 0, the same pattern_fingerprint();
/// - with a pattern slack s > 0 (set_pattern_slack()), a new pattern contained in the analysed
///   one is factorised on it, its values scattered into the analysed pattern with explicit
///   zeros elsewhere, while the analysed pattern has at most (1 + s) times its entries; a
///   pattern outside it is analysed together with it (their union) when the union has at most
///   (1 + s) times the new pattern's entries, alone otherwise. The contact set of a fibre
///   network changes many times in a run, mostly among the same pairs of elements (loop A's
///   refreshes, points that cross element boundaries, contacts that open and close): the
///   analysed pattern then covers them all, at the price of the fill of the zeros it carries.
///
/// Throws SingularSystem when the matrix is singular: the solver reports it, or (for LDLT) a
/// pivot is below pivot_tolerance times its row's diagonal entry, the signature of an
/// unconstrained rigid-body mode.
///
/// LU solvers with threshold partial pivoting (Eigen::SparseLU) get lu_pivot_threshold: the
/// diagonal entry stays the pivot while it is at least that fraction of its column's largest
/// entry. Eigen's default, 1 (plain partial pivoting), swaps rows for any larger entry and
/// fills the factors of a fibre network's tangent (diagonally dominant, nearly symmetric)
/// with row exchanges it does not need: on the paper sample's tangent (16634 unknowns, COLAMD)
/// 0.01 gives factors of 2.7e6 entries instead of 5.4e6, factorised 2.6 times faster, with the
/// same residual of the solve (2e-11). With partial pivoting the explicit zeros of a superset
/// pattern can be chosen as no pivot, but they change the ordering; use the slack with solvers
/// without row exchanges (LDLT, SymmetricPatternLu).
template<LinearSolver L>
class Factorization {
  public:
    explicit Factorization(double pivot_tolerance = 1e-12, double lu_pivot_threshold = 0.01)
        : m_pivot_tolerance(pivot_tolerance) {
        require(
            std::isfinite(lu_pivot_threshold) && lu_pivot_threshold >= 0 && lu_pivot_threshold <= 1,
            "Factorization: LU pivot threshold", lu_pivot_threshold, "in [0, 1]");
        if constexpr (requires(L& s) { s.setPivotThreshold(0.5); }) {
            m_solver.setPivotThreshold(lu_pivot_threshold);
        }
    }

    /// The pattern slack s (see the class): 0, the default, analyses every new pattern.
    void set_pattern_slack(double slack) {
        require(std::isfinite(slack) && slack >= 0, "Factorization: pattern slack", slack, ">= 0");
        m_slack = slack;
    }
    double pattern_slack() const noexcept { return m_slack; }

    void factorize(const SparseMatrix& a, std::size_t pattern_version) {
        using clock = std::chrono::steady_clock;
        if (a.rows() == 0) {
            m_empty = true;
            return;
        }
        m_empty = false;
        ++m_stats.factorizations;
        m_stats.matrix_entries = a.nonZeros();
        if constexpr (requires(L& s) {
                          s.analyzePattern(a);
                          s.factorize(a);
                      }) {
            if (!a.isCompressed()) {
                SparseMatrix compressed = a;
                compressed.makeCompressed();
                factorize(compressed, pattern_version);
                --m_stats.factorizations;
                return;
            }
            // A version identifies a pattern (SparseSystem's are unique in the process); a
            // caller that does not track patterns passes 0, and the fingerprint tells.
            const std::uint64_t fingerprint = pattern_version == 0 ? pattern_fingerprint(a) : 0;
            if (!m_analyzed || pattern_version != m_version || fingerprint != m_fingerprint) {
                if (m_analyzed) {
                    ++m_stats.new_patterns;
                }
                m_version = pattern_version;
                m_fingerprint = fingerprint;
                const bool loose = static_cast<double>(m_super.nonZeros())
                                   > (1 + m_slack) * static_cast<double>(a.nonZeros());
                if (m_analyzed && m_slack > 0 && !loose && embed(a)) {
                    ++m_stats.embedded;
                } else {
                    if (m_analyzed && m_slack > 0) {
                        SparseMatrix u = pattern_union(a, m_super);
                        const bool fits = static_cast<double>(u.nonZeros())
                                          <= (1 + m_slack) * static_cast<double>(a.nonZeros());
                        if (fits) {
                            m_super.swap(u); // Eigen's SparseMatrix has no move assignment
                        } else {
                            m_super = pattern_union(a, SparseMatrix());
                        }
                    } else {
                        m_super = pattern_union(a, SparseMatrix());
                    }
                    embed(a);
                    const auto t0 = clock::now();
                    m_solver.analyzePattern(m_super);
                    m_stats.analysis_seconds +=
                        std::chrono::duration<double>(clock::now() - t0).count();
                    m_analyzed = true;
                    ++m_stats.analyses;
                    m_stats.analysed_entries = m_super.nonZeros();
                }
            }
            const auto t0 = clock::now();
            if (m_super.nonZeros() == a.nonZeros()) {
                m_solver.factorize(a);
            } else {
                double* v = m_super.valuePtr();
                std::fill(v, v + m_super.nonZeros(), 0.0);
                const double* av = a.valuePtr();
                for (std::size_t k = 0; k < m_slot.size(); ++k) {
                    v[m_slot[k]] = av[k];
                }
                m_solver.factorize(m_super);
            }
            m_stats.factorization_seconds +=
                std::chrono::duration<double>(clock::now() - t0).count();
        } else {
            const auto t0 = clock::now();
            m_solver.compute(a);
            m_stats.factorization_seconds +=
                std::chrono::duration<double>(clock::now() - t0).count();
        }
        if (m_solver.info() != Eigen::Success) {
            throw SingularSystem(
                "linear solve: the factorisation failed (singular tangent: missing supports, or "
                "an unconstrained rigid-body mode)");
        }
        if constexpr (requires(L& s) { s.vectorD(); }) {
            const Vector d = m_solver.vectorD();
            const auto& perm = m_solver.permutationP().indices();
            m_inverse.resize(static_cast<std::size_t>(perm.size()));
            for (Index k = 0; k < perm.size(); ++k) {
                m_inverse[static_cast<std::size_t>(perm[k])] = k;
            }
            for (Index i = 0; i < d.size(); ++i) {
                // Row of the original matrix that pivot i eliminates.
                const Index row = m_inverse[static_cast<std::size_t>(i)];
                const double aii = std::abs(a.coeff(row, row));
                const double scale = aii > 0 ? aii : 1.0;
                if (!(std::abs(d[i]) > m_pivot_tolerance * scale)) {
                    throw SingularSystem(tangle::detail::concat(
                        "linear solve: pivot ", d[i], " of unknown ", row, " (diagonal ", aii,
                        ") is below ", m_pivot_tolerance,
                        " x its diagonal: singular tangent (missing supports, or an "
                        "unconstrained rigid-body mode)"));
                }
            }
        }
    }

    /// x = A^-1 b; throws SingularSystem when the result is not finite.
    void solve(const Vector& b, Vector& x) {
        if (m_empty) {
            x.resize(0);
            return;
        }
        const auto t0 = std::chrono::steady_clock::now();
        x = m_solver.solve(b);
        m_stats.solve_seconds +=
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        ++m_stats.solves;
        if (m_solver.info() != Eigen::Success || !x.allFinite()) {
            throw SingularSystem("linear solve: the solution is not finite (singular tangent)");
        }
    }

    /// Writes the analysed pattern (with a pattern slack, the superset the next factorisations
    /// are embedded in), so that a run continued from a checkpoint factorises its tangents on
    /// the same analysis, hence to the same bits, as the run that wrote it.
    void save_analysis(std::ostream& out) const {
        const bool have = m_analyzed && m_slack > 0 && m_super.nonZeros() > 0;
        io::write_section(out, "analysis");
        out << (have ? 1 : 0) << '\n';
        if (!have) {
            return;
        }
        out << m_super.rows() << ' ' << m_super.cols() << ' ' << m_super.nonZeros() << '\n';
        for (Index j = 0; j <= m_super.cols(); ++j) {
            out << m_super.outerIndexPtr()[j] << (j == m_super.cols() ? '\n' : ' ');
        }
        for (Index k = 0; k < m_super.nonZeros(); ++k) {
            out << m_super.innerIndexPtr()[k] << (k + 1 == m_super.nonZeros() ? '\n' : ' ');
        }
    }

    /// Reads what save_analysis() wrote and analyses that pattern (nothing if it saved none);
    /// the next matrix is then treated as a new pattern against it. Throws InvalidArgument on a
    /// malformed record.
    void restore_analysis(std::istream& in) {
        io::read_section(in, "analysis", "Factorization::restore_analysis");
        int have = -1;
        in >> have;
        require(
            static_cast<bool>(in) && (have == 0 || have == 1), "Factorization: saved analysis",
            have, "0 (none) or 1");
        if (have == 0) {
            return;
        }
        Index rows = -1;
        Index cols = -1;
        Index nnz = -1;
        in >> rows >> cols >> nnz;
        require(
            static_cast<bool>(in) && rows > 0 && cols == rows && nnz > 0,
            "Factorization: saved analysis size",
            tangle::detail::concat(rows, " x ", cols, ", ", nnz), "a square pattern with entries");
        SparseMatrix u(rows, cols);
        u.resizeNonZeros(nnz);
        for (Index j = 0; j <= cols; ++j) {
            in >> u.outerIndexPtr()[j];
        }
        for (Index k = 0; k < nnz; ++k) {
            in >> u.innerIndexPtr()[k];
        }
        bool ok =
            static_cast<bool>(in) && u.outerIndexPtr()[0] == 0 && u.outerIndexPtr()[cols] == nnz;
        for (Index j = 0; ok && j < cols; ++j) {
            const int b = u.outerIndexPtr()[j];
            const int e = u.outerIndexPtr()[j + 1];
            ok = b <= e;
            for (int k = b; ok && k < e; ++k) {
                const int r = u.innerIndexPtr()[k];
                ok = r >= 0 && r < rows && (k == b || u.innerIndexPtr()[k - 1] < r);
            }
        }
        require(ok, "Factorization: saved analysis", "malformed", "sorted row indices per column");
        std::fill(u.valuePtr(), u.valuePtr() + nnz, 0.0);
        m_super.swap(u);
        if constexpr (requires(L& s) { s.analyzePattern(m_super); }) {
            const auto t0 = std::chrono::steady_clock::now();
            m_solver.analyzePattern(m_super);
            m_stats.analysis_seconds +=
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
            ++m_stats.analyses;
            m_stats.analysed_entries = m_super.nonZeros();
            m_analyzed = true;
            m_version = 0;
            m_fingerprint = ~std::uint64_t{0}; // the next matrix is a new pattern
        }
    }

    L& solver() noexcept { return m_solver; }
    /// Symbolic analyses made so far (for solvers that split analyzePattern/factorize).
    int analyses() const noexcept { return static_cast<int>(m_stats.analyses); }
    const LinearStats& stats() const noexcept { return m_stats; }

  private:
    /// The pattern of a + b (compressed, zero values), column by column (both compressed with
    /// sorted rows in each column, b possibly empty).
    static SparseMatrix pattern_union(const SparseMatrix& a, const SparseMatrix& b) {
        const Index n = a.cols();
        const bool with_b = b.rows() == a.rows() && b.cols() == a.cols();
        std::vector<int> outer(static_cast<std::size_t>(n) + 1, 0);
        std::vector<int> inner;
        inner.reserve(static_cast<std::size_t>(a.nonZeros() + (with_b ? b.nonZeros() : 0)));
        const int* ao = a.outerIndexPtr();
        const int* ai = a.innerIndexPtr();
        const int* bo = with_b ? b.outerIndexPtr() : nullptr;
        const int* bi = with_b ? b.innerIndexPtr() : nullptr;
        for (Index j = 0; j < n; ++j) {
            int p = ao[j];
            const int pe = ao[j + 1];
            int q = with_b ? bo[j] : 0;
            const int qe = with_b ? bo[j + 1] : 0;
            while (p < pe || q < qe) {
                int row = 0;
                if (q >= qe || (p < pe && ai[p] < bi[q])) {
                    row = ai[p++];
                } else if (p >= pe || bi[q] < ai[p]) {
                    row = bi[q++];
                } else {
                    row = ai[p++];
                    ++q;
                }
                inner.push_back(row);
            }
            outer[static_cast<std::size_t>(j) + 1] = static_cast<int>(inner.size());
        }
        SparseMatrix u(a.rows(), n);
        u.resizeNonZeros(static_cast<Index>(inner.size()));
        std::copy(outer.begin(), outer.end(), u.outerIndexPtr());
        std::copy(inner.begin(), inner.end(), u.innerIndexPtr());
        std::fill(u.valuePtr(), u.valuePtr() + u.nonZeros(), 0.0);
        return u;
    }

    /// The slot in m_super of every entry of a (m_slot); false when an entry of a is outside.
    bool embed(const SparseMatrix& a) {
        if (m_super.rows() != a.rows() || m_super.cols() != a.cols()) {
            return false;
        }
        const int* ao = a.outerIndexPtr();
        const int* ai = a.innerIndexPtr();
        const int* so = m_super.outerIndexPtr();
        const int* si = m_super.innerIndexPtr();
        m_slot.resize(static_cast<std::size_t>(a.nonZeros()));
        for (Index j = 0; j < a.cols(); ++j) {
            int q = so[j];
            const int qe = so[j + 1];
            for (int p = ao[j]; p < ao[j + 1]; ++p) {
                while (q < qe && si[q] < ai[p]) {
                    ++q;
                }
                if (q >= qe || si[q] != ai[p]) {
                    return false;
                }
                m_slot[static_cast<std::size_t>(p)] = q++;
            }
        }
        return true;
    }

    L m_solver;
    double m_pivot_tolerance;
    double m_slack = 0;
    bool m_analyzed = false;
    bool m_empty = false;
    std::size_t m_version = 0;
    std::uint64_t m_fingerprint = 0;
    SparseMatrix m_super; ///< the analysed pattern
    std::vector<int> m_slot;
    LinearStats m_stats;
    std::vector<Index> m_inverse;
};

} // namespace tangle::solver
