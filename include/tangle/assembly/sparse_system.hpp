#pragma once
/// @file
/// @brief Sparse tangent and residual of the reduced problem, assembled through a pattern
/// built once and reused: every registered block knows where its entries live.

#include <tangle/assembly/dof_map.hpp>
#include <tangle/core/error.hpp>
#include <tangle/core/types.hpp>

#include <Eigen/SparseCore>

#include <algorithm>
#include <span>
#include <vector>

namespace tangle::assembly {

/// Handle of a block of DOFs registered in a SparseSystem's pattern.
using BlockId = Index;

/// The reduced system K du = -r.
///
/// Usage: reset() with the DOF map, add_block() for every element (full DOF indices; the DOF
/// map turns them into reduced ones, dropping prescribed DOFs), finalize_pattern(); then, each
/// Newton iteration: set_zero(), add() per block, and solve. The matrix is stored in full
/// (both triangles), compressed column-major, so that symmetric and unsymmetric solvers can
/// read it; adding a block costs one indexed add per entry (no search, no allocation).
class SparseSystem {
  public:
    using Matrix = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;

    /// Starts a new pattern over the free unknowns of @p dofs (kept by reference).
    void reset(const DofMap& dofs) {
        m_dofs = &dofs;
        m_n = dofs.free_size();
        m_block_dofs.clear();
        m_block_full.clear();
        m_block_start.assign(1, 0);
        m_slots.clear();
        m_slot_start.assign(1, 0);
        m_pattern_ready = false;
        m_rhs = Vector::Zero(m_n);
    }

    Index size() const noexcept { return m_n; }

    /// Registers a block of full DOFs; returns its handle.
    BlockId add_block(std::span<const Index> full_dofs) {
        require(m_dofs != nullptr, "SparseSystem::add_block: DOF map", "none", "reset() first");
        const auto& red = m_dofs->reduced_indices();
        for (const Index i : full_dofs) {
            if (i < 0 || i >= m_dofs->full_size()) {
                throw InvalidArgument(detail::concat(
                    "SparseSystem::add_block: DOF index = ", i, ": expected 0 <= index < ",
                    m_dofs->full_size()));
            }
            m_block_dofs.push_back(red[static_cast<std::size_t>(i)]);
            m_block_full.push_back(i);
        }
        m_block_start.push_back(static_cast<Index>(m_block_dofs.size()));
        m_pattern_ready = false;
        return static_cast<BlockId>(m_block_start.size()) - 2;
    }

    /// Builds the compressed pattern and the slot table of every block.
    void finalize_pattern() {
        std::vector<Eigen::Triplet<double, int>> triplets;
        const Index nb = blocks();
        for (Index b = 0; b < nb; ++b) {
            const auto d = block(b);
            for (const Index j : d) {
                if (j < 0) {
                    continue;
                }
                for (const Index i : d) {
                    if (i >= 0) {
                        triplets.emplace_back(static_cast<int>(i), static_cast<int>(j), 0.0);
                    }
                }
            }
        }
        // Keep the diagonal in the pattern even for unknowns no block touches: a solver then
        // reports them as singular instead of reading out of the pattern.
        for (Index i = 0; i < m_n; ++i) {
            triplets.emplace_back(static_cast<int>(i), static_cast<int>(i), 0.0);
        }
        m_matrix.resize(m_n, m_n);
        m_matrix.setFromTriplets(triplets.begin(), triplets.end());
        m_matrix.makeCompressed();
        m_slots.clear();
        m_slot_start.assign(1, 0);
        const int* outer = m_matrix.outerIndexPtr();
        const int* inner = m_matrix.innerIndexPtr();
        for (Index b = 0; b < nb; ++b) {
            const auto d = block(b);
            for (const Index j : d) {
                for (const Index i : d) {
                    int slot = -1;
                    if (i >= 0 && j >= 0) {
                        const int* first = inner + outer[j];
                        const int* last = inner + outer[j + 1];
                        const int* it = std::lower_bound(first, last, static_cast<int>(i));
                        slot = static_cast<int>(it - inner);
                    }
                    m_slots.push_back(slot);
                }
            }
            m_slot_start.push_back(static_cast<Index>(m_slots.size()));
        }
        m_pattern_ready = true;
        ++m_pattern_version;
    }

    /// Incremented at every finalize_pattern(): solvers redo their symbolic analysis only
    /// when it changes.
    std::size_t pattern_version() const noexcept { return m_pattern_version; }

