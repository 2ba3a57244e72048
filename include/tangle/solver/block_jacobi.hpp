#pragma once
/// @file
/// @brief Iterative LinearSolvers for tangents too large to factorise: BiCGSTAB (Eigen's)
/// preconditioned by the exact LU of the tangent's block diagonal, blocks of consecutive
/// unknowns (pieces of fibres: the unknowns are numbered fibre by fibre), the couplings
/// between blocks (the contacts, and the fibres' continuations across the blocks' bounds) left
/// to the Krylov iterations; alone (BlockJacobiBicgstab) or with a coarse space of the errors
/// the blocks reduce slowest (TwoLevelBicgstab).

#include <tangle/core/error.hpp>
#include <tangle/solver/concepts.hpp>
#include <tangle/solver/symmetric_pattern_lu.hpp>

#include <Eigen/IterativeLinearSolvers>
#include <Eigen/SparseLU>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace tangle::solver {

/// The preconditioner of BlockJacobiBicgstab (Eigen's preconditioner interface): the LU
/// (SymmetricPatternLu, no refinement) of A restricted to the blocks [k B, (k + 1) B).
class BlockDiagonalLu {
  public:
    BlockDiagonalLu() = default;
    explicit BlockDiagonalLu(Index block) : m_block(block) {}

    void set_block(Index block) {
        require(block >= 1, "BlockDiagonalLu: block size", block, ">= 1");
        m_block = block;
    }
    Index block() const noexcept { return m_block; }

    template<class M>
    BlockDiagonalLu& analyzePattern(const M& a) {
        restrict(a);
        m_lu.analyzePattern(m_diagonal);
        m_info = m_lu.info();
        return *this;
    }
    template<class M>
    BlockDiagonalLu& factorize(const M& a) {
        restrict(a);
        m_lu.factorize(m_diagonal);
        m_info = m_lu.info();
        return *this;
    }
    template<class M>
    BlockDiagonalLu& compute(const M& a) {
        analyzePattern(a);
        return m_info == Eigen::Success ? factorize(a) : *this;
    }
    Eigen::ComputationInfo info() const noexcept { return m_info; }

    /// The block diagonal's solve (SymmetricPatternLu's solve keeps counters, hence mutable).
    template<class Rhs>
    Vector solve(const Rhs& b) const {
        return m_lu.solve(Vector(b));
    }

  private:
    template<class M>
    void restrict(const M& m) {
        const SparseMatrix a = m;
        std::vector<Eigen::Triplet<double>> t;
        t.reserve(static_cast<std::size_t>(a.nonZeros()));
        for (Index c = 0; c < a.outerSize(); ++c) {
            for (SparseMatrix::InnerIterator it(a, c); it; ++it) {
                if (it.row() / m_block == c / m_block) {
                    t.emplace_back(static_cast<int>(it.row()), static_cast<int>(c), it.value());
                }
            }
        }
        m_diagonal.resize(a.rows(), a.cols());
        m_diagonal.setFromTriplets(t.begin(), t.end());
        m_diagonal.makeCompressed();
    }

    Index m_block = 288;
    SparseMatrix m_diagonal;
    mutable SymmetricPatternLu m_lu{1e-10, 0};
    Eigen::ComputationInfo m_info = Eigen::InvalidInput;
};

/// The two-level preconditioner of TwoLevelBicgstab (Eigen's preconditioner interface): the
/// block-diagonal LU of BlockDiagonalLu, B, and a coarse space Z of `modes` vectors per block,
/// with the Galerkin coarse matrix E = Z^T A Z factorised exactly (Q = Z E^-1 Z^T):
///
///     y = Q r,   y += B^-1 (r - A y),   y += Q (r - A y)
///
/// which is the balancing preconditioner Q + (I - Q A) B^-1 (I - A Q) (Mandel, Commun. Numer.
/// Meth. Engng 9, 1993; Tang, Nabben, Vuik and Erlangga, J. Sci. Comput. 39, 2009). The block
/// diagonal alone misses the soft modes that span many blocks: the bending and twist of whole
/// fibres, the motions of fibre pieces held only by contacts. Those are the errors that block
/// Jacobi iterations reduce slowest, so the coarse space is made of them, from the matrix
/// alone (as adaptive smoothed aggregation finds its near-kernel, Brezina et al., SIAM J. Sci.
/// Comput. 25, 2004): `modes` vectors from fixed pseudo-random starts, each relaxed `sweeps`
/// times on A x = 0 by damped block Jacobi, x <- x - 1/2 B^-1 A x, then cut into the blocks and
/// orthonormalised in each. The result does not depend on the thread count. The coarse problem
/// has modes x blocks unknowns, coupled where A couples blocks. On the paper sample's tangents
/// (16 634 unknowns, blocks of 32 nodes, bench/README.md) BiCGSTAB needs 6 to 21 iterations
/// with the defaults (18 modes, 20 sweeps), against 786 to 2047 with the block diagonal alone,
/// which does not converge in 5000 at 0 and 50 % compression; the set-up costs modes x sweeps
/// products by A and block solves.
class TwoLevelBlockLu {
  public:
    TwoLevelBlockLu() = default;

