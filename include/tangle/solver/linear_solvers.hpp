#pragma once
/// @file
/// @brief Factorisation with singularity checks around any LinearSolver.

#include <tangle/core/error.hpp>
#include <tangle/solver/concepts.hpp>

#include <Eigen/SparseCholesky>
#include <Eigen/SparseLU>

#include <cmath>
#include <cstddef>
#include <cstdint>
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

/// Factorises a with solver s, reusing the symbolic analysis of the previous matrix when it has
/// the same pattern: the same pattern version (SparseSystem::pattern_version(), unique in the
/// process) and the same pattern_fingerprint() (checked at every factorisation, so that a
/// caller passing a constant version still gets a fresh analysis for a new pattern). For
/// solvers that split analyzePattern/factorize. Throws SingularSystem when
/// the matrix is singular: the solver reports it, or (for LDLT) a pivot is below
/// pivot_tolerance times its row's diagonal entry, the signature of an unconstrained
/// rigid-body mode.
///
/// LU solvers with threshold partial pivoting (Eigen::SparseLU) get lu_pivot_threshold: the
/// diagonal entry stays the pivot while it is at least that fraction of its column's largest
/// entry. Eigen's default, 1 (plain partial pivoting), swaps rows for any larger entry and
/// fills the factors of a fibre network's tangent (diagonally dominant, nearly symmetric)
/// with row exchanges it does not need: on the paper sample's tangent (16634 unknowns, COLAMD)
/// 0.01 gives factors of 2.7e6 entries instead of 5.4e6, factorised 2.6 times faster, with the
/// same residual of the solve (2e-11).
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

    void factorize(const SparseMatrix& a, std::size_t pattern_version) {
        if (a.rows() == 0) {
            m_empty = true;
            return;
        }
        m_empty = false;
        if constexpr (requires(L& s) {
                          s.analyzePattern(a);
                          s.factorize(a);
                      }) {
            const std::uint64_t fingerprint = pattern_fingerprint(a);
            if (!m_analyzed || pattern_version != m_version || fingerprint != m_fingerprint) {
                m_solver.analyzePattern(a);
                m_analyzed = true;
                m_version = pattern_version;
                m_fingerprint = fingerprint;
                ++m_analyses;
            }
            m_solver.factorize(a);
        } else {
            m_solver.compute(a);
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
        x = m_solver.solve(b);
        if (m_solver.info() != Eigen::Success || !x.allFinite()) {
            throw SingularSystem("linear solve: the solution is not finite (singular tangent)");
        }
    }

    L& solver() noexcept { return m_solver; }
    /// Symbolic analyses made so far (for solvers that split analyzePattern/factorize).
    int analyses() const noexcept { return m_analyses; }

  private:
    L m_solver;
    double m_pivot_tolerance;
    bool m_analyzed = false;
    bool m_empty = false;
    std::size_t m_version = 0;
    std::uint64_t m_fingerprint = 0;
    int m_analyses = 0;
    std::vector<Index> m_inverse;
};

} // namespace tangle::solver
