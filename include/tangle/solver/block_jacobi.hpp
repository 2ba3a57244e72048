#pragma once
/// @file
/// @brief An iterative LinearSolver for tangents too large to factorise: BiCGSTAB (Eigen's)
/// preconditioned by the exact LU of the tangent's block diagonal, blocks of consecutive
/// unknowns (pieces of fibres: the unknowns are numbered fibre by fibre), the couplings
/// between blocks (the contacts, and the fibres' continuations across the blocks' bounds) left
/// to the Krylov iterations.

#include <tangle/core/error.hpp>
#include <tangle/solver/concepts.hpp>
#include <tangle/solver/symmetric_pattern_lu.hpp>

#include <Eigen/IterativeLinearSolvers>

#include <cmath>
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

/// A x = b by BiCGSTAB (H. A. van der Vorst, SIAM J. Sci. Stat. Comput. 13(2), 1992; Eigen's)
/// preconditioned by BlockDiagonalLu, to a relative residual of tolerance() in at most
/// max_iterations() iterations; a solve that does not get there sets info() to NoConvergence.
/// iterations() and error() tell how the last solve went. In Eigen's interface, a
/// LinearSolver model.
class BlockJacobiBicgstab {
  public:
    explicit BlockJacobiBicgstab(
        Index block = 288, double tolerance = 1e-10, Index max_iterations = 5000) {
        require(
            std::isfinite(tolerance) && tolerance > 0 && tolerance < 1,
            "BlockJacobiBicgstab: tolerance", tolerance, "in (0, 1)");
        require(max_iterations >= 1, "BlockJacobiBicgstab: iterations", max_iterations, ">= 1");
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

  private:
    SparseMatrix m_a;
    Eigen::BiCGSTAB<SparseMatrix, BlockDiagonalLu> m_solver;
    Eigen::ComputationInfo m_info = Eigen::InvalidInput;
};

static_assert(LinearSolver<BlockJacobiBicgstab>);

} // namespace tangle::solver
