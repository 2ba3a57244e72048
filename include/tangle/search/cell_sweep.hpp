#pragma once
/// @file
/// @brief A periodic cell list in two axes with a sweep along the third: every box goes into
/// one column of the (y, z) grid, the columns are sorted on x, and each column is swept against
/// itself and four neighbours. One entry per box, no empty-cell overhead, and a half stencil
/// that meets each (pair, image) exactly once.

#include <tangle/search/concepts.hpp>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <span>
#include <string_view>
#include <vector>

#if defined(__AVX__) || defined(__SSE2__)
#include <immintrin.h>
#endif

namespace tangle::search {

/// Settings of the CellSweep.
struct CellSweepSettings {
    /// Boxes whose y or z extent exceeds this multiple of the mean (y, z) extent are kept out of
    /// the columns (they would widen every column) and tested against every box instead.
    double oversize_factor = 3.0;
    /// Upper bound on the number of columns, as a multiple of the number of boxes.
    double max_columns_per_piece = 1.0;
};

/// Columns of width h >= the largest (y, z) extent of the boxes they hold, over the cell
/// (periodic axes) or the boxes' bounds (open axes). A box goes into the column of its lower
/// corner, translated into the primary cell along the periodic axes (the copy box - w L), so
/// two overlapping boxes sit in the same or in adjacent columns. Each column is sorted on
/// lower x and met with itself and with the four columns (+1, 0), (-1, +1), (0, +1), (+1, +1)
/// by a merged sweep on x: the box with the smaller lower x scans the other list while the
/// other's lower x is below its upper x. Along a periodic x the boxes reaching past the cell
/// also scan the other list's start, once per image. Every (pair, image) is met once.
///
/// The entries hold single-precision boxes; a candidate is accepted outright when its
/// single-precision overlap clears a tolerance that bounds every rounding error, rejected when
/// it misses by more, and decided by the exact double-precision test shared by every model
/// otherwise (rare), so the pair set is BruteForce's bit for bit. Boxes too wide for the
/// columns go through the BruteForce test against all others. Buffers persist across builds;
/// find_pairs() allocates nothing once the output has grown.
class CellSweep : detail::SearchInput {
  public:
    static constexpr std::string_view name = "CellSweep";

    CellSweep() = default;
    explicit CellSweep(CellSweepSettings s) : m_grid_settings(s) {}

