#pragma once
/// @file
/// @brief The closest approach of the fibres' centre lines, by a direct search on samples,
/// independent of the contact detection: an audit that no fibre has passed into another.

#include <tangle/assembly/elastic_fibres.hpp>
#include <tangle/contact/centreline.hpp>
#include <tangle/core/error.hpp>
#include <tangle/core/types.hpp>
#include <tangle/geometry/periodic_cell.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

namespace tangle::contact {

/// Result of closest_approach(): the smallest distance between two centre lines over the sum
/// of their sections' extents along it (1 when no two touch), where it is (fibre and abscissa
/// of each side), the number of sample pairs that overlap, and the smallest distance over the
/// sum of the nominal radii (the sections as undeformed disks).
struct Approach {
    double ratio = 1;
    std::size_t fibre_a = 0, fibre_b = 0;
    double s_a = 0, s_b = 0;
    std::size_t overlapping_pairs = 0;
    double nominal = 1;
    /// The same ratio over the overlaps that no carrier stands beside (a contact the detection
    /// missed), and where the deepest of them is; ratio itself when no carriers are given.
    double missed = 1;
    std::size_t missed_fibre_a = 0, missed_fibre_b = 0;
    double missed_s_a = 0, missed_s_b = 0;
};

/// A loaded contact element as closest_approach() sees it: its two fibres and abscissae.
struct Carrier {
    std::size_t fibre_l = 0, fibre_m = 0;
    double s_l = 0, s_m = 0;
};

namespace detail {

/// A sample of closest_approach(): a point of a centre line with its section.
struct AuditSample {
    Vec3<double> x;
    double s;    ///< abscissa on its fibre
    double line; ///< abscissa along its line
    double radius;
    double h; ///< the length of its element
    Vec3<double> g1;
    Vec3<double> g2;
    double reach; ///< the largest extent of the section: r times G's largest singular value
    std::size_t fibre;
    int line_id;
    /// Within a radius of a free end: the end's centre and outward tangent (else zero).
    Vec3<double> tip_point = Vec3<double>::Zero();
    Vec3<double> tip_out = Vec3<double>::Zero();
};

/// The samples of closest_approach(): samples_per_element points per element of every fibre
/// plus the nodes, with their sections; rmax is the largest extent of a section.
template<class Element>
std::vector<AuditSample> audit_samples(
    const assembly::ElasticFibres<Element>& fibres,
    const Vector& q,
    const std::vector<std::pair<int, double>>& chains,
    int samples_per_element,
    double& rmax) {
    using Sample = AuditSample;
    // The lengths, and which ends are free (not continued by the next fibre of the line).
    std::vector<double> length(fibres.fibres());
    for (std::size_t f = 0; f < fibres.fibres(); ++f) {
        length[f] = CentrelineView<Element>(fibres, f, q).length();
    }
    auto continued = [&](std::size_t f, bool at_end) {
        if (chains.empty()) {
            return false;
        }
        const double at = chains[f].second + (at_end ? length[f] : 0.0);
        for (std::size_t g = 0; g < fibres.fibres(); ++g) {
            if (g == f || chains[g].first != chains[f].first) {
                continue;
            }
            const double other = chains[g].second + (at_end ? 0.0 : length[g]);
            if (std::abs(other - at) <= 1e-9 * (1 + std::abs(at))) {
                return true;
            }
        }
        return false;
    };
    std::vector<Sample> samples;
    rmax = 0;
    for (std::size_t f = 0; f < fibres.fibres(); ++f) {
        const CentrelineView<Element> v(fibres, f, q);
        const double r = v.radius();
        rmax = std::max(rmax, r);
        const int line_id = chains.empty() ? static_cast<int>(f) : chains[f].first;
        const double offset = chains.empty() ? 0.0 : chains[f].second;
        const bool free_start = !continued(f, false);
        const bool free_end = !continued(f, true);
        const SectionState start = v.at(0.0);
        const SectionState end = v.at(v.length());
        for (int e = 0; e < v.elements(); ++e) {
            const int first = e == 0 ? 0 : 1;
            for (int k = first; k <= samples_per_element; ++k) {
                const double s = v.element_start(e) + v.element_length(e) * k / samples_per_element;
                const SectionState st = v.at(s);
                const double a11 = st.g1.squaredNorm();
                const double a12 = st.g1.dot(st.g2);
                const double a22 = st.g2.squaredNorm();
                const double top =
                    0.5 * (a11 + a22 + std::sqrt((a11 - a22) * (a11 - a22) + 4 * a12 * a12));
                const double reach = r * std::max(1.0, std::sqrt(top));
                rmax = std::max(rmax, reach);
                Sample p{st.x0, s,     offset + s, r, v.element_length(e),
                         st.g1, st.g2, reach,      f, line_id};
                if (free_start && s <= r) {
                    p.tip_point = start.x0;
                    p.tip_out = -start.dx0.normalized();
                } else if (free_end && s >= v.length() - r) {
                    p.tip_point = end.x0;
                    p.tip_out = end.dx0.normalized();
                }
                samples.push_back(p);
            }
        }
    }
    return samples;
}

/// The extent of a sample's section along unit direction u: r |G^T u| / |P u|.
inline double section_extent(const AuditSample& p, const Vec3<double>& u) {
    const double b1 = p.g1.dot(u);
    const double b2 = p.g2.dot(u);
    const double a11 = p.g1.squaredNorm();
    const double a12 = p.g1.dot(p.g2);
    const double a22 = p.g2.squaredNorm();
    const double det = a11 * a22 - a12 * a12;
    // |P u|^2 = b^T (G^T G)^-1 b
    const double pn2 = (a22 * b1 * b1 - 2 * a12 * b1 * b2 + a11 * b2 * b2) / det;
    const double gn2 = b1 * b1 + b2 * b2;
    return pn2 > 1e-24 ? p.radius * std::sqrt(gn2 / pn2) : p.radius;
}

/// The carriers of closest_approach() by their pair of fibres (the smaller first), and whether
/// one stands beside two samples: within one element length of each, on its fibre.
class CarrierIndex {
  public:
    explicit CarrierIndex(std::vector<Carrier> carriers) : m_carriers(std::move(carriers)) {
        for (auto& c : m_carriers) {
            if (c.fibre_m < c.fibre_l) {
                std::swap(c.fibre_l, c.fibre_m);
                std::swap(c.s_l, c.s_m);
            }
        }
        std::sort(m_carriers.begin(), m_carriers.end(), by_pair);
    }

