#pragma once
/// @file
/// @brief Sparse tangent and residual of the reduced problem, assembled through a pattern
/// built once and reused: every registered block knows where its entries live.

#include <tangle/assembly/detail/pattern_slack.hpp>
#include <tangle/assembly/dof_map.hpp>
#include <tangle/core/error.hpp>
#include <tangle/core/parallel.hpp>
#include <tangle/core/types.hpp>
#include <tangle/io/checkpoint.hpp>

#include <Eigen/SparseCore>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstddef>
#include <istream>
#include <numeric>
#include <ostream>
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
/// read it; adding a block costs one indexed add per entry (no search, no allocation). Blocks
/// that never change (the fibres' elements) can be kept: keep_blocks() after registering them,
/// then for each new set of the others drop_unkept_blocks(), add_block() for each,
/// finalize_pattern() (which then merges only the new blocks' rows into the kept pattern, or,
/// with a pattern slack, keeps the pattern when the new blocks fit in it: set_pattern_slack()).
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
        m_kept = 0;
        m_kept_valid = false;
        m_rhs = Vector::Zero(m_n);
        m_reaction_slot.assign(static_cast<std::size_t>(dofs.full_size()), -1);
        m_reactions.resize(0);
        m_row_of_slot.clear();
        m_reaction_rows.clear();
        m_memory.forget();
        m_adopted = m_adopted && m_prev_outer.size() == static_cast<std::size_t>(m_n) + 1;
    }

    /// The pattern slack s: 0, the default, gives every set of blocks its exact pattern, except
    /// that a set with the same pattern as the current one keeps it (and its version). With
    /// s > 0 and kept blocks (keep_blocks()), finalize_pattern() keeps the current pattern P
    /// for a new set of later blocks whose entries all lie in P, while P has at most (1 + s)
    /// times the entries of their exact pattern E: only the new blocks' slots are computed
    /// and the pattern version stays. Otherwise it builds E and widens it to its union with P
    /// when the union has at most (1 + s) times E's entries. These are the rules of
    /// solver::Factorization for its analysed pattern (Factorization::set_pattern_slack()); a
    /// factorisation without a slack of its own then analyses the system's pattern whenever its
    /// version changes, neither embeds the matrix in a larger analysis nor scatters its values,
    /// and compares nothing while the pattern is kept.
    void set_pattern_slack(double slack) {
        require(std::isfinite(slack) && slack >= 0, "SparseSystem: pattern slack", slack, ">= 0");
        m_slack = slack;
    }
    double pattern_slack() const noexcept { return m_slack; }

    /// Takes the pattern (@p outer, @p rows: column pointers and sorted rows, a square
    /// pattern) as the current one that the next finalize_pattern() widens to (see
    /// set_pattern_slack()), kept over a reset() to as many unknowns (restore_pattern() adopts
    /// the one a checkpoint saved). Throws InvalidArgument on a malformed pattern.
    void adopt_pattern(std::span<const int> outer, std::span<const int> rows);

    /// Writes the pattern the next build keeps or widens to (set_pattern_slack(): the current
    /// one, or one adopted and not built on yet; none before the first build), so that a run
    /// continued from a checkpoint builds the same patterns, hence the same analyses and
    /// factors, as the run that wrote it.
    void save_pattern(std::ostream& out) const;

    /// Reads what save_pattern() wrote and adopts it (adopt_pattern(); nothing if it saved
    /// none). Throws InvalidArgument on a malformed record.
    void restore_pattern(std::istream& in);

    /// Calls of finalize_pattern() that kept the current pattern (set_pattern_slack()).
    Index patterns_kept() const noexcept { return m_patterns_kept; }

    /// Keeps, at every assembly, the residual at these prescribed full DOFs (the reactions of
    /// the supports, with the opposite sign): reactions(). Call after reset(); free DOFs in the
    /// list are ignored.
    void track_reactions(std::span<const Index> full_dofs) {
        require(
            m_dofs != nullptr, "SparseSystem::track_reactions: DOF map", "none", "reset() first");
        Index n = 0;
        for (const Index i : full_dofs) {
            require(
                i >= 0 && i < m_dofs->full_size(), "SparseSystem::track_reactions: DOF index", i,
                "0 <= index < the full size");
            if (m_dofs->reduced(i) < 0 && m_reaction_slot[static_cast<std::size_t>(i)] < 0) {
                m_reaction_slot[static_cast<std::size_t>(i)] = static_cast<int>(n++);
            }
        }
        m_reactions = Vector::Zero(n);
        m_row_of_slot.assign(static_cast<std::size_t>(n), -1);
        m_reaction_rows.clear();
    }
    /// The residual at the tracked prescribed DOFs (track_reactions) of the last assembly.
    const Vector& reactions() const noexcept { return m_reactions; }

    /// The reaction at one tracked prescribed DOF (reactions()): what the terms added so far in
    /// the current assembly, all of them once it is done. Throws InvalidArgument for a DOF
    /// whose reaction is not tracked.
    double reaction(Index full_dof) const { return m_reactions[reaction_slot(full_dof)]; }

    /// One entry of a tangent row: a reduced column and a value (a column may repeat; the
    /// row is the sum).
    struct RowEntry {
        Index column;
        double value;
    };

    /// Keeps, at every assembly of the matrix, the tangent's row at these prescribed DOFs, whose
    /// reactions must be tracked (track_reactions()): the derivatives of their reactions with
    /// respect to the free unknowns, which the reduced matrix leaves out (reaction_row()). For
    /// a term whose forces depend on a reaction (friction on a held end, the reaction its
    /// normal force). Call after track_reactions(); a later reset() forgets the rows.
    void track_reaction_rows(std::span<const Index> full_dofs) {
        for (const Index i : full_dofs) {
            const auto slot = static_cast<std::size_t>(reaction_slot(i));
            if (m_row_of_slot[slot] < 0) {
                m_row_of_slot[slot] = static_cast<int>(m_reaction_rows.size());
                m_reaction_rows.emplace_back();
            }
        }
    }

    /// Whether track_reaction_rows() keeps any row (add() then appends to shared lists: one
    /// thread at a time).
    bool tracks_reaction_rows() const noexcept { return !m_reaction_rows.empty(); }

    /// The tangent's row at a prescribed DOF of track_reaction_rows(), as the terms added so far
    /// in the current assembly of the matrix left it. Throws InvalidArgument for a DOF whose
    /// row is not tracked.
    std::span<const RowEntry> reaction_row(Index full_dof) const {
        const int row = m_row_of_slot[static_cast<std::size_t>(reaction_slot(full_dof))];
        require(
            row >= 0, "SparseSystem::reaction_row: prescribed DOF", full_dof,
            "a DOF of track_reaction_rows()");
        return m_reaction_rows[static_cast<std::size_t>(row)];
    }

    /// Adds @p value to the matrix entry (@p row, @p column) of the reduced unknowns, which the
    /// pattern must hold (a block registered with both). A search in the column: for the few
    /// entries that couple a term to the rows of reaction_row(), not for element blocks.
    void add_entry(Index row, Index column, double value) {
        require(
            m_pattern_ready && row >= 0 && row < m_n && column >= 0 && column < m_n,
            "SparseSystem::add_entry: entry", tangle::detail::concat(row, ", ", column),
            "a reduced entry of a finalized pattern");
        const int* outer = m_matrix.outerIndexPtr();
        const int* first = m_matrix.innerIndexPtr() + outer[column];
        const int* last = m_matrix.innerIndexPtr() + outer[column + 1];
        const int* at = std::lower_bound(first, last, static_cast<int>(row));
        require(
            at != last && *at == row, "SparseSystem::add_entry: entry",
            tangle::detail::concat(row, ", ", column), "an entry of the pattern");
        m_matrix.valuePtr()[outer[column] + (at - first)] += value;
    }

    Index size() const noexcept { return m_n; }

    /// Registers a block of full DOFs; returns its handle.
    BlockId add_block(std::span<const Index> full_dofs) {
        require(m_dofs != nullptr, "SparseSystem::add_block: DOF map", "none", "reset() first");
        const auto& red = m_dofs->reduced_indices();
        for (const Index i : full_dofs) {
            if (i < 0 || i >= m_dofs->full_size()) {
                throw InvalidArgument(tangle::detail::concat(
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

    /// Builds the compressed pattern and the slot table of every block (build(); with kept
    /// blocks, merge_unkept()).
    void finalize_pattern();

    /// Makes the blocks registered so far the lasting part of the pattern (the fibres' elements,
    /// whose blocks never change): drop_unkept_blocks() then removes only the blocks registered
    /// after this call, and finalize_pattern() builds the kept blocks' rows and slots once and,
    /// for every later set of blocks, merges the new rows into them: a column no later block
    /// holds is copied and its kept slots shifted; only the later blocks' columns are sorted
    /// again. The pattern and the slots are those of a build from scratch.
    void keep_blocks() {
        m_kept = blocks();
        m_kept_valid = false;
        m_pattern_ready = false;
    }

    /// Removes the blocks registered after keep_blocks() (their handles become invalid), keeping
    /// the kept ones and their pattern; @p dofs is the DOF map of reset() or a copy of it (a
    /// copied model's own), kept by reference from now on.
    void drop_unkept_blocks(const DofMap& dofs) {
        require(
            m_dofs != nullptr && dofs.free_size() == m_n
                && static_cast<std::size_t>(dofs.full_size()) == m_reaction_slot.size(),
            "SparseSystem::drop_unkept_blocks: free unknowns of the DOF map", dofs.free_size(),
            "those of reset()'s map (and as many DOFs)");
        m_dofs = &dofs;
        const auto k = static_cast<std::size_t>(m_kept);
        m_block_dofs.resize(static_cast<std::size_t>(m_block_start[k]));
        m_block_full.resize(static_cast<std::size_t>(m_block_start[k]));
        m_block_start.resize(k + 1);
        m_pattern_ready = false;
    }

    /// Blocks made lasting by keep_blocks() (0 after reset()).
    Index kept_blocks() const noexcept { return m_kept; }

    /// Identity of the pattern, new at every finalize_pattern() and unique in the process
    /// (0 before the first): equal versions of any two systems mean the same pattern (a copy of
    /// a system keeps its version until it builds its own). Solvers redo their symbolic analysis
    /// when it changes.
    std::size_t pattern_version() const noexcept { return m_pattern_version; }

    /// Whether the blocks registered since reset() have their pattern (finalize_pattern()).
    bool pattern_ready() const noexcept { return m_pattern_ready; }
    Index blocks() const noexcept { return static_cast<Index>(m_block_start.size()) - 1; }
    Index nonzeros() const noexcept { return m_matrix.nonZeros(); }

    /// Zeroes the residual, and the matrix values when @p matrix.
    void set_zero(bool matrix) {
        m_rhs.setZero();
        m_reactions.setZero();
        if (m_collect_full) {
            m_full.setZero(m_dofs->full_size());
        }
        m_want_matrix = matrix;
        if (matrix) {
            require(
                m_pattern_ready, "SparseSystem::set_zero: pattern", "not finalized",
                "finalize_pattern() first");
            double* values = m_matrix.valuePtr();
            const Index entries = m_matrix.nonZeros();
            if (entries < parallel_entries) {
                std::fill_n(values, entries, 0.0);
            } else {
                parallel::for_each_part([&](Index part, Index parts) {
                    const Index lo = entries * part / parts;
                    const Index hi = entries * (part + 1) / parts;
                    std::fill(values + lo, values + hi, 0.0);
                });
            }
            for (auto& row : m_reaction_rows) {
                row.clear();
            }
        }
    }

    /// Whether the current assembly needs the matrix (terms may skip their tangent otherwise).
    bool wants_matrix() const noexcept { return m_want_matrix; }

    /// Adds a block's residual contribution fe (and its tangent ke when the matrix is wanted).
    /// Blocks that share no DOF (full or reduced) may be added from several threads at once,
    /// unless reaction rows are tracked (tracks_reaction_rows()).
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
            } else if (m_reactions.size() > 0) {
                react(b, a, fe[a]);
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
        if (!m_reaction_rows.empty()) {
            keep_rows(b, ke);
        }
    }

    /// What add_blocks() reads of one block: its handle (negative: nothing to add), its
    /// residual contribution and, when the matrix is wanted, its tangent.
    template<class VecE, class MatE>
    struct BlockTerms {
        BlockId block = -1;
        const VecE* fe = nullptr;
        const MatE* ke = nullptr;
    };

    /// Adds the contributions of many blocks, as add() would one by one in their order:
    /// item(k) for k in [0, count) gives a BlockTerms. The residual and the reactions are
    /// summed on the calling thread; the matrix entries on the threads, each thread the
    /// columns of its own share of the matrix (parallel::for_each_part), reading every block in
    /// order and adding its entries in those columns. Every entry therefore sums the blocks in
    /// the order add() does, and the matrix is the same bit for bit for any number of threads.
    /// item must be callable from several threads at once.
    template<class Item>
    void add_blocks(Index count, Item&& item) {
        for (Index k = 0; k < count; ++k) {
            const auto t = item(k);
            if (t.block < 0) {
                continue;
            }
            add_vector(t.block, *t.fe);
            if (m_want_matrix && !m_reaction_rows.empty()) {
                keep_rows(t.block, *t.ke);
            }
        }
        if (!m_want_matrix) {
            return;
        }
        double* values = m_matrix.valuePtr();
        const Index columns = m_n;
        auto scatter = [&](Index part, Index parts) {
            const Index lo = columns * part / parts;
            const Index hi = columns * (part + 1) / parts;
            for (Index k = 0; k < count; ++k) {
                const auto t = item(k);
                if (t.block < 0) {
                    continue;
                }
                const auto d = block(t.block);
                const auto n = static_cast<Index>(d.size());
                const int* slot = m_slots.data() + m_slot_start[static_cast<std::size_t>(t.block)];
                const auto& ke = *t.ke;
                for (Index j = 0; j < n; ++j, slot += n) {
                    const Index c = d[static_cast<std::size_t>(j)];
                    if (c < lo || c >= hi) {
                        continue;
                    }
                    for (Index i = 0; i < n; ++i) {
                        if (slot[i] >= 0) {
                            values[slot[i]] += ke(i, j);
                        }
                    }
                }
            }
        };
        if (m_matrix.nonZeros() < parallel_entries) {
            scatter(0, 1);
        } else {
            parallel::for_each_part(scatter);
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
            } else if (m_reactions.size() > 0) {
                react(b, static_cast<Index>(a), fe[static_cast<Index>(a)]);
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
        } else if (const int slot = m_reaction_slot[static_cast<std::size_t>(full_dof)];
                   slot >= 0) {
            m_reactions[slot] += value;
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
    /// Matrix entries below which set_zero() and add_blocks() stay on the calling thread (a
    /// parallel region costs a few microseconds, zeroing 2^16 entries about ten).
    static constexpr Index parallel_entries = Index{1} << 16;

    /// The pattern of blocks [0, last): column pointers @p outer, sorted rows @p rows (the
    /// diagonal in every column, kept even for unknowns no block touches: a solver then reports
    /// them as singular instead of reading out of the pattern), and the slots of those blocks
    /// (block b's from m_slot_start[b] in @p slots). Column by column: the
    /// blocks that hold a column (an incidence list built by counting) give its rows, gathered
    /// with a marker array and sorted; then each block's slots in that column are read off a
    /// row-to-slot map. Every step is linear in the entries of the blocks (no global sort of
    /// triplets, no search), and the buffers are members, reused from one contact set to the
    /// next: a first version that sorted a fresh triplet list took a quarter of the run time of
    /// the paper sample at 85 % (a tenth of it in page faults).
    void
    build(Index last, std::vector<int>& outer, std::vector<int>& rows, std::vector<int>& slots);

    /// Incidence of the columns in blocks [first, last): for each column, the blocks holding it
    /// and the column's position in each (m_col_blocks from m_col_count[j] to m_col_count[j+1]).
    void incidence(Index first, Index last);

    /// Appends to @p rows the rows of column @p j's blocks (current incidence) not yet marked
    /// with j in m_marker, marking them.
    void gather_rows(std::size_t j, std::vector<int>& rows);

    /// m_slot_start of every block: entry (i, j) of block b, stored column-major within the
    /// block (as add() reads them), at m_slot_start[b] + j n_b + i.
    void slot_layout();

    /// The slots in column @p j of the blocks of the current incidence, read off m_marker (row
    /// to slot for column j), into slots[m_slot_start[b] + ...].
    void fill_slots(std::size_t j, int* slots);

    /// The pattern of every block from the kept blocks' (m_kept_outer, m_kept_rows,
    /// m_kept_slots) and the blocks registered after them.
    void merge_unkept();

    /// The slots of the blocks after the kept ones in the current pattern (the kept ones' stay);
    /// false when an entry is outside it or the pattern has more than (1 + slack) times the
    /// entries of the exact one (set_pattern_slack()).
    bool place_unkept();

    /// The exact pattern just built widened to its union with the previous one (m_prev_outer,
    /// m_prev_rows) when the union has at most (1 + slack) times its entries; the slots follow.
    void widen_to_previous();

    /// The slot of a tracked reaction (track_reactions()), or an InvalidArgument.
    int reaction_slot(Index full_dof) const {
        const int slot =
            full_dof >= 0 && static_cast<std::size_t>(full_dof) < m_reaction_slot.size()
                ? m_reaction_slot[static_cast<std::size_t>(full_dof)]
                : -1;
        require(
            slot >= 0, "SparseSystem: reaction of DOF", full_dof,
            "a prescribed DOF of track_reactions()");
        return slot;
    }

    /// The rows of block b's tangent @p ke at its prescribed DOFs of track_reaction_rows(),
    /// their free columns, into m_reaction_rows.
    template<class MatE>
    void keep_rows(BlockId b, const MatE& ke) {
        const auto d = block(b);
        const Index* full = m_block_full.data() + m_block_start[static_cast<std::size_t>(b)];
        const auto n = static_cast<Index>(d.size());
        for (Index a = 0; a < n; ++a) {
            if (d[static_cast<std::size_t>(a)] >= 0) {
                continue;
            }
            const int slot = m_reaction_slot[static_cast<std::size_t>(full[a])];
            const int k = slot < 0 ? -1 : m_row_of_slot[static_cast<std::size_t>(slot)];
            if (k < 0) {
                continue;
            }
            auto& row = m_reaction_rows[static_cast<std::size_t>(k)];
            for (Index j = 0; j < n; ++j) {
                if (d[static_cast<std::size_t>(j)] >= 0) {
                    row.push_back({d[static_cast<std::size_t>(j)], ke(a, j)});
                }
            }
        }
    }

    /// Entry a of block b, a prescribed DOF: into its reaction, if tracked.
    void react(BlockId b, Index a, double value) {
        const Index full =
            m_block_full[static_cast<std::size_t>(m_block_start[static_cast<std::size_t>(b)] + a)];
        if (const int slot = m_reaction_slot[static_cast<std::size_t>(full)]; slot >= 0) {
            m_reactions[slot] += value;
        }
    }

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
    std::vector<int> m_reaction_slot; ///< per full DOF: its entry in m_reactions, or -1
    Vector m_reactions;
    std::vector<int> m_row_of_slot; ///< per reaction: its row in m_reaction_rows, or -1
    std::vector<std::vector<RowEntry>> m_reaction_rows; ///< track_reaction_rows()
    /// A new pattern identity, unique in the process (never 0): one counter for every
    /// SparseSystem, so that two systems never share an identity for different patterns.
    static std::size_t next_pattern_version() noexcept {
        static std::atomic<std::size_t> last{0};
        return last.fetch_add(1, std::memory_order_relaxed) + 1;
    }

    std::size_t m_pattern_version = 0;
    // Work space of finalize_pattern(), kept between calls.
    struct ColumnBlock {
        int block;
        int position;
    };
    std::vector<std::size_t> m_col_count;
    std::vector<std::size_t> m_fill;
    std::vector<ColumnBlock> m_col_blocks;
    std::vector<Index> m_marker;
    std::vector<int> m_rows;
    std::vector<int> m_outer;
    // The kept blocks (keep_blocks()) and their pattern, built once.
    Index m_kept = 0;
    bool m_kept_valid = false;
    std::vector<int> m_kept_outer;
    std::vector<int> m_kept_rows;
    std::vector<int> m_kept_slots;
    std::vector<int> m_kept_position; ///< per kept entry: its place in the merged pattern
    // The pattern slack (set_pattern_slack()): the current pattern's memory, the previous (or
    // adopted) pattern a build is widened to, and the union's work space.
    double m_slack = 0;
    detail::PatternMemory m_memory;
    bool m_adopted = false;
    Index m_patterns_kept = 0;
    std::vector<int> m_prev_outer;
    std::vector<int> m_prev_rows;
    std::vector<int> m_union_outer;
    std::vector<int> m_union_rows;
    std::vector<int> m_union_position;
};

} // namespace tangle::assembly

// The definitions of the pattern builders.
#include <tangle/assembly/detail/sparse_system_patterns.hpp>