    void build(
        std::span<const Piece> pieces,
        const geometry::PeriodicCell& cell,
        const SearchSettings& settings = {}) {
        store(pieces, cell, settings);
        m_oversize.clear();
        m_entries.clear();
        m_start.assign(2, 0);
        m_dims = {1, 1};
        const std::size_t n = pieces.size();
        if (n == 0) {
            return;
        }
        // Extents across the columns, bounds of the open axes, largest coordinate.
        double sum_extent = 0;
        double max_extent = 0;
        double max_extent_x = 0;
        double max_abs = 0;
        Vec3<double> lo = Vec3<double>::Constant(std::numeric_limits<double>::infinity());
        Vec3<double> hi = -lo;
        for (const auto& p : pieces) {
            const Vec3<double> e = p.box.hi - p.box.lo;
            const double eyz = std::max(e.y(), e.z());
            sum_extent += eyz;
            max_extent = std::max(max_extent, eyz);
            max_extent_x = std::max(max_extent_x, e.x());
            lo = lo.cwiseMin(p.box.lo);
            hi = hi.cwiseMax(p.box.hi);
        }
        max_abs = std::max(lo.cwiseAbs().maxCoeff(), hi.cwiseAbs().maxCoeff());
        const double mean_extent = sum_extent / static_cast<double>(n);
        const double cap = m_grid_settings.oversize_factor * mean_extent;
        double width = max_extent;
        if (max_extent > cap) {
            width = 0;
            for (const auto& p : pieces) {
                const double eyz =
                    std::max(p.box.hi.y() - p.box.lo.y(), p.box.hi.z() - p.box.lo.z());
                if (eyz <= cap) {
                    width = std::max(width, eyz);
                }
            }
        }
        for (int a = 0; a < 3; ++a) {
            if (m_cell.periodic(a)) {
                m_origin[a] = cell.origin()[a];
                m_span[a] = cell.lengths()[a];
            } else {
                m_origin[a] = lo[a];
                m_span[a] = std::max(hi[a] - lo[a], 1e-300);
            }
        }
        // Column counts: as many as the width allows, at most max_columns_per_piece * n.
        const double max_columns =
            std::max(1.0, m_grid_settings.max_columns_per_piece * static_cast<double>(n));
        double h = width > 0 ? width : std::sqrt(m_span[1] * m_span[2] / static_cast<double>(n));
        for (int it = 0; it < 64; ++it) {
            const double cols = std::clamp(std::floor(m_span[1] / h), 1.0, double(1 << 20))
                                * std::clamp(std::floor(m_span[2] / h), 1.0, double(1 << 20));
            if (cols <= max_columns) {
                break;
            }
            h *= 1.25;
        }
        for (int a = 1; a < 3; ++a) {
            const auto ua = static_cast<std::size_t>(a - 1);
            m_dims[ua] =
                static_cast<int>(std::clamp(std::floor(m_span[a] / h), 1.0, double(1 << 20)));
            m_width[ua] = m_span[a] / m_dims[ua];
            m_inv_width[ua] = 1.0 / m_width[ua];
        }
        const std::size_t n_columns = static_cast<std::size_t>(m_dims[0]) * m_dims[1];
        // Tolerance of the single-precision test: stored coordinates, relative to the origin,
        // are below m (the primary cell plus one box, or the open bounds), translations too;
        // each of the at most four roundings of a compared value is below 2^-24 m, the
        // normalisation's double rounding below 2^-51 of the largest input coordinate.
        const double m = 2.0 * (m_span.maxCoeff() + std::max(max_extent, max_extent_x));
        m_tol = static_cast<float>(0x1p-20 * m + 0x1p-44 * max_abs);
        m_max_extent_x = static_cast<float>(max_extent_x);
        // Pass 1: column of every box, counts.
        m_column.resize(n);
        m_count.assign(n_columns + 1, 0);
        for (std::size_t i = 0; i < n; ++i) {
            const auto& b = pieces[i].box;
            const double ey = b.hi.y() - b.lo.y();
            const double ez = b.hi.z() - b.lo.z();
            // A margin of 1e-9 keeps two overlapping boxes within one column of each other
            // despite the rounding of the column index.
            if (ey > m_width[0] * (1 - 1e-9) || ez > m_width[1] * (1 - 1e-9)) {
                m_column[i] = -1;
                m_oversize.push_back(static_cast<std::int32_t>(i));
                continue;
            }
            const int cy = column_index(b.lo.y() - m_origin[1] - wrap(1, b.lo.y()) * m_span[1], 0);
            const int cz = column_index(b.lo.z() - m_origin[2] - wrap(2, b.lo.z()) * m_span[2], 1);
            const auto c = static_cast<std::int32_t>(cy + m_dims[0] * cz);
            m_column[i] = c;
            ++m_count[static_cast<std::size_t>(c)];
        }
        // Column c holds its boxes at [m_start[c], m_start[c] + m_count[c]), then kPad sentinels
        // (lower x = +inf) that end every scan without a bounds check.
        m_start.assign(n_columns + 1, 0);
        for (std::size_t c = 0; c < n_columns; ++c) {
            m_start[c + 1] = m_start[c] + m_count[c] + kPad;
        }
        std::copy(m_start.begin(), m_start.end() - 1, m_count.begin());
        // Pass 2: entries, translated into the primary cell, relative to the origin.
        const std::size_t total = m_start[n_columns];
        m_entries.resize(total);
        for (std::size_t i = 0; i < n; ++i) {
            if (m_column[i] < 0) {
                continue;
            }
            const auto& p = pieces[i];
            Entry& e = m_entries[m_count[static_cast<std::size_t>(m_column[i])]++];
            for (int a = 0; a < 3; ++a) {
                const auto ua = static_cast<std::size_t>(a);
                const int w = wrap(a, p.box.lo[a]);
                require(
                    w >= std::numeric_limits<std::int16_t>::min()
                        && w <= std::numeric_limits<std::int16_t>::max(),
                    "CellSweep: box lower corner", p.box.lo[a], "within 32767 cell lengths");
                const double t = m_origin[a] + w * m_span[a];
                e.lo[ua] = static_cast<float>(p.box.lo[a] - t);
                e.hi[ua] = static_cast<float>(p.box.hi[a] - t);
                e.w[ua] = static_cast<std::int16_t>(w);
            }
            e.piece = static_cast<std::int32_t>(i);
            e.chain = p.chain;
            e.s0 = p.s0;
            e.s1 = p.s1;
        }
        // Each column sorted on lower x, then its bounds copied into the arrays the scans read.
        for (auto* v : {&m_lox, &m_hix, &m_loy, &m_hiy, &m_loz, &m_hiz}) {
            v->resize(total);
        }
        constexpr float inf = std::numeric_limits<float>::infinity();
        for (std::size_t c = 0; c < n_columns; ++c) {
            Entry* first = m_entries.data() + m_start[c];
            Entry* last = m_entries.data() + m_count[c];
            if (last - first < 24) {
                insertion_sort(first, last);
            } else {
                std::sort(first, last, [](const Entry& a, const Entry& b) {
                    return a.lo[0] < b.lo[0];
                });
            }
            for (std::size_t k = m_start[c]; k < m_count[c]; ++k) {
                const Entry& e = m_entries[k];
                m_lox[k] = e.lo[0];
                m_hix[k] = e.hi[0];
                m_loy[k] = e.lo[1];
                m_hiy[k] = e.hi[1];
                m_loz[k] = e.lo[2];
                m_hiz[k] = e.hi[2];
            }
            for (std::size_t k = m_count[c]; k < m_start[c + 1]; ++k) {
                m_lox[k] = m_loy[k] = m_loz[k] = inf;
                m_hix[k] = m_hiy[k] = m_hiz[k] = -inf;
            }
        }
        // m_count[c] is now the end of column c's boxes.
    }

