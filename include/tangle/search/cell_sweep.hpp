#pragma once
/// @file
/// @brief A periodic cell list in two axes with a sweep along the third: every box goes into
/// each (y, z) column it overlaps, each column is sorted on lower x and swept against itself
/// with block tests of eight boxes at a time, and a pair is kept only in the column that holds
/// the (y, z) lower corner of the two boxes' intersection.

#include <tangle/search/concepts.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <span>
#include <string_view>
#include <utility>
#include <vector>

// The block test uses AVX2 or SSE2 where the compiler targets them; TANGLE_NO_SIMD selects the
// portable scalar test (the three give the same masks, see tests/simd/). Each variant is its own
// entity, CellSweep in the inline namespace tangle::search::avx2, sse2 or scalar, so that
// translation units of one program built for different instruction sets (a -mavx2 kernel beside
// portable code) each keep their own definitions of its inline functions instead of sharing
// whichever one the linker picks. Templates that take the broad phase as a parameter with
// CellSweep as its default (contact::FibreContact, experiment::run_compression) are distinct
// specialisations per variant too; code that uses CellSweep inside a template not parameterised
// by it would not be. The headers it includes (the standard library, Eigen, the search
// concepts) stay ordinary inline code, the same for every instruction set.
#if !defined(TANGLE_NO_SIMD) && defined(__AVX2__)
#define TANGLE_CELL_SWEEP_AVX2 1
#define TANGLE_CELL_SWEEP_ISA avx2
#elif !defined(TANGLE_NO_SIMD) && defined(__SSE2__)
#define TANGLE_CELL_SWEEP_SSE2 1
#define TANGLE_CELL_SWEEP_ISA sse2
#else
#define TANGLE_CELL_SWEEP_ISA scalar
#endif
#if defined(TANGLE_CELL_SWEEP_AVX2) || defined(TANGLE_CELL_SWEEP_SSE2)
#include <immintrin.h>
#endif