    bool beside(const AuditSample& a, const AuditSample& b) const {
        const AuditSample& lo = a.fibre <= b.fibre ? a : b;
        const AuditSample& hi = a.fibre <= b.fibre ? b : a;
        const auto [first, last] = std::equal_range(
            m_carriers.begin(), m_carriers.end(), Carrier{lo.fibre, hi.fibre, 0, 0}, by_pair);
        return std::any_of(first, last, [&](const Carrier& c) {
            const bool direct = std::abs(c.s_l - lo.s) <= lo.h && std::abs(c.s_m - hi.s) <= hi.h;
            // A fibre against itself: either abscissa may be either sample's.
            const bool swapped = lo.fibre == hi.fibre && std::abs(c.s_l - hi.s) <= hi.h
                                 && std::abs(c.s_m - lo.s) <= lo.h;
            return direct || swapped;
        });
    }

  private:
    static bool by_pair(const Carrier& x, const Carrier& y) {
        return std::pair(x.fibre_l, x.fibre_m) < std::pair(y.fibre_l, y.fibre_m);
    }
    std::vector<Carrier> m_carriers;
};

/// The cells of closest_approach(), no smaller than the largest contact distance: overlapping
/// pairs lie in the same or neighbouring cells. Along a periodic axis the cells tile the period.
struct AuditGrid {
    const geometry::PeriodicCell& cell;
    std::array<int, 3> n{1, 1, 1};
    std::array<double, 3> width{};
    std::array<double, 3> low{0, 0, 0};