    void find_pairs(std::vector<CandidatePair>& out) const {
        if (m_pieces.empty()) {
            return;
        }
        const int ny = m_dims[0];
        const int nz = m_dims[1];
        const bool py = m_cell.periodic(1);
        const bool pz = m_cell.periodic(2);
        constexpr std::array<std::array<int, 2>, 4> stencil{{{1, 0}, {-1, 1}, {0, 1}, {1, 1}}};
        for (int cz = 0; cz < nz; ++cz) {
            for (int cy = 0; cy < ny; ++cy) {
                const std::size_t c = static_cast<std::size_t>(cy + ny * cz);
                const Column a{m_start[c], m_count[c]};
                if (a.first == a.last) {
                    continue;
                }
                sweep_self(a, out);
                for (const auto& d : stencil) {
                    int uy = cy + d[0];
                    int uz = cz + d[1];
                    int wy = 0;
                    int wz = 0;
                    if (uy < 0 || uy >= ny) {
                        if (!py) {
                            continue;
                        }
                        wy = uy < 0 ? -1 : 1;
                        uy -= wy * ny;
                    }
                    if (uz >= nz) {
                        if (!pz) {
                            continue;
                        }
                        wz = 1;
                        uz -= nz;
                    }
                    const std::size_t cb = static_cast<std::size_t>(uy + ny * uz);
                    const Column b{m_start[cb], m_count[cb]};
                    if (b.first != b.last) {
                        sweep_pair(a, b, wy, wz, out);
                    }
                }
            }
        }
        test_oversize(out);
    }

    /// Columns along y and z.
    std::array<int, 2> dims() const noexcept { return m_dims; }
    /// Boxes kept out of the columns (too wide).
    std::size_t oversize() const noexcept { return m_oversize.size(); }
    /// Bytes held by the buffers (capacity).
    std::size_t memory_bytes() const noexcept {
        return m_entries.capacity() * sizeof(Entry) + 6 * m_lox.capacity() * sizeof(float)
               + (m_start.capacity() + m_count.capacity()) * sizeof(std::size_t)
               + (m_column.capacity() + m_oversize.capacity()) * sizeof(std::int32_t);
    }

  private:
    /// One box translated into the primary cell (by -w L) relative to the origin, in single
    /// precision (rounded to nearest; the tolerance of the test covers it).
    struct Entry {
        float lo[3];
        float hi[3];
        std::int32_t piece;
        std::int32_t chain;
        std::int16_t w[3];
        double s0; ///< arc-length range, for the exclusion of chain neighbours
        double s1;
    };