    void set_block(Index block) { m_smoother.set_block(block); }
    void set_modes(Index modes) {
        require(modes >= 1, "TwoLevelBlockLu: modes per block", modes, ">= 1");
        m_modes = modes;
    }
    void set_sweeps(int sweeps) {
        require(sweeps >= 0, "TwoLevelBlockLu: relaxation sweeps", sweeps, ">= 0");
        m_sweeps = sweeps;
    }
    Index block() const noexcept { return m_smoother.block(); }
    /// Unknowns of the coarse problem at the last factorisation.
    Index coarse_size() const noexcept { return m_z.cols(); }

    template<class M>
    TwoLevelBlockLu& analyzePattern(const M& a) {
        m_smoother.analyzePattern(a);
        m_info = m_smoother.info();
        return *this;
    }
    template<class M>
    TwoLevelBlockLu& factorize(const M& a) {
        m_a = a;
        m_smoother.factorize(m_a);
        m_info = m_smoother.info();
        if (m_info == Eigen::Success) {
            build_coarse();
        }
        return *this;
    }
    template<class M>
    TwoLevelBlockLu& compute(const M& a) {
        analyzePattern(a);
        return m_info == Eigen::Success ? factorize(a) : *this;
    }
    Eigen::ComputationInfo info() const noexcept { return m_info; }

    template<class Rhs>
    Vector solve(const Rhs& b) const {
        const Vector r = b;
        Vector y = coarse_correction(r);
        y += m_smoother.solve(r - m_a * y);
        y += coarse_correction(r - m_a * y);
        return y;
    }

  private:
    /// A pseudo-random start in [-1/2, 1/2) for unknown i and mode c (splitmix64 of both).
    static double start(Index i, Index c) noexcept {
        std::uint64_t x = static_cast<std::uint64_t>(i) * 0x9E3779B97F4A7C15ULL
                          + static_cast<std::uint64_t>(c + 1) * 0xD1B54A32D192ED03ULL;
        x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
        x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
        x ^= x >> 31;
        return static_cast<double>(x >> 11) * 0x1.0p-53 - 0.5;
    }

    /// Orthonormalises each block's rows of @p x (modified Gram-Schmidt, twice); a column that
    /// vanishes within a block (dependent on the others there) is zeroed there.
    void orthonormalise(Eigen::MatrixXd& x) const {
        const Index n = x.rows();
        const Index bs = block();
        for (Index lo = 0; lo < n; lo += bs) {
            const Index len = std::min(bs, n - lo);
            auto xb = x.middleRows(lo, len);
            for (Index c = 0; c < xb.cols(); ++c) {
                const double before = xb.col(c).norm();
                for (int pass = 0; pass < 2; ++pass) {
                    for (Index k = 0; k < c; ++k) {
                        xb.col(c) -= xb.col(k).dot(xb.col(c)) * xb.col(k);
                    }
                }
                const double after = xb.col(c).norm();
                if (after > 1e-10 * before && after > 0) {
                    xb.col(c) /= after;
                } else {
                    xb.col(c).setZero();
                }
            }
        }
    }

