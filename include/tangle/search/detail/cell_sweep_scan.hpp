#pragma once
/// @file
/// @brief CellSweep: the columns built from the boxes, and the scan of each column (the block
/// test in single precision, the exact test of the pairs it cannot decide), in the variant of
/// the translation unit's instruction set.

#include <tangle/search/cell_sweep.hpp>

namespace tangle::search {
inline namespace TANGLE_CELL_SWEEP_ISA {

inline void CellSweep::build_columns(std::span<const Piece> pieces) {
    choose_columns(pieces);
    count_copies(pieces);
    stage_copies(pieces);
    sort_columns();
}

inline void CellSweep::choose_columns(std::span<const Piece> pieces) {
    const std::size_t n = pieces.size();
    const geometry::PeriodicCell& cell = m_cell;
    // Mean extents (for the column width) on a sample of the boxes, unless y or z is open:
    // then all boxes, for the bounds of the columns. Any width gives the same pairs.
    const bool open_yz = !m_cell.periodic(1) || !m_cell.periodic(2);
    const std::size_t stride = open_yz ? 1 : std::max<std::size_t>(1, n / 4096);
    double sum_extent = 0;
    double sum_extent_x = 0;
    std::size_t sampled = 0;
    Vec3<double> lo = Vec3<double>::Constant(std::numeric_limits<double>::infinity());
    Vec3<double> hi = -lo;
    for (std::size_t i = 0; i < n; i += stride) {
        const auto& b = pieces[i].box;
        detail::check_piece(i, pieces[i]);
        const Vec3<double> e = b.hi - b.lo;
        sum_extent += e.y() + e.z();
        sum_extent_x += e.x();
        lo = lo.cwiseMin(b.lo);
        hi = hi.cwiseMax(b.hi);
        ++sampled;
    }
    const double mean_extent = 0.5 * sum_extent / static_cast<double>(sampled);
    for (int a = 0; a < 3; ++a) {
        if (m_cell.periodic(a)) {
            m_origin[a] = cell.origin()[a];
            m_span[a] = cell.lengths()[a];
        } else if (a == 0) {
            // Open x: no translation, no columns; the origin only shifts the coordinates.
            m_origin[a] = 0.5 * (lo[a] + hi[a]);
            m_span[a] = std::max(hi[a] - lo[a], 1e-300);
        } else {
            m_origin[a] = lo[a];
            m_span[a] = std::max(hi[a] - lo[a], 1e-300);
        }
    }
    const double max_columns =
        std::max(1.0, m_grid_settings.max_columns_per_piece * static_cast<double>(n));
    const double mean_extent_x = sum_extent_x / static_cast<double>(sampled);
    double h = m_grid_settings.column_factor > 0
                   ? m_grid_settings.column_factor * mean_extent
                   : modelled_width(
                       mean_extent, mean_extent_x,
                       static_cast<double>(n) / (m_span[0] * m_span[1] * m_span[2]));
    if (!(h > 0)) {
        h = std::sqrt(m_span[1] * m_span[2] / static_cast<double>(n));
    }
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
        m_dims[ua] = static_cast<int>(std::clamp(std::floor(m_span[a] / h), 1.0, double(1 << 20)));
        m_inv_width[ua] = m_dims[ua] / m_span[a];
    }
    m_inv_lx = 1.0 / m_span.x();
}

inline void CellSweep::count_copies(std::span<const Piece> pieces) {
    const std::size_t n = pieces.size();
    const std::size_t n_columns =
        static_cast<std::size_t>(m_dims[0]) * static_cast<std::size_t>(m_dims[1]);
    // Pass 1: the check of every box, column ranges, copies per column, and the largest
    // extent, coordinates and arc lengths (for the tolerances).
    m_ranges.resize(n);
    m_count.assign(n_columns, 0);
    double max_extent = 0;
    double max_abs = 0;
    double max_x = 0;
    double max_s = 0;
    for (std::size_t i = 0; i < n; ++i) {
        const Piece& p = pieces[i];
        const auto& b = p.box;
        detail::check_piece(i, p);
        max_extent = std::max(max_extent, (b.hi - b.lo).maxCoeff());
        max_abs =
            std::max(max_abs, std::max(b.lo.cwiseAbs().maxCoeff(), b.hi.cwiseAbs().maxCoeff()));
        max_x = std::max(
            max_x, std::max(std::abs(b.lo.x() - m_origin.x()), std::abs(b.hi.x() - m_origin.x())));
        max_s = std::max(max_s, std::max(std::abs(p.s0), std::abs(p.s1)));
        auto& r = m_ranges[i];
        r = {
            cell_of(1, b.lo.y(), -kIndexMargin), cell_of(1, b.hi.y(), kIndexMargin),
            cell_of(2, b.lo.z(), -kIndexMargin), cell_of(2, b.hi.z(), kIndexMargin)};
        for_each_column(r, [&](std::size_t c, int, int, unsigned) { ++m_count[c]; });
    }
    // Tolerance of the single-precision test. Stored coordinates are relative to the
    // origin and below m = the cell (or the open x range) plus the largest box,
    // translations k L along x too; a compared value carries at most four roundings of
    // 2^-24 m each, plus the double rounding of the translation, below 2^-50 of the largest
    // input coordinate.
    const double span_x = m_cell.periodic(0) ? m_span.x() : max_x;
    const double m = 2.0 * (std::max({span_x, m_span.y(), m_span.z()}) + max_extent);
    m_tol = static_cast<float>(0x1p-20 * m + 0x1p-44 * max_abs);
    // Same for the arc-length gap of chain neighbours (three roundings of 2^-24 s).
    m_exclusion = m_settings.exclusion_length < 0
                      ? -std::numeric_limits<float>::infinity()
                      : static_cast<float>(m_settings.exclusion_length - 0x1p-20 * max_s);
    // Column c holds its copies at [m_start[c], m_end[c]), then kPad sentinels (lower x =
    // +inf) that end every scan without a bounds check.
    m_start.resize(n_columns + 1);
    m_end.resize(n_columns);
    m_start[0] = 0;
    for (std::size_t c = 0; c < n_columns; ++c) {
        m_end[c] = m_start[c];
        m_start[c + 1] = m_start[c] + m_count[c] + kPad;
    }
    const std::size_t total = m_start[n_columns];
    m_stage.resize(total);
}

inline void CellSweep::stage_copies(std::span<const Piece> pieces) {
    const std::size_t n = pieces.size();
    // Pass 2: the copies, relative to the origin, translated into the cell, in column
    // order (unsorted).
    for (std::size_t i = 0; i < n; ++i) {
        const Piece& p = pieces[i];
        const int wx = wrap_x(p.box.lo.x());
        require(
            std::abs(wx) < std::numeric_limits<std::int16_t>::max(), "CellSweep: box lower x",
            p.box.lo.x(), "within 32767 cell lengths of the cell");
        const double tx = m_origin.x() + wx * m_span.x();
        const float lx = static_cast<float>(p.box.lo.x() - tx);
        const float hx = static_cast<float>(p.box.hi.x() - tx);
        for_each_column(m_ranges[i], [&](std::size_t c, int wy, int wz, unsigned flags) {
            const std::size_t k = m_end[c]++;
            const double ty = m_origin.y() + wy * m_span.y();
            const double tz = m_origin.z() + wz * m_span.z();
            m_stage[k] = {
                {lx, hx, static_cast<float>(p.box.lo.y() - ty),
                 static_cast<float>(p.box.hi.y() - ty), static_cast<float>(p.box.lo.z() - tz),
                 static_cast<float>(p.box.hi.z() - tz)},
                static_cast<std::int32_t>(flags),
                p.chain,
                static_cast<std::int32_t>(i),
                {static_cast<std::int16_t>(wx), static_cast<std::int16_t>(wy),
                 static_cast<std::int16_t>(wz), 0},
                p.s0,
                p.s1};
        });
    }
}

inline void CellSweep::sort_columns() {
    const std::size_t n_columns = m_end.size();
    const std::size_t total = m_start[n_columns];
    // Each column sorted on lower x into the arrays the scans read, closed by sentinels.
    for (auto* v : {&m_lox, &m_hix, &m_loy, &m_hiy, &m_loz, &m_hiz}) {
        v->resize(total);
    }
    m_flags.resize(total);
    m_chain.resize(total);
    m_s0.resize(total);
    m_s1.resize(total);
    m_arc.resize(total);
    m_piece.resize(total);
    m_w.resize(total);
    constexpr float inf = std::numeric_limits<float>::infinity();
    for (std::size_t c = 0; c < n_columns; ++c) {
        sort_column(m_start[c], m_end[c]);
        for (std::size_t k = m_end[c]; k < m_start[c + 1]; ++k) {
            m_lox[k] = m_loy[k] = m_loz[k] = inf;
            m_hix[k] = m_hiy[k] = m_hiz[k] = -inf;
            m_flags[k] = 0;
            m_chain[k] = 0;
            m_s0[k] = m_s1[k] = 0;
            m_arc[k] = {0, 0};
            m_piece[k] = -1;
            m_w[k] = {0, 0, 0, 0};
        }
    }
}

inline void CellSweep::sort_column(std::size_t first, std::size_t last) {
    const std::size_t n = last - first;
    m_keys.resize(n);
    const Staged* st = m_stage.data() + first;
    if (n >= 32) {
        float lo = st[0].b[0];
        float hi = lo;
        for (std::size_t k = 1; k < n; ++k) {
            lo = std::min(lo, st[k].b[0]);
            hi = std::max(hi, st[k].b[0]);
        }
        const double scale = hi > lo ? static_cast<double>(n) / (double(hi) - lo) : 0.0;
        m_bucket.assign(n + 1, 0);
        m_key_bucket.resize(n);
        for (std::size_t k = 0; k < n; ++k) {
            const auto b =
                std::min(n - 1, static_cast<std::size_t>((double(st[k].b[0]) - lo) * scale));
            m_key_bucket[k] = static_cast<std::uint32_t>(b);
            ++m_bucket[b + 1];
        }
        for (std::size_t b = 0; b < n; ++b) {
            m_bucket[b + 1] += m_bucket[b];
        }
        for (std::size_t k = 0; k < n; ++k) {
            m_keys[m_bucket[m_key_bucket[k]]++] = {st[k].b[0], static_cast<std::uint32_t>(k)};
        }
    } else {
        for (std::size_t k = 0; k < n; ++k) {
            m_keys[k] = {st[k].b[0], static_cast<std::uint32_t>(k)};
        }
    }
    for (std::size_t i = 1; i < n; ++i) {
        const auto v = m_keys[i];
        std::size_t j = i;
        for (; j > 0 && v.first < m_keys[j - 1].first; --j) {
            m_keys[j] = m_keys[j - 1];
        }
        m_keys[j] = v;
    }
    for (std::size_t k = 0; k < n; ++k) {
        const Staged& e = st[m_keys[k].second];
        const std::size_t d = first + k;
        m_lox[d] = e.b[0];
        m_hix[d] = e.b[1];
        m_loy[d] = e.b[2];
        m_hiy[d] = e.b[3];
        m_loz[d] = e.b[4];
        m_hiz[d] = e.b[5];
        m_flags[d] = e.flags;
        m_chain[d] = e.chain;
        m_s0[d] = static_cast<float>(e.s0d);
        m_s1[d] = static_cast<float>(e.s1d);
        m_arc[d] = {e.s0d, e.s1d};
        m_piece[d] = e.piece;
        m_w[d] = e.w;
    }
}

inline unsigned CellSweep::block_mask(
    const Limits& l,
    const float* const* v,
    const std::int32_t* flags,
    const std::int32_t* chain) noexcept {
#if defined(TANGLE_CELL_SWEEP_AVX2)
    const auto le = [](const float* x, float y) {
        return _mm256_cmp_ps(_mm256_loadu_ps(x), _mm256_set1_ps(y), _CMP_LE_OQ);
    };
    const auto ge = [](const float* x, float y) {
        return _mm256_cmp_ps(_mm256_loadu_ps(x), _mm256_set1_ps(y), _CMP_GE_OQ);
    };
    const __m256i need = _mm256_set1_epi32(l.need);
    const __m256i f = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(flags));
    const __m256 fl = _mm256_castsi256_ps(_mm256_cmpeq_epi32(_mm256_and_si256(f, need), need));
    const __m256 m = _mm256_and_ps(
        _mm256_and_ps(
            _mm256_and_ps(le(v[0], l.hx), ge(v[1], l.lx)),
            _mm256_and_ps(le(v[2], l.hy), ge(v[3], l.ly))),
        _mm256_and_ps(_mm256_and_ps(le(v[4], l.hz), ge(v[5], l.lz)), fl));
    // Surely excluded chain neighbours: same chain, arc-length gap below the threshold.
    const __m256 same = _mm256_castsi256_ps(_mm256_cmpeq_epi32(
        _mm256_loadu_si256(reinterpret_cast<const __m256i*>(chain)), _mm256_set1_epi32(l.chain)));
    const __m256 gap = _mm256_sub_ps(
        _mm256_max_ps(_mm256_loadu_ps(v[6]), _mm256_set1_ps(l.s0)),
        _mm256_min_ps(_mm256_loadu_ps(v[7]), _mm256_set1_ps(l.s1)));
    const __m256 excluded =
        _mm256_and_ps(same, _mm256_cmp_ps(gap, _mm256_set1_ps(l.exclusion), _CMP_LT_OQ));
    return static_cast<unsigned>(_mm256_movemask_ps(_mm256_andnot_ps(excluded, m)));
#elif defined(TANGLE_CELL_SWEEP_SSE2)
    unsigned mask = 0;
    for (int half = 0; half < 2; ++half) {
        const int o = 4 * half;
        const auto le = [o](const float* x, float y) {
            return _mm_cmple_ps(_mm_loadu_ps(x + o), _mm_set1_ps(y));
        };
        const auto ge = [o](const float* x, float y) {
            return _mm_cmpge_ps(_mm_loadu_ps(x + o), _mm_set1_ps(y));
        };
        const __m128i need = _mm_set1_epi32(l.need);
        const __m128i f = _mm_loadu_si128(reinterpret_cast<const __m128i*>(flags + o));
        const __m128 fl = _mm_castsi128_ps(_mm_cmpeq_epi32(_mm_and_si128(f, need), need));
        const __m128 m = _mm_and_ps(
            _mm_and_ps(
                _mm_and_ps(le(v[0], l.hx), ge(v[1], l.lx)),
                _mm_and_ps(le(v[2], l.hy), ge(v[3], l.ly))),
            _mm_and_ps(_mm_and_ps(le(v[4], l.hz), ge(v[5], l.lz)), fl));
        const __m128 same = _mm_castsi128_ps(_mm_cmpeq_epi32(
            _mm_loadu_si128(reinterpret_cast<const __m128i*>(chain + o)), _mm_set1_epi32(l.chain)));
        const __m128 gap = _mm_sub_ps(
            _mm_max_ps(_mm_loadu_ps(v[6] + o), _mm_set1_ps(l.s0)),
            _mm_min_ps(_mm_loadu_ps(v[7] + o), _mm_set1_ps(l.s1)));
        const __m128 excluded = _mm_and_ps(same, _mm_cmplt_ps(gap, _mm_set1_ps(l.exclusion)));
        mask |= static_cast<unsigned>(_mm_movemask_ps(_mm_andnot_ps(excluded, m))) << o;
    }
    return mask;
#else
    unsigned mask = 0;
    for (unsigned k = 0; k < kPad; ++k) {
        const bool excluded = (chain[k] == l.chain)
                              & (std::max(v[6][k], l.s0) - std::min(v[7][k], l.s1) < l.exclusion);
        const bool ok = (v[0][k] <= l.hx) & (v[1][k] >= l.lx) & (v[2][k] <= l.hy)
                        & (v[3][k] >= l.ly) & (v[4][k] <= l.hz) & (v[5][k] >= l.lz)
                        & ((flags[k] & l.need) == l.need) & !excluded;
        mask |= static_cast<unsigned>(ok) << k;
    }
    return mask;
#endif
}

