#pragma once
/// @file
/// @brief A periodic cell list: every box goes into every cell it overlaps (with the image
/// shift of that copy), and a pair is reported only in the cell that holds the lower corner of
/// the two copies' intersection, which makes each (pair, image) unique without a hash set.

#include <tangle/search/concepts.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <span>
#include <string_view>
#include <vector>

namespace tangle::search {

/// Settings of the CellGrid.
struct CellGridSettings {
    /// Cell size as a multiple of the mean largest box extent.
    double cell_factor = 1.3;
    /// Upper bound on the number of cells, as a multiple of the number of pieces.
    double max_cells_per_piece = 8.0;
};

/// Uniform grid over the cell (periodic axes) or over the pieces' bounds (open axes).
/// A piece whose box spans cells c0..c1 along an axis is inserted in each, the unwrapped index
/// c giving the wrapped cell c mod n and the copy shift w = floor(c / n): the copy
/// box - w L lies in the primary cell there. Two entries of one cell meet as box_i and
/// box_j + (w_i - w_j) L. The pair is kept only in the cell where one of the two copies starts
/// along every axis (the cell of the intersection's lower corner): an exact integer test. Buffers
/// persist across builds; find_pairs() allocates nothing once the output vector has grown.
class CellGrid : detail::SearchInput {
  public:
    static constexpr std::string_view name = "CellGrid";

    CellGrid() = default;
    explicit CellGrid(CellGridSettings s) : m_grid_settings(s) {}

    void build(
        std::span<const Piece> pieces,
        const geometry::PeriodicCell& cell,
        const SearchSettings& settings = {}) {
        store(pieces, cell, settings);
        const std::size_t n = pieces.size();
        m_entries.clear();
        m_start.assign(1, 0);
        if (n == 0) {
            m_dims = {1, 1, 1};
            return;
        }
        // Domain per axis and mean box extent.
        double mean_extent = 0;
        Vec3<double> lo = Vec3<double>::Constant(std::numeric_limits<double>::infinity());
        Vec3<double> hi = -lo;
        for (const auto& p : pieces) {
            mean_extent += p.box.extent().maxCoeff();
            lo = lo.cwiseMin(p.box.lo);
            hi = hi.cwiseMax(p.box.hi);
        }
        mean_extent /= static_cast<double>(n);
        for (int a = 0; a < 3; ++a) {
            if (cell.periodic(a)) {
                m_origin[a] = cell.origin()[a];
                m_span[a] = cell.lengths()[a];
            } else {
                m_origin[a] = lo[a];
                m_span[a] = std::max(hi[a] - lo[a], 1e-300);
            }
        }
        double h = m_grid_settings.cell_factor * mean_extent;
        if (!(h > 0)) {
            h = std::cbrt(m_span.prod() / static_cast<double>(n));
        }
        const double max_cells =
            std::max(1.0, m_grid_settings.max_cells_per_piece * static_cast<double>(n));
        for (int it = 0; it < 64; ++it) {
            double cells = 1;
            for (int a = 0; a < 3; ++a) {
                cells *= std::clamp(std::floor(m_span[a] / h), 1.0, double(1 << 20));
            }
            if (cells <= max_cells) {
                break;
            }
            h *= 1.25;
        }
        for (int a = 0; a < 3; ++a) {
            const int na =
                static_cast<int>(std::clamp(std::floor(m_span[a] / h), 1.0, double(1 << 20)));
            m_dims[static_cast<std::size_t>(a)] = na;
            m_inv_h[a] = na / m_span[a];
        }
        const std::size_t n_cells = static_cast<std::size_t>(m_dims[0])
                                    * static_cast<std::size_t>(m_dims[1])
                                    * static_cast<std::size_t>(m_dims[2]);
        // Pass 1: cell ranges and entries per cell.
        compute_ranges();
        m_count.assign(n_cells + 1, 0);
        for (std::size_t i = 0; i < n; ++i) {
            for_each_cell(i, [&](std::size_t c, const auto&, const auto&) { ++m_count[c]; });
        }
        m_start.assign(n_cells + 1, 0);
        for (std::size_t c = 0; c < n_cells; ++c) {
            m_start[c + 1] = m_start[c] + m_count[c];
        }
        // Pass 2: fill.
        m_entries.resize(m_start[n_cells]);
        std::copy(m_start.begin(), m_start.end() - 1, m_count.begin());
        fill_entries();
    }