    /// Boxes of one column: indices [first, last) into the entries and the bound arrays.
    struct Column {
        std::size_t first;
        std::size_t last;
    };

    /// The bounds a scanned box must meet (tolerance included): lo <= h and hi >= l per axis.
    struct Limits {
        float lx, hx, ly, hy, lz, hz;
    };

    /// Sentinels after each column: a scan reads blocks of kPad boxes.
    static constexpr std::size_t kPad = 8;

    /// Image index bringing coordinate x into the primary cell along axis a (0 on open axes).
    int wrap(int a, double x) const noexcept {
        if (!m_cell.periodic(a)) {
            return 0;
        }
        return static_cast<int>(std::floor((x - m_origin[a]) / m_span[a]));
    }

    int column_index(double x, std::size_t axis) const noexcept {
        const int c = static_cast<int>(std::floor(x * m_inv_width[axis]));
        return std::clamp(c, 0, m_dims[axis] - 1);
    }

    static void insertion_sort(Entry* first, Entry* last) noexcept {
        for (Entry* i = first + 1; i < last; ++i) {
            const Entry v = *i;
            Entry* j = i;
            for (; j > first && (j - 1)->lo[0] > v.lo[0]; --j) {
                *j = *(j - 1);
            }
            *j = v;
        }
    }

    /// Translation of image k along axis a, in single precision.
    float offset(int a, int k) const noexcept { return static_cast<float>(k * m_span[a]); }

    /// The limits for the boxes met by box k translated by (tx, ty, tz).
    Limits limits(std::size_t k, float tx, float ty, float tz) const noexcept {
        const float tol = m_tol;
        return {m_lox[k] + tx - tol, m_hix[k] + tx + tol, m_loy[k] + ty - tol,
                m_hiy[k] + ty + tol, m_loz[k] + tz - tol, m_hiz[k] + tz + tol};
    }

    /// Bit k set when box k of the block meets the limits (kPad = 8 boxes).
    static unsigned block_mask(
        const Limits& l,
        const float* lox,
        const float* hix,
        const float* loy,
        const float* hiy,
        const float* loz,
        const float* hiz) noexcept {
#if defined(__AVX__)
        const auto le = [](const float* v, float x) {
            return _mm256_cmp_ps(_mm256_loadu_ps(v), _mm256_set1_ps(x), _CMP_LE_OQ);
        };
        const auto ge = [](const float* v, float x) {
            return _mm256_cmp_ps(_mm256_loadu_ps(v), _mm256_set1_ps(x), _CMP_GE_OQ);
        };
        const __m256 m = _mm256_and_ps(
            _mm256_and_ps(_mm256_and_ps(le(lox, l.hx), ge(hix, l.lx)),
                          _mm256_and_ps(le(loy, l.hy), ge(hiy, l.ly))),
            _mm256_and_ps(le(loz, l.hz), ge(hiz, l.lz)));
        return static_cast<unsigned>(_mm256_movemask_ps(m));
#elif defined(__SSE2__)
        unsigned mask = 0;
        for (int h = 0; h < 2; ++h) {
            const int o = 4 * h;
            const auto le = [o](const float* v, float x) {
                return _mm_cmple_ps(_mm_loadu_ps(v + o), _mm_set1_ps(x));
            };
            const auto ge = [o](const float* v, float x) {
                return _mm_cmpge_ps(_mm_loadu_ps(v + o), _mm_set1_ps(x));
            };
            const __m128 m = _mm_and_ps(
                _mm_and_ps(_mm_and_ps(le(lox, l.hx), ge(hix, l.lx)),
                           _mm_and_ps(le(loy, l.hy), ge(hiy, l.ly))),
                _mm_and_ps(le(loz, l.hz), ge(hiz, l.lz)));
            mask |= static_cast<unsigned>(_mm_movemask_ps(m)) << o;
        }
        return mask;
#else
        unsigned mask = 0;
        for (unsigned k = 0; k < kPad; ++k) {
            const bool ok = (lox[k] <= l.hx) & (hix[k] >= l.lx) & (loy[k] <= l.hy)
                            & (hiy[k] >= l.ly) & (loz[k] <= l.hz) & (hiz[k] >= l.lz);
            mask |= static_cast<unsigned>(ok) << k;
        }
        return mask;
#endif
    }