    void build_coarse() {
        const Index n = m_a.rows();
        const Index bs = block();
        const Index k = std::min(m_modes, bs);
        Eigen::MatrixXd x(n, k);
        for (Index c = 0; c < k; ++c) {
            for (Index i = 0; i < n; ++i) {
                x(i, c) = start(i, c);
            }
        }
        for (int s = 0; s < m_sweeps; ++s) {
            for (Index c = 0; c < k; ++c) {
                const Vector ax = m_a * x.col(c);
                x.col(c) -= 0.5 * m_smoother.solve(ax);
                const double norm = x.col(c).norm();
                if (norm > 0) {
                    x.col(c) /= norm;
                }
            }
        }
        orthonormalise(x);
        // Z: one column per block and mode, nonzero on that block's rows only.
        std::vector<Eigen::Triplet<double>> t;
        t.reserve(static_cast<std::size_t>(n * k));
        Index col = 0;
        for (Index lo = 0; lo < n; lo += bs) {
            const Index len = std::min(bs, n - lo);
            for (Index c = 0; c < k; ++c) {
                if (x.col(c).segment(lo, len).squaredNorm() == 0) {
                    continue;
                }
                for (Index i = lo; i < lo + len; ++i) {
                    t.emplace_back(static_cast<int>(i), static_cast<int>(col), x(i, c));
                }
                ++col;
            }
        }
        m_z.resize(n, col);
        m_z.setFromTriplets(t.begin(), t.end());
        m_z.makeCompressed();
        const SparseMatrix az = m_a * m_z;
        const SparseMatrix e = m_z.transpose() * az;
        m_coarse.compute(e);
        m_info = m_coarse.info();
    }

    Vector coarse_correction(const Vector& r) const {
        const Vector rc = m_z.transpose() * r;
        return m_z * m_coarse.solve(rc);
    }

    SparseMatrix m_a;
    BlockDiagonalLu m_smoother;
    SparseMatrix m_z;
    mutable Eigen::SparseLU<SparseMatrix, Eigen::COLAMDOrdering<int>> m_coarse;
    Index m_modes = 18;
    int m_sweeps = 20;
    Eigen::ComputationInfo m_info = Eigen::InvalidInput;
};

/// A x = b by BiCGSTAB (H. A. van der Vorst, SIAM J. Sci. Stat. Comput. 13(2), 1992; Eigen's)
/// preconditioned by @p Preconditioner (BlockDiagonalLu or TwoLevelBlockLu, blocks of `block`
/// consecutive unknowns), to a relative residual of tolerance() in at most max_iterations()
/// iterations; a solve that does not get there sets info() to NoConvergence. iterations() and
/// error() tell how the last solve went. In Eigen's interface, a LinearSolver model.
template<class Preconditioner>
class PreconditionedBicgstab {
  public:
    explicit PreconditionedBicgstab(
        Index block = 288, double tolerance = 1e-10, Index max_iterations = 5000) {
        require(
            std::isfinite(tolerance) && tolerance > 0 && tolerance < 1,
            "PreconditionedBicgstab: tolerance", tolerance, "in (0, 1)");
        require(max_iterations >= 1, "PreconditionedBicgstab: iterations", max_iterations, ">= 1");
        m_solver.preconditioner().set_block(block);
        m_solver.setTolerance(tolerance);
        m_solver.setMaxIterations(max_iterations);
    }

    void analyzePattern(const SparseMatrix& a) {
        m_a = a;
        m_solver.analyzePattern(m_a);
        m_info = m_solver.info();
    }
    void factorize(const SparseMatrix& a) {
        m_a = a;
        m_solver.factorize(m_a);
        m_info = m_solver.info();
    }
    void compute(const SparseMatrix& a) {
        m_a = a;
        m_solver.compute(m_a);
        m_info = m_solver.info();
    }
    Eigen::ComputationInfo info() const noexcept { return m_info; }

    Vector solve(const Vector& b) {
        Vector x = m_solver.solve(b);
        m_info = m_solver.info();
        return x;
    }

    Index iterations() const { return m_solver.iterations(); }
    double error() const { return m_solver.error(); }
    double tolerance() const { return m_solver.tolerance(); }
    Index max_iterations() const { return m_solver.maxIterations(); }
    /// The preconditioner, to set before compute() (TwoLevelBlockLu::set_modes()).
    Preconditioner& preconditioner() { return m_solver.preconditioner(); }
    const Preconditioner& preconditioner() const { return m_solver.preconditioner(); }

  private:
    SparseMatrix m_a;
    Eigen::BiCGSTAB<SparseMatrix, Preconditioner> m_solver;
    Eigen::ComputationInfo m_info = Eigen::InvalidInput;
};

/// BiCGSTAB with the block-diagonal LU (one level).
using BlockJacobiBicgstab = PreconditionedBicgstab<BlockDiagonalLu>;
/// BiCGSTAB with the block-diagonal LU and the coarse space of the slowest errors (two levels).
using TwoLevelBicgstab = PreconditionedBicgstab<TwoLevelBlockLu>;

static_assert(LinearSolver<BlockJacobiBicgstab>);
static_assert(LinearSolver<TwoLevelBicgstab>);

} // namespace tangle::solver