    void find_pairs(std::vector<CandidatePair>& out) const {
        if (m_pieces.empty()) {
            return;
        }
        const int nx = m_dims[0];
        const int ny = m_dims[1];
        const int nz = m_dims[2];
        std::size_t c = 0;
        for (int cz = 0; cz < nz; ++cz) {
            for (int cy = 0; cy < ny; ++cy) {
                for (int cx = 0; cx < nx; ++cx, ++c) {
                    const Entry* first = m_entries.data() + m_start[c];
                    const Entry* last = m_entries.data() + m_start[c + 1];
                    for (const Entry* p = first; p != last; ++p) {
                        for (const Entry* q = p + 1; q != last; ++q) {
                            // Canonical cell of the pair: the cell holding the lower
                            // corner of the intersection, where one of the two copies starts
                            // along every axis.
                            if ((p->mask | q->mask) != 7 || p->lo[0] > q->hi[0]
                                || q->lo[0] > p->hi[0] || p->lo[1] > q->hi[1] || q->lo[1] > p->hi[1]
                                || p->lo[2] > q->hi[2] || q->lo[2] > p->hi[2]
                                || p->piece == q->piece) {
                                continue;
                            }
                            const Piece& a = m_pieces[static_cast<std::size_t>(p->piece)];
                            const Piece& b = m_pieces[static_cast<std::size_t>(q->piece)];
                            if (excluded(a, b, m_settings)) {
                                continue;
                            }
                            const geometry::Shift s{
                                p->w[0] - q->w[0], p->w[1] - q->w[1], p->w[2] - q->w[2]};
                            if (detail::overlaps(a, b, m_cell, s)) {
                                detail::emit(out, p->piece, q->piece, s);
                            }
                        }
                    }
                }
            }
        }
    }

    std::array<int, 3> dims() const noexcept { return m_dims; }
    std::size_t entries() const noexcept { return m_entries.size(); }
    /// Bytes held by the grid's buffers (capacity).
    std::size_t memory_bytes() const noexcept {
        return m_entries.capacity() * sizeof(Entry)
               + (m_start.capacity() + m_count.capacity()) * sizeof(std::size_t)
               + m_ranges.capacity() * sizeof(std::array<int, 6>);
    }

  private:
    /// One copy of a piece in one cell: its box in single precision rounded outwards (a
    /// conservative prefilter; the decision is the exact double test), the copy shift w (the
    /// copy is box - w L) and a mask with bit a set when the copy's lower corner lies in this
    /// cell along axis a.
    struct Entry {
        float lo[3];
        float hi[3];
        std::int32_t piece;
        std::int16_t w[3];
        std::uint8_t mask;
    };

    static int floor_div(int a, int b) noexcept { return a >= 0 ? a / b : -((-a + b - 1) / b); }

    // Single-precision bounds that are never inside the double-precision box: the conversion
    // error is below 2^-24 |x|, the shift by 2^-22 |x| (plus a denormal floor) dominates it.
    static float round_down(double x) noexcept {
        return static_cast<float>(x - std::abs(x) * 0x1p-22 - 0x1p-126);
    }
    static float round_up(double x) noexcept {
        return static_cast<float>(x + std::abs(x) * 0x1p-22 + 0x1p-126);
    }

    /// Unwrapped cell range [c0, c1] of every piece along every axis (pass 1 of the build).
    void compute_ranges() {
        m_ranges.resize(m_pieces.size());
        for (std::size_t i = 0; i < m_pieces.size(); ++i) {
            const auto& box = m_pieces[i].box;
            auto& r = m_ranges[i];
            for (int a = 0; a < 3; ++a) {
                const auto ua = static_cast<std::size_t>(a);
                r[ua] = static_cast<int>(std::floor((box.lo[a] - m_origin[a]) * m_inv_h[a]));
                r[ua + 3] = static_cast<int>(std::floor((box.hi[a] - m_origin[a]) * m_inv_h[a]));
                if (!m_cell.periodic(a)) {
                    r[ua] = std::clamp(r[ua], 0, m_dims[ua] - 1);
                    r[ua + 3] = std::clamp(r[ua + 3], 0, m_dims[ua] - 1);
                }
            }
        }
    }