    /// Calls hit(j) for every box j from index first on (sorted on lower x, ended by sentinels)
    /// whose bounds meet the limits, kPad boxes at a time with a branch-free test per block.
    template<class Hit>
    void scan(const Limits& l, std::size_t first, Hit&& hit) const {
        const float* lox = m_lox.data();
        const float* hix = m_hix.data();
        const float* loy = m_loy.data();
        const float* hiy = m_hiy.data();
        const float* loz = m_loz.data();
        const float* hiz = m_hiz.data();
        for (std::size_t j = first;; j += kPad) {
            unsigned mask = block_mask(l, lox + j, hix + j, loy + j, hiy + j, loz + j, hiz + j);
            while (mask != 0) {
                hit(j + static_cast<std::size_t>(std::countr_zero(mask)));
                mask &= mask - 1;
            }
            if (lox[j + kPad - 1] > l.hx) {
                return;
            }
        }
    }

    /// Box p against box q translated by the image (kx, wy, wz) of q's column: the pair passed
    /// the single-precision test with tolerance; identity, exclusion, and the exact test when
    /// the single-precision overlap does not clear the tolerance.
    void accept(
        std::size_t p,
        std::size_t q,
        int kx,
        int wy,
        int wz,
        std::vector<CandidatePair>& out) const {
        const Entry& ep = m_entries[p];
        const Entry& eq = m_entries[q];
        if (ep.piece == eq.piece) {
            return;
        }
        // excluded(), on the copies of the chain and arc lengths.
        if (ep.chain == eq.chain && m_settings.exclusion_length >= 0
            && std::max(ep.s0, eq.s0) - std::min(ep.s1, eq.s1) < m_settings.exclusion_length) {
            return;
        }
        const geometry::Shift s{
            ep.w[0] - eq.w[0] + kx, ep.w[1] - eq.w[1] + wy, ep.w[2] - eq.w[2] + wz};
        const float ox = offset(0, kx);
        const float oy = offset(1, wy);
        const float oz = offset(2, wz);
        const float tol = m_tol;
        const bool sure = m_lox[q] + ox <= m_hix[p] - tol && m_hix[q] + ox >= m_lox[p] + tol
                          && m_loy[q] + oy <= m_hiy[p] - tol && m_hiy[q] + oy >= m_loy[p] + tol
                          && m_loz[q] + oz <= m_hiz[p] - tol && m_hiz[q] + oz >= m_loz[p] + tol;
        if (!sure
            && !detail::overlaps(
                m_pieces[static_cast<std::size_t>(ep.piece)],
                m_pieces[static_cast<std::size_t>(eq.piece)], m_cell, s)) {
            return;
        }
        detail::emit(out, ep.piece, eq.piece, s);
    }

    /// Advances j to the first box whose lower x is >= key (the boxes are sorted, the column
    /// ends with +inf sentinels). The usual advance is zero to two boxes: the first steps are
    /// branch-free.
    std::size_t advance(std::size_t j, float key) const noexcept {
        const float* lox = m_lox.data();
        j += lox[j] < key ? 1 : 0;
        j += lox[j] < key ? 1 : 0;
        while (lox[j] < key) {
            ++j;
        }
        return j;
    }

    /// A column against itself: each box meets the boxes after it (image 0) and, along a
    /// periodic x, the images k >= 1 of all of them (the images k <= -1 are the same pairs met
    /// from the other box).
    void sweep_self(Column a, std::vector<CandidatePair>& out) const {
        const bool px = m_cell.periodic(0);
        for (std::size_t p = a.first; p != a.last; ++p) {
            scan(limits(p, 0, 0, 0), p + 1, [&](std::size_t q) { accept(p, q, 0, 0, 0, out); });
            if (px) {
                for (int k = 1; m_lox[a.first] + offset(0, k) <= m_hix[p] + m_tol; ++k) {
                    scan(limits(p, -offset(0, k), 0, 0), a.first,
                         [&](std::size_t q) { accept(p, q, k, 0, 0, out); });
                }
            }
        }
    }