inline void
CellSweep::scan(std::size_t p, int k, std::size_t first, std::vector<CandidatePair>& out) const {
    const float tol = m_tol;
    const float ox = offset(k);
    const Limits l{
        m_lox[p] - ox - tol, m_hix[p] - ox + tol, m_loy[p] - tol, m_hiy[p] + tol, m_loz[p] - tol,
        m_hiz[p] + tol,      3 & ~m_flags[p],     m_chain[p],     m_s0[p],        m_s1[p],
        m_exclusion};
    // The block tests append their hits to a buffer on the stack without branching; the
    // hits are decided when it is nearly full and at the end of the scan.
    std::array<std::uint32_t, kHits> hits; // NOLINT(*-member-init): written before read
    std::size_t n_hits = 0;
    const float* const base[8] = {m_lox.data(), m_hix.data(), m_loy.data(), m_hiy.data(),
                                  m_loz.data(), m_hiz.data(), m_s0.data(),  m_s1.data()};
    const std::int32_t* flags = m_flags.data();
    const std::int32_t* chain = m_chain.data();
    for (std::size_t j = first;; j += kPad) {
        const float* v[8];
        for (int a = 0; a < 8; ++a) {
            v[a] = base[a] + j;
        }
        const unsigned mask = block_mask(l, v, flags + j, chain + j);
        for (unsigned b = 0; b < kPad; ++b) {
            hits[n_hits] = static_cast<std::uint32_t>(j + b);
            n_hits += (mask >> b) & 1u;
        }
        if (n_hits > kHits - kPad) {
            for (std::size_t h = 0; h < n_hits; ++h) {
                accept(p, hits[h], k, ox, out);
            }
            n_hits = 0;
        }
        if (base[0][j + kPad - 1] > l.hx) {
            break;
        }
    }
    for (std::size_t h = 0; h < n_hits; ++h) {
        accept(p, hits[h], k, ox, out);
    }
}