    AuditGrid(
        const geometry::PeriodicCell& cell_, const std::vector<AuditSample>& samples, double size)
        : cell(cell_), width{size, size, size} {
        for (int a = 0; a < 3; ++a) {
            const auto i = static_cast<std::size_t>(a);
            if (cell.periodic(a)) {
                n[i] = std::max(1, static_cast<int>(std::floor(cell.lengths()[a] / size)));
                width[i] = cell.lengths()[a] / n[i];
                low[i] = cell.origin()[a];
            } else {
                double lo = std::numeric_limits<double>::infinity();
                double hi = -lo;
                for (const auto& p : samples) {
                    lo = std::min(lo, p.x[a]);
                    hi = std::max(hi, p.x[a]);
                }
                low[i] = lo;
                n[i] = std::max(1, static_cast<int>(std::floor((hi - lo) / size)) + 1);
            }
        }
    }

    int index(const Vec3<double>& x, int a) const {
        const auto i = static_cast<std::size_t>(a);
        int k = static_cast<int>(std::floor((x[a] - low[i]) / width[i]));
        if (cell.periodic(a)) {
            k %= n[i];
            k += k < 0 ? n[i] : 0;
        } else {
            k = std::clamp(k, 0, n[i] - 1);
        }
        return k;
    }

    std::array<int, 3> cell_of(const Vec3<double>& x) const {
        return {index(x, 0), index(x, 1), index(x, 2)};
    }