    /// Column a against column b translated by (wy, wz) cells: every box of a scans the boxes
    /// of b whose lower x lies in [lo - largest x extent, hi], under every image along a
    /// periodic x.
    void sweep_pair(Column a, Column b, int wy, int wz, std::vector<CandidatePair>& out) const {
        const float oy = offset(1, wy);
        const float oz = offset(2, wz);
        const bool px = m_cell.periodic(0);
        const float reach = m_max_extent_x + m_tol;
        const float b_min = m_lox[b.first];
        const float b_max = m_lox[b.last - 1];
        std::size_t j = b.first;
        for (std::size_t p = a.first; p != a.last; ++p) {
            j = advance(j, m_lox[p] - reach);
            scan(limits(p, 0, -oy, -oz), j, [&](std::size_t q) { accept(p, q, 0, wy, wz, out); });
            if (!px) {
                continue;
            }
            for (int k = 1; b_min + offset(0, k) <= m_hix[p] + m_tol; ++k) {
                scan(limits(p, -offset(0, k), -oy, -oz), b.first,
                     [&](std::size_t q) { accept(p, q, k, wy, wz, out); });
            }
            for (int k = 1;; ++k) {
                const float key = m_lox[p] + offset(0, k) - reach;
                if (key > b_max) {
                    break;
                }
                const std::size_t start = static_cast<std::size_t>(
                    std::lower_bound(m_lox.data() + b.first, m_lox.data() + b.last, key)
                    - m_lox.data());
                scan(limits(p, offset(0, k), -oy, -oz), start,
                     [&](std::size_t q) { accept(p, q, -k, wy, wz, out); });
            }
        }
    }

    /// Boxes too wide for the columns: against every other box, under every image their bounds
    /// allow (the BruteForce test).
    void test_oversize(std::vector<CandidatePair>& out) const {
        if (m_oversize.empty()) {
            return;
        }
        const Vec3<double>& len = m_cell.lengths();
        const auto n = static_cast<std::int32_t>(m_pieces.size());
        for (const std::int32_t i : m_oversize) {
            const Piece& a = m_pieces[static_cast<std::size_t>(i)];
            for (std::int32_t j = 0; j < n; ++j) {
                // Oversize against oversize once (j > i); against the others always.
                if (j == i || (m_column[static_cast<std::size_t>(j)] < 0 && j < i)) {
                    continue;
                }
                const Piece& b = m_pieces[static_cast<std::size_t>(j)];
                if (excluded(a, b, m_settings)) {
                    continue;
                }
                std::array<int, 3> k0{0, 0, 0};
                std::array<int, 3> k1{0, 0, 0};
                for (int ax = 0; ax < 3; ++ax) {
                    if (m_cell.periodic(ax)) {
                        const auto u = static_cast<std::size_t>(ax);
                        detail::shift_range(
                            a.box.lo[ax], a.box.hi[ax], b.box.lo[ax], b.box.hi[ax], len[ax], k0[u],
                            k1[u]);
                    }
                }
                for (int kx = k0[0]; kx <= k1[0]; ++kx) {
                    for (int ky = k0[1]; ky <= k1[1]; ++ky) {
                        for (int kz = k0[2]; kz <= k1[2]; ++kz) {
                            const geometry::Shift s{kx, ky, kz};
                            if (detail::overlaps(a, b, m_cell, s)) {
                                detail::emit(out, i, j, s);
                            }
                        }
                    }
                }
            }
        }
    }

    CellSweepSettings m_grid_settings;
    std::array<int, 2> m_dims{1, 1};
    std::array<double, 2> m_width{1, 1};
    std::array<double, 2> m_inv_width{1, 1};
    Vec3<double> m_origin = Vec3<double>::Zero();
    Vec3<double> m_span = Vec3<double>::Ones();
    float m_tol = 0;
    float m_max_extent_x = 0;
    std::vector<Entry> m_entries;
    std::vector<float> m_lox, m_hix, m_loy, m_hiy, m_loz, m_hiz;
    std::vector<std::size_t> m_start;
    std::vector<std::size_t> m_count;
    std::vector<std::int32_t> m_column;
    std::vector<std::int32_t> m_oversize;
};

static_assert(BroadPhase<CellSweep>);

} // namespace tangle::search