inline void CellSweep::accept(
    std::size_t p, std::size_t q, int k, float ox, std::vector<CandidatePair>& out) const {
    const std::int32_t a = m_piece[p];
    const std::int32_t b = m_piece[q];
    if (a == b) {
        return;
    }
    if (m_chain[p] == m_chain[q]) {
        // The block test dropped the pairs surely excluded; the others are decided here.
        // excluded(), on the copies of the arc lengths.
        const auto& sp = m_arc[p];
        const auto& sq = m_arc[q];
        if (m_settings.exclusion_length >= 0
            && std::max(sp[0], sq[0]) - std::min(sp[1], sq[1]) < m_settings.exclusion_length) {
            return;
        }
    }
    const auto& wp = m_w[p];
    const auto& wq = m_w[q];
    const geometry::Shift s{wp[0] - wq[0] + k, wp[1] - wq[1], wp[2] - wq[2]};
    const float tol = m_tol;
    // Bitwise: all six comparisons without branches.
    const unsigned sure = static_cast<unsigned>(m_lox[q] + ox <= m_hix[p] - tol)
                          & static_cast<unsigned>(m_hix[q] + ox >= m_lox[p] + tol)
                          & static_cast<unsigned>(m_loy[q] <= m_hiy[p] - tol)
                          & static_cast<unsigned>(m_hiy[q] >= m_loy[p] + tol)
                          & static_cast<unsigned>(m_loz[q] <= m_hiz[p] - tol)
                          & static_cast<unsigned>(m_hiz[q] >= m_loz[p] + tol);
    if (!sure
        && !detail::overlaps(
            m_pieces[static_cast<std::size_t>(a)], m_pieces[static_cast<std::size_t>(b)], m_cell,
            s)) {
        return;
    }
    // detail::emit() without branches: the smaller index first, the shift negated if the
    // order is swapped.
    const bool swap = b < a;
    const int sign = swap ? -1 : 1;
    out.push_back({swap ? b : a, swap ? a : b, {sign * s[0], sign * s[1], sign * s[2]}});
}

} // namespace TANGLE_CELL_SWEEP_ISA
} // namespace tangle::search