namespace tangle::search {

/// Settings of the CellSweep.
struct CellSweepSettings {
    /// Column width as a multiple of the mean (y, z) box extent. Wider columns hold fewer copies
    /// of each box (about (1 + 1 / factor)^2 per box) but more boxes per scan. 0: chosen from
    /// the density by a cost model (copies built against blocks scanned), about 6 at 2 %
    /// volume fraction of the fibre soups, 4 at 10 %, 2.5 at 30 %.
    double column_factor = 0.0;
    /// Upper bound on the number of columns, as a multiple of the number of boxes.
    double max_columns_per_piece = 1.0;
};

/// The instruction-set variant of the CellSweep (see above): tangle::search::CellSweep names
/// the one of the including translation unit.
inline namespace TANGLE_CELL_SWEEP_ISA {

/// Columns of a uniform (y, z) grid over the cell (periodic axes) or over the boxes' bounds
/// (open axes). A box spanning the unwrapped columns u0..u1 along y (and z) is inserted in
/// each, the wrapped column u mod n holding the copy box - w L with w = floor(u / n), and
/// translated along a periodic x so that its lower x lies in the cell. Two entries of a column
/// meet as box_p and box_q + (w_p - w_q) L. Each column is sorted on lower x; each entry scans
/// the entries after it while their lower x is below its upper x, and the entries at the
/// column's start under the images k >= 1 of a periodic x when it reaches past the cell. A
/// (pair, image) is met in every column both copies share and kept in one: the column where
/// one of the two copies starts along y and along z (the column of the intersection's lower
/// corner, an exact integer test made with the box test).
///
/// The block test runs in single precision on the copies (rounded to nearest), with a
/// tolerance that bounds every rounding: a pair clearing it is accepted outright, one missing
/// by more is rejected, and the rare pair in between is decided by the exact double-precision
/// test shared by every model, so the pair set is BruteForce's bit for bit. Boxes of any size
/// are handled (a box longer than the cell has several copies in one column). Buffers persist
/// across builds; find_pairs() allocates nothing once the output has grown. find_pairs() only
/// reads the structure (its scratch is on the stack): concurrent calls into distinct outputs are
/// safe; build() modifies it.
class CellSweep : detail::SearchInput {
  public:
    static constexpr std::string_view name = "CellSweep";

    /// The block test compiled in: "avx2", "sse2" or "scalar".
    static constexpr std::string_view simd() noexcept {
#if defined(TANGLE_CELL_SWEEP_AVX2)
        return "avx2";
#elif defined(TANGLE_CELL_SWEEP_SSE2)
        return "sse2";
#else
        return "scalar";
#endif
    }

    CellSweep() = default;
    explicit CellSweep(CellSweepSettings s) : m_grid_settings(s) {}

    void build(
        std::span<const Piece> pieces,
        const geometry::PeriodicCell& cell,
        const SearchSettings& settings = {}) {
        // The boxes are checked in pass 1 below (one read of the input instead of two); a
        // failed build leaves an empty structure.
        m_pieces = {};
        m_cell = cell;
        m_settings = settings;
        m_dims = {1, 1};
        m_start.assign(2, 0);
        m_end.clear();
        const std::size_t n = pieces.size();
        if (n == 0) {
            return;
        }
        try {
            build_columns(pieces);
        } catch (...) {
            m_pieces = {};
            m_end.clear();
            throw;
        }
        m_pieces = pieces;
    }

  private:
    /// The columns of the boxes: their width and count (choose_columns()), the copies each
    /// column holds and the tolerances of the single-precision test (count_copies()), the
    /// copies translated into the cell (stage_copies()), each column sorted on lower x with its
    /// sentinels (sort_columns()).
    void build_columns(std::span<const Piece> pieces);
    void choose_columns(std::span<const Piece> pieces);
    void count_copies(std::span<const Piece> pieces);
    void stage_copies(std::span<const Piece> pieces);
    void sort_columns();

  public:
    void find_pairs(std::vector<CandidatePair>& out) const {
        if (m_pieces.empty()) {
            return;
        }
        const bool px = m_cell.periodic(0);
        const std::size_t n_columns = m_end.size();
        for (std::size_t c = 0; c < n_columns; ++c) {
            const std::size_t first = m_start[c];
            const std::size_t last = m_end[c];
            for (std::size_t p = first; p < last; ++p) {
                scan(p, 0, p + 1, out);
                if (px) {
                    // Images k >= 1 of the column's boxes (k <= -1: the same pairs from the
                    // other box).
                    for (int k = 1; m_lox[first] + offset(k) <= m_hix[p] + m_tol; ++k) {
                        scan(p, k, first, out);
                    }
                }
            }
        }
    }

    /// Columns along y and z.
    std::array<int, 2> dims() const noexcept { return m_dims; }
    /// Copies of the boxes held in the columns.
    std::size_t entries() const noexcept {
        return m_pieces.empty() ? 0 : m_lox.size() - kPad * m_end.size();
    }
    /// Bytes held by the buffers (capacity).
    std::size_t memory_bytes() const noexcept {
        return 8 * m_lox.capacity() * sizeof(float)
               + (m_flags.capacity() + m_chain.capacity() + m_piece.capacity() + 2 * m_w.capacity())
                     * sizeof(std::int32_t)
               + m_stage.capacity() * sizeof(Staged)
               + m_arc.capacity() * sizeof(std::array<double, 2>)
               + (m_bucket.capacity() + m_key_bucket.capacity()) * sizeof(std::size_t)
               + (m_start.capacity() + m_end.capacity() + m_count.capacity()) * sizeof(std::size_t)
               + m_ranges.capacity() * sizeof(std::array<int, 4>)
               + m_keys.capacity() * sizeof(std::pair<float, std::uint32_t>);
    }

  private:
    /// A copy as pass 2 writes it, before the sort: one cache line.
    struct alignas(64) Staged {
        float b[6];
        std::int32_t flags;
        std::int32_t chain;
        std::int32_t piece;
        std::array<std::int16_t, 4> w;
        double s0d; ///< the exact arc lengths, for the exclusions the block test leaves open
        double s1d;
    };

    /// Sentinels after each column: a scan reads blocks of kPad boxes.
    static constexpr std::size_t kPad = 8;
    /// Hits a scan buffers before deciding them (a multiple of kPad).
    static constexpr std::size_t kHits = 32 * kPad;

    /// The column width w minimising copies(w) * (build + scan * blocks(w)) per box: a box of
    /// mean extent e has (1 + e / w)^2 copies, and a scan meets about rho (w + e)^2 ex copies
    /// (rho boxes per unit volume, ex the mean x extent), read kPad at a time. The costs (about
    /// 20 ns to build a copy, 8 ns to test a block) were measured on the fibre soups of the
    /// benchmark; only their ratio matters.
    static double modelled_width(double e, double ex, double rho) noexcept {
        if (!(e > 0) || !(rho > 0) || !std::isfinite(rho)) {
            return 0;
        }
        constexpr double build = 2.5; // per copy, in units of one block test
        double best = e;
        double best_cost = std::numeric_limits<double>::infinity();
        for (double f = 1; f <= 16; f *= 1.125) {
            const double w = f * e;
            const double copies = (1 + e / w) * (1 + e / w);
            const double blocks = 1 + rho * (w + e) * (w + e) * ex / static_cast<double>(kPad);
            const double cost = copies * (build + blocks);
            if (cost < best_cost) {
                best_cost = cost;
                best = w;
            }
        }
        return best;
    }

    /// Column ranges are widened by this fraction of a column at both ends, so that the ranges
    /// of two overlapping boxes (one translated by a whole number of cells) always share the
    /// column of their intersection's lower corner despite the rounding of the index.
    static constexpr double kIndexMargin = 1e-9;

    /// Unwrapped column index of coordinate x along axis a (1 or 2), moved by margin (in
    /// columns); clamped on open axes.
    int cell_of(int a, double x, double margin) const noexcept {
        const auto ua = static_cast<std::size_t>(a - 1);
        const int c = static_cast<int>(std::floor((x - m_origin[a]) * m_inv_width[ua] + margin));
        return m_cell.periodic(a) ? c : std::clamp(c, 0, m_dims[ua] - 1);
    }

    /// Image that brings a lower x near the cell (exactness is not needed: the scans are
    /// correct for any translation, this one keeps the image indices small).
    int wrap_x(double x) const noexcept {
        return m_cell.periodic(0) ? static_cast<int>(std::floor((x - m_origin.x()) * m_inv_lx)) : 0;
    }

    /// w = floor(u / n) and c = u - w n in [0, n): no division for the usual |w| <= 1.
    static int wrap_index(int u, int n, int& c) noexcept {
        int w = 0;
        if (u >= -n && u < 2 * n) {
            w = u < 0 ? -1 : (u >= n ? 1 : 0);
        } else {
            w = u >= 0 ? u / n : -((-u + n - 1) / n);
        }
        c = u - w * n;
        return w;
    }

    /// f(column, wy, wz, flags) for every column of the unwrapped range r = {y0, y1, z0, z1};
    /// flags bit 0 (1) when the copy starts in this column along y (z).
    template<class F>
    void for_each_column(const std::array<int, 4>& r, F&& f) const {
        const int ny = m_dims[0];
        const int nz = m_dims[1];
        int cz = 0;
        int wz = wrap_index(r[2], nz, cz);
        int cy0 = 0;
        const int wy0 = wrap_index(r[0], ny, cy0);
        for (int uz = r[2]; uz <= r[3]; ++uz) {
            int wy = wy0;
            int cy = cy0;
            for (int uy = r[0]; uy <= r[1]; ++uy) {
                f(static_cast<std::size_t>(cy)
                      + static_cast<std::size_t>(ny) * static_cast<std::size_t>(cz),
                  wy, wz, (uy == r[0] ? 1u : 0u) | (uz == r[2] ? 2u : 0u));
                if (++cy == ny) {
                    cy = 0;
                    ++wy;
                }
            }
            if (++cz == nz) {
                cz = 0;
                ++wz;
            }
        }
    }

    /// Writes the staged copies [first, last) sorted on lower x into the scan arrays: a
    /// counting sort on about one bucket per copy, then an insertion pass over the nearly sorted
    /// keys (insertion alone for short columns).
    void sort_column(std::size_t first, std::size_t last);

    /// Translation of image k along x, in single precision.
    float offset(int k) const noexcept { return static_cast<float>(k * m_span.x()); }

    /// The bounds a scanned copy must meet (tolerance included): lo <= h and hi >= l per axis,
    /// and the start flags it must have (those p lacks).
    struct Limits {
        float lx, hx, ly, hy, lz, hz;
        std::int32_t need;
        std::int32_t chain;
        float s0, s1;
        float exclusion;
    };

    /// Bit k set when copy k of the block meets the limits (kPad = 8 copies).
    static unsigned block_mask(
        const Limits& l,
        const float* const* v,
        const std::int32_t* flags,
        const std::int32_t* chain) noexcept;

    /// Copy p against the copies of its column from index first on, under image k along x:
    /// every copy passing the block test goes to accept().
    void scan(std::size_t p, int k, std::size_t first, std::vector<CandidatePair>& out) const;

    /// Copy p against copy q translated by image k along x, past the block test: identity,
    /// exclusion of chain neighbours, and the exact test when the single-precision overlap does
    /// not clear the tolerance.
    void
    accept(std::size_t p, std::size_t q, int k, float ox, std::vector<CandidatePair>& out) const;

    CellSweepSettings m_grid_settings;
    std::array<int, 2> m_dims{1, 1};
    std::array<double, 2> m_inv_width{1, 1};
    Vec3<double> m_origin = Vec3<double>::Zero();
    Vec3<double> m_span = Vec3<double>::Ones();
    float m_tol = 0;
    std::vector<float> m_lox, m_hix, m_loy, m_hiy, m_loz, m_hiz;
    std::vector<std::int32_t> m_flags;
    std::vector<std::int32_t> m_chain;
    std::vector<float> m_s0, m_s1;
    std::vector<std::array<double, 2>> m_arc;
    std::vector<std::int32_t> m_piece;
    std::vector<std::array<std::int16_t, 4>> m_w;
    float m_exclusion = 0; ///< below it, a same-chain arc-length gap is surely excluded
    std::vector<Staged> m_stage;
    double m_inv_lx = 1;
    std::vector<std::size_t> m_start;
    std::vector<std::size_t> m_end;
    std::vector<std::size_t> m_count;
    std::vector<std::array<int, 4>> m_ranges;
    std::vector<std::pair<float, std::uint32_t>> m_keys;
    std::vector<std::size_t> m_bucket;
    std::vector<std::uint32_t> m_key_bucket;
};

static_assert(BroadPhase<CellSweep>);

} // namespace TANGLE_CELL_SWEEP_ISA

} // namespace tangle::search

// The definitions of the larger member functions.
#include <tangle/search/detail/cell_sweep_scan.hpp>