    /// Calls f(cell index, unwrapped cell (ux, uy, uz), wrap (wx, wy, wz)) for every cell that
    /// piece i overlaps.
    template<class F>
    void for_each_cell(std::size_t i, F&& f) const {
        const int nx = m_dims[0];
        const int ny = m_dims[1];
        const int nz = m_dims[2];
        const auto& r = m_ranges[i];
        // Wrapped index and shift advance incrementally (no division in the loops).
        int wz = floor_div(r[2], nz);
        int cz = r[2] - wz * nz;
        const int wy0 = floor_div(r[1], ny);
        const int cy0 = r[1] - wy0 * ny;
        const int wx0 = floor_div(r[0], nx);
        const int cx0 = r[0] - wx0 * nx;
        for (int uz = r[2]; uz <= r[5]; ++uz) {
            int wy = wy0;
            int cy = cy0;
            for (int uy = r[1]; uy <= r[4]; ++uy) {
                const std::size_t row =
                    static_cast<std::size_t>(nx)
                    * (static_cast<std::size_t>(cy)
                       + static_cast<std::size_t>(ny) * static_cast<std::size_t>(cz));
                int wx = wx0;
                int cx = cx0;
                for (int ux = r[0]; ux <= r[3]; ++ux) {
                    f(row + static_cast<std::size_t>(cx), std::array<int, 3>{ux, uy, uz},
                      std::array<int, 3>{wx, wy, wz});
                    if (++cx == nx) {
                        cx = 0;
                        ++wx;
                    }
                }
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

    /// Pass 2: writes the entries. Pieces are visited in the order of the cell of their lower
    /// corner (a counting sort of the piece indices), so that the writes into the cells'
    /// contiguous ranges stream instead of scattering; a copy's box is rounded once per distinct
    /// image shift (most pieces have a single one).
    void fill_entries() {
        const Vec3<double>& len = m_cell.lengths();
        const std::size_t n_cells = m_start.size() - 1;
        // Counting sort of the pieces by the (wrapped) cell of their lower corner.
        m_order_start.assign(n_cells + 1, 0);
        m_first_cell.resize(m_pieces.size());
        for (std::size_t i = 0; i < m_pieces.size(); ++i) {
            const auto& r = m_ranges[i];
            const auto wrap = [](int u, int n) { return u - floor_div(u, n) * n; };
            const std::size_t first =
                static_cast<std::size_t>(wrap(r[0], m_dims[0]))
                + static_cast<std::size_t>(m_dims[0])
                      * (static_cast<std::size_t>(wrap(r[1], m_dims[1]))
                         + static_cast<std::size_t>(m_dims[1])
                               * static_cast<std::size_t>(wrap(r[2], m_dims[2])));
            m_first_cell[i] = first;
            ++m_order_start[first + 1];
        }
        for (std::size_t c = 0; c < n_cells; ++c) {
            m_order_start[c + 1] += m_order_start[c];
        }
        m_order.resize(m_pieces.size());
        for (std::size_t i = 0; i < m_pieces.size(); ++i) {
            m_order[m_order_start[m_first_cell[i]]++] = static_cast<std::int32_t>(i);
        }
        for (const std::int32_t pi : m_order) {
            const auto i = static_cast<std::size_t>(pi);
            const auto& box = m_pieces[i].box;
            const auto& r = m_ranges[i];
            Entry e{};
            e.piece = pi;
            std::array<int, 3> last_w{std::numeric_limits<int>::min(), 0, 0};
            for_each_cell(
                i, [&](std::size_t c, const std::array<int, 3>& u, const std::array<int, 3>& w) {
                    if (w != last_w) {
                        for (int a = 0; a < 3; ++a) {
                            const auto ua = static_cast<std::size_t>(a);
                            const double t = w[ua] * len[a];
                            e.lo[a] = round_down(box.lo[a] - t);
                            e.hi[a] = round_up(box.hi[a] - t);
                            e.w[a] = static_cast<std::int16_t>(w[ua]);
                        }
                        last_w = w;
                    }
                    e.mask = static_cast<std::uint8_t>(
                        (u[0] == r[0] ? 1 : 0) | (u[1] == r[1] ? 2 : 0) | (u[2] == r[2] ? 4 : 0));
                    m_entries[m_count[c]++] = e;
                });
        }
    }

    CellGridSettings m_grid_settings;
    std::array<int, 3> m_dims{1, 1, 1};
    Vec3<double> m_origin = Vec3<double>::Zero();
    Vec3<double> m_span = Vec3<double>::Ones();
    Vec3<double> m_inv_h = Vec3<double>::Ones();
    std::vector<Entry> m_entries;
    std::vector<std::size_t> m_start;
    std::vector<std::size_t> m_count;
    std::vector<std::array<int, 6>> m_ranges;
    std::vector<std::size_t> m_order_start;
    std::vector<std::size_t> m_first_cell;
    std::vector<std::int32_t> m_order;
};

static_assert(BroadPhase<CellGrid>);

} // namespace tangle::search
