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
#include <span>
#include <string_view>
#include <vector>

namespace tangle::search {

/// Settings of the CellGrid.
struct CellGridSettings {
    /// Cell size as a multiple of the mean largest box extent.
    double cell_factor = 1.0;
    /// Upper bound on the number of cells, as a multiple of the number of pieces.
    double max_cells_per_piece = 4.0;
};

/// Uniform grid over the cell (periodic axes) or over the pieces' bounds (open axes).
/// A piece whose box spans cells c0..c1 along an axis is inserted in each, the unwrapped index
/// c giving the wrapped cell c mod n and the copy shift w = floor(c / n): the copy
/// box - w L lies in the primary cell there. Two entries of one cell meet as box_i and
/// box_j + (w_i - w_j) L. The pair is kept only where max(lo cell of the two copies) equals the
/// cell, an integer test that is exact and independent of rounding. Buffers persist across
/// builds; find_pairs() allocates nothing once the output vector has grown.
class CellGrid {
  public:
    static constexpr std::string_view name = "CellGrid";

    CellGrid() = default;
    explicit CellGrid(CellGridSettings s) : m_grid_settings(s) {}

    void build(
        std::span<const Piece> pieces,
        const geometry::PeriodicCell& cell,
        const SearchSettings& settings = {}) {
        detail::check_pieces(pieces);
        m_pieces = pieces;
        m_cell = cell;
        m_settings = settings;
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
        const std::size_t n_cells = static_cast<std::size_t>(m_dims[0]) * m_dims[1] * m_dims[2];
        // Pass 1: count entries per cell.
        m_count.assign(n_cells + 1, 0);
        for_each_entry([&](std::size_t c, const Entry&) { ++m_count[c]; });
        m_start.assign(n_cells + 1, 0);
        for (std::size_t c = 0; c < n_cells; ++c) {
            m_start[c + 1] = m_start[c] + m_count[c];
        }
        // Pass 2: fill.
        m_entries.resize(m_start[n_cells]);
        std::copy(m_start.begin(), m_start.end() - 1, m_count.begin());
        for_each_entry([&](std::size_t c, const Entry& e) { m_entries[m_count[c]++] = e; });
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
                            // Canonical cell of the pair: max of the copies' lo cells.
                            if (std::max(p->lo[0], q->lo[0]) != cx
                                || std::max(p->lo[1], q->lo[1]) != cy
                                || std::max(p->lo[2], q->lo[2]) != cz || p->piece == q->piece) {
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

  private:
    struct Entry {
        std::int32_t piece;
        std::array<std::int32_t, 3> w;  ///< copy shift: the copy is box - w L
        std::array<std::int32_t, 3> lo; ///< cell index of the copy's lower corner (may be < 0)
    };

    static int floor_div(int a, int b) noexcept { return a >= 0 ? a / b : -((-a + b - 1) / b); }

    template<class F>
    void for_each_entry(F&& f) const {
        const int nx = m_dims[0];
        const int ny = m_dims[1];
        const int nz = m_dims[2];
        for (std::size_t i = 0; i < m_pieces.size(); ++i) {
            const auto& box = m_pieces[i].box;
            std::array<int, 3> c0{};
            std::array<int, 3> c1{};
            for (int a = 0; a < 3; ++a) {
                const auto ua = static_cast<std::size_t>(a);
                c0[ua] = static_cast<int>(std::floor((box.lo[a] - m_origin[a]) * m_inv_h[a]));
                c1[ua] = static_cast<int>(std::floor((box.hi[a] - m_origin[a]) * m_inv_h[a]));
                if (!m_cell.periodic(a)) {
                    c0[ua] = std::clamp(c0[ua], 0, m_dims[ua] - 1);
                    c1[ua] = std::clamp(c1[ua], 0, m_dims[ua] - 1);
                }
            }
            for (int uz = c0[2]; uz <= c1[2]; ++uz) {
                const int wz = floor_div(uz, nz);
                const int cz = uz - wz * nz;
                for (int uy = c0[1]; uy <= c1[1]; ++uy) {
                    const int wy = floor_div(uy, ny);
                    const int cy = uy - wy * ny;
                    for (int ux = c0[0]; ux <= c1[0]; ++ux) {
                        const int wx = floor_div(ux, nx);
                        const int cx = ux - wx * nx;
                        const Entry e{
                            static_cast<std::int32_t>(i),
                            {wx, wy, wz},
                            {c0[0] - wx * nx, c0[1] - wy * ny, c0[2] - wz * nz}};
                        f(static_cast<std::size_t>(cx)
                              + static_cast<std::size_t>(nx)
                                    * (cy + static_cast<std::size_t>(ny) * cz),
                          e);
                    }
                }
            }
        }
    }

    CellGridSettings m_grid_settings;
    std::span<const Piece> m_pieces;
    geometry::PeriodicCell m_cell;
    SearchSettings m_settings;
    std::array<int, 3> m_dims{1, 1, 1};
    Vec3<double> m_origin = Vec3<double>::Zero();
    Vec3<double> m_span = Vec3<double>::Ones();
    Vec3<double> m_inv_h = Vec3<double>::Ones();
    std::vector<Entry> m_entries;
    std::vector<std::size_t> m_start;
    std::vector<std::size_t> m_count;
};

static_assert(BroadPhase<CellGrid>);

} // namespace tangle::search