    std::int64_t key(const std::array<int, 3>& c) const {
        return (static_cast<std::int64_t>(c[0]) * n[1] + c[1]) * n[2] + c[2];
    }
};

} // namespace detail

/// The closest approach of the centre lines of @p fibres at configuration @p q in @p cell
/// (every periodic image), sampled @p samples_per_element times per element plus the nodes,
/// over the sample pairs that overlap. Parts of one line closer
/// than @p exclusion along it are never paired: with @p chains (fibre f is the part of line
/// chains[f].first from arc length chains[f].second on, as ContactDetector::set_chains()) the
/// distance along the line counts across the periodic junctions; without, each fibre is its
/// own line. A uniform grid of cells of the largest contact distance finds the pairs in
/// O(samples). The sampled distance exceeds the true one by at most a quarter of the sample
/// spacing squared over the distance (crossing lines) or by nothing (parallel ones).
///
/// Two samples overlap when their distance d is below the sum of their sections' extents
/// along the line between them. The enriched kinematics deform the sections: the section of
/// a sample maps the disk of radius r by its directors G = [g1 g2], and its extent along a
/// unit direction n is r |G^T n| / |P n|, P the projection on the section's plane (the
/// support of the ellipse along the in-plane part of n, scaled back to n): r for an
/// undeformed section whatever n, r c for a section stretched by c. Under the contact
/// pressures of a dense sample the sections flatten by several per cent where fibres press
/// on one another, and the nominal ratio (d over r_a + r_b) then reads an overlap that the
/// deformed outlines do not have.
///
/// The fibres end with flat sections: a sample within a radius of a free end (one that does
/// not continue into the next fibre of its line) is not paired with a point beyond the plane
/// of that end, where the distance of the centre lines says nothing of an overlap.
///
/// With penalised contact the ratio is 1 - p / (r_a + r_b), p the deepest penetration. An
/// overlap of two samples within one element length (each on its fibre, the length of the
/// sample's element) of a carrier of the same two fibres lies where that contact element
/// pushes them apart: it is the dent a point load leaves beside itself, the sections of
/// the loaded element flattened while the next ones are not, or the other side of a node
/// where the tangents of C0 elements jump. Approach::missed is the ratio over the others:
/// far below 1 - penetration target, a contact the detection missed.
template<class Element>
Approach closest_approach(
    const assembly::ElasticFibres<Element>& fibres,
    const Vector& q,
    const geometry::PeriodicCell& cell,
    const std::vector<std::pair<int, double>>& chains,
    double exclusion,
    int samples_per_element = 8,
    std::vector<Carrier> carriers = {}) {
    require(
        samples_per_element >= 1, "closest_approach: samples per element", samples_per_element,
        ">= 1");
    require(
        std::isfinite(exclusion) && exclusion >= 0, "closest_approach: exclusion length", exclusion,
        ">= 0");
    require(
        chains.empty() || chains.size() == fibres.fibres(), "closest_approach: chains",
        chains.size(), "none or one per fibre");
    require(
        q.size() == fibres.dofs(), "closest_approach: configuration size", q.size(), "9 x nodes");
    using Sample = detail::AuditSample;
    double rmax = 0;
    const std::vector<Sample> samples =
        detail::audit_samples(fibres, q, chains, samples_per_element, rmax);
    Approach out;
    if (samples.empty()) {
        return out;
    }
    for (int a = 0; a < 3; ++a) {
        require(
            !cell.periodic(a) || cell.lengths()[a] >= 4 * rmax, "closest_approach: periodic length",
            cell.lengths()[a], ">= twice the largest contact distance (one image per pair)");
    }
    const detail::AuditGrid grid(cell, samples, 2 * rmax);
    const auto& n = grid.n;
    std::vector<std::pair<std::int64_t, std::size_t>> binned(samples.size());
    for (std::size_t p = 0; p < samples.size(); ++p) {
        binned[p] = {grid.key(grid.cell_of(samples[p].x)), p};
    }
    std::sort(binned.begin(), binned.end());
    const detail::CarrierIndex carried(std::move(carriers));
    double missed = std::numeric_limits<double>::infinity();
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t p = 0; p < samples.size(); ++p) {
        const Sample& a = samples[p];
        const std::array<int, 3> c = grid.cell_of(a.x);
        // The neighbouring cells, each once (an axis of fewer than three cells has fewer).
        std::array<std::array<int, 3>, 3> around{};
        std::array<int, 3> count{0, 0, 0};
        for (int ax = 0; ax < 3; ++ax) {
            const auto i = static_cast<std::size_t>(ax);
            for (int d = -1; d <= 1; ++d) {
                int k = c[i] + d;
                if (cell.periodic(ax)) {
                    k = ((k % n[i]) + n[i]) % n[i];
                } else if (k < 0 || k >= n[i]) {
                    continue;
                }
                const auto end = around[i].begin() + count[i];
                if (std::find(around[i].begin(), end, k) == end) {
                    around[i][static_cast<std::size_t>(count[i]++)] = k;
                }
            }
        }
        for (int ii = 0; ii < count[0]; ++ii) {
            for (int jj = 0; jj < count[1]; ++jj) {
                for (int kk0 = 0; kk0 < count[2]; ++kk0) {
                    const int i = around[0][static_cast<std::size_t>(ii)];
                    const int j = around[1][static_cast<std::size_t>(jj)];
                    const int k = around[2][static_cast<std::size_t>(kk0)];
                    const std::int64_t kk = grid.key({i, j, k});
                    auto it = std::lower_bound(
                        binned.begin(), binned.end(), std::pair{kk, std::size_t{0}});
                    for (; it != binned.end() && it->first == kk; ++it) {
                        if (it->second <= p) {
                            continue; // each pair once
                        }
                        const Sample& b = samples[it->second];
                        if (a.line_id == b.line_id && std::abs(a.line - b.line) < exclusion) {
                            continue;
                        }
                        const Vec3<double> ab = cell.minimum_image(a.x - b.x);
                        // A fibre ends with a flat section: near a free end, a point beyond
                        // the end's plane is not inside it.
                        if ((b.tip_out.dot(ab + b.x - b.tip_point) > 0)
                            || (a.tip_out.dot(a.x - ab - a.tip_point) > 0)) {
                            continue;
                        }
                        const double d = ab.norm();
                        const double nominal = a.radius + b.radius;
                        if (d >= std::max(nominal, a.reach + b.reach)) {
                            continue;
                        }
                        out.nominal = std::min(out.nominal, d / nominal);
                        const double contact = d > 0 ? detail::section_extent(a, ab / d)
                                                           + detail::section_extent(b, ab / d)
                                                     : a.radius + b.radius;
                        if (d >= contact) {
                            continue;
                        }
                        ++out.overlapping_pairs;
                        if (d / contact < best) {
                            best = d / contact;
                            out.fibre_a = a.fibre;
                            out.fibre_b = b.fibre;
                            out.s_a = a.s;
                            out.s_b = b.s;
                        }
                        if (d / contact < missed && !carried.beside(a, b)) {
                            missed = d / contact;
                            out.missed_fibre_a = a.fibre;
                            out.missed_fibre_b = b.fibre;
                            out.missed_s_a = a.s;
                            out.missed_s_b = b.s;
                        }
                    }
                }
            }
        }
    }
    out.ratio = std::min(1.0, best);
    out.missed = std::min(1.0, missed);
    return out;
}

} // namespace tangle::contact