    bool pattern_ready() const noexcept { return m_pattern_ready; }
    Index blocks() const noexcept { return static_cast<Index>(m_block_start.size()) - 1; }
    Index nonzeros() const noexcept { return m_matrix.nonZeros(); }

    /// Zeroes the residual, and the matrix values when @p matrix.
    void set_zero(bool matrix) {
        m_rhs.setZero();
        if (m_collect_full) {
            m_full.setZero(m_dofs->full_size());
        }
        m_want_matrix = matrix;
        if (matrix) {
            require(
                m_pattern_ready, "SparseSystem::set_zero: pattern", "not finalized",
                "finalize_pattern() first");
            std::fill_n(m_matrix.valuePtr(), m_matrix.nonZeros(), 0.0);
        }
    }

    /// Whether the current assembly needs the matrix (terms may skip their tangent otherwise).
    bool wants_matrix() const noexcept { return m_want_matrix; }

    /// Adds a block's residual contribution fe (and its tangent ke when the matrix is wanted).
    template<class VecE, class MatE>
    void add(BlockId b, const VecE& fe, const MatE& ke) {
        const auto d = block(b);
        const auto n = static_cast<Index>(d.size());
        if (m_collect_full) {
            collect(b, fe);
        }
        for (Index a = 0; a < n; ++a) {
            if (d[static_cast<std::size_t>(a)] >= 0) {
                m_rhs[d[static_cast<std::size_t>(a)]] += fe[a];
            }
        }
        if (!m_want_matrix) {
            return;
        }
        const int* slot = m_slots.data() + m_slot_start[static_cast<std::size_t>(b)];
        double* values = m_matrix.valuePtr();
        for (Index j = 0; j < n; ++j) {
            for (Index i = 0; i < n; ++i, ++slot) {
                if (*slot >= 0) {
                    values[*slot] += ke(i, j);
                }
            }
        }
    }

    /// Adds a residual contribution only.
    template<class VecE>
    void add_vector(BlockId b, const VecE& fe) {
        const auto d = block(b);
        if (m_collect_full) {
            collect(b, fe);
        }
        for (std::size_t a = 0; a < d.size(); ++a) {
            if (d[a] >= 0) {
                m_rhs[d[a]] += fe[static_cast<Index>(a)];
            }
        }
    }

    /// Adds value to the residual entry of one full DOF (dropped if prescribed).
    void add_to_residual(Index full_dof, double value) {
        if (m_collect_full) {
            m_full[full_dof] += value;
        }
        const Index r = m_dofs->reduced(full_dof);
        if (r >= 0) {
            m_rhs[r] += value;
        }
    }

    const Matrix& matrix() const noexcept { return m_matrix; }
    Matrix& matrix() noexcept { return m_matrix; }
    /// The residual r = f_int - f_ext in reduced form.
    const Vector& residual() const noexcept { return m_rhs; }
    Vector& residual() noexcept { return m_rhs; }
    const DofMap& dofs() const noexcept { return *m_dofs; }

    /// While on, every assembly also keeps the residual per full DOF (prescribed and tied
    /// ones included): the reactions at supports, the forces on each fibre.
    void collect_full_residual(bool on) noexcept { m_collect_full = on; }
    /// Residual per full DOF of the last assembly made with collect_full_residual(true).
    const Vector& full_residual() const noexcept { return m_full; }

  private:
    template<class VecE>
    void collect(BlockId b, const VecE& fe) {
        const auto ub = static_cast<std::size_t>(b);
        const Index* f = m_block_full.data() + m_block_start[ub];
        const auto n = m_block_start[ub + 1] - m_block_start[ub];
        for (Index a = 0; a < n; ++a) {
            m_full[f[a]] += fe[a];
        }
    }

    std::span<const Index> block(Index b) const noexcept {
        const auto ub = static_cast<std::size_t>(b);
        return {
            m_block_dofs.data() + m_block_start[ub],
            static_cast<std::size_t>(m_block_start[ub + 1] - m_block_start[ub])};
    }

    const DofMap* m_dofs = nullptr;
    Index m_n = 0;
    std::vector<Index> m_block_dofs;
    std::vector<Index> m_block_full;
    std::vector<Index> m_block_start{0};
    std::vector<int> m_slots;
    std::vector<Index> m_slot_start{0};
    Matrix m_matrix;
    Vector m_rhs;
    bool m_pattern_ready = false;
    bool m_want_matrix = true;
    bool m_collect_full = false;
    Vector m_full;
    std::size_t m_pattern_version = 0;
};

} // namespace tangle::assembly
