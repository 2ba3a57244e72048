#pragma once
/// @file
/// @brief Automatic contact detection of Durville (2004): proximity zones between centre
/// lines, intermediate geometries, contact elements and their normal directions.

#include <tangle/assembly/elastic_fibres.hpp>
#include <tangle/contact/centreline.hpp>
#include <tangle/contact/detection.hpp>
#include <tangle/contact/element_pieces.hpp>
#include <tangle/core/error.hpp>
#include <tangle/core/parallel.hpp>
#include <tangle/core/types.hpp>
#include <tangle/geometry/periodic_cell.hpp>
#include <tangle/io/checkpoint.hpp>
#include <tangle/search/concepts.hpp>
#include <tangle/search/verlet_list.hpp>

#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <cmath>
#include <istream>
#include <limits>
#include <numbers>
#include <numeric>
#include <ostream>
#include <string>
#include <tuple>
#include <vector>

namespace tangle::contact {

/// Contact detection composed at compile time from a broad phase (any search::BroadPhase) and
/// the narrow-phase steps of the paper:
///  1. broad phase over element boxes (curved elements bounded by their Bezier hulls);
///  2. per pair of fibres (and image), proximity zones by coarse sampling of each centre line
///     and closest points on the other, done from both sides and merged, so that the result
///     does not depend on which fibre is called l;
///  3. the intermediate geometry x_PZ(t) = (x0_l(s_l(t)) + x0_m(s_m(t))) / 2 and contact
///     elements at both ends of the zone and every h (step_fraction times the smallest element
///     length) of intermediate geometry from an anchor: the zone's middle, or with
///     anchor_crossings the closest approach of a crossing; zone ends at the threshold crossing
///     of the distance, so that zones, elements and weights move continuously;
///  4. at each point the plane normal to the intermediate geometry cut with both centre lines
///     (scalar Newton on each abscissa), the particles on the deformed section outlines in the
///     direction of the other section's centre, the normal direction and the gap.
template<search::BroadPhase Broad>
class ContactDetector {
  public:
    ContactDetector() = default;
    explicit ContactDetector(DetectionSettings s) : m_settings(s) {
        require(s.margin >= 0, "DetectionSettings: margin", s.margin, ">= 0");
        require(
            s.samples_per_element >= 1, "DetectionSettings: samples per element",
            s.samples_per_element, ">= 1");
        require(s.step_fraction > 0, "DetectionSettings: step fraction", s.step_fraction, "> 0");
        require(s.skin >= 0, "DetectionSettings: skin (radii)", s.skin, ">= 0");
        require(
            s.crossing_angle_deg >= 0 && s.crossing_angle_deg < 90,
            "DetectionSettings: crossing angle (degrees)", s.crossing_angle_deg, "in [0, 90)");
    }

    const DetectionSettings& settings() const noexcept { return m_settings; }

    template<class Element>
    Detection detect(
        const assembly::ElasticFibres<Element>& fibres,
        const Vector& q,
        const geometry::PeriodicCell& cell);

    /// Where each fibre sits on a longer line: fibre f is the part of line chains[f].first from
    /// arc length chains[f].second on. Pieces of one line closer than the self-exclusion length
    /// along it are never paired, also across a periodic junction (the end of one fibre and the
    /// start of its periodic continuation touch through the image). Empty: each fibre its own
    /// line (the default).
    void set_chains(std::vector<std::pair<int, double>> chains) {
        m_chains = std::move(chains);
        m_chain_order.resize(m_chains.size());
        std::iota(m_chain_order.begin(), m_chain_order.end(), std::size_t{0});
        std::sort(m_chain_order.begin(), m_chain_order.end(), [&](std::size_t a, std::size_t b) {
            return m_chains[a] < m_chains[b];
        });
        m_verlet.invalidate(); // the cached pairs were found with other exclusions
    }

    /// Writes what the next detection remembers of the last one (keep_orientation): its zones
    /// (fibres, image, intervals, grid) and its elements' abscissae and normals, every number
    /// exact, so that a run resumed from a checkpoint detects as the uninterrupted run does.
    void save_history(std::ostream& out) const {
        const auto flags = out.flags();
        io::write_section(out, "detection_history");
        out << std::hexfloat << m_previous.zones.size() << ' ' << m_previous.elements.size()
            << '\n';
        for (const auto& z : m_previous.zones) {
            out << z.fibre_l << ' ' << z.fibre_m << ' ' << z.shift[0] << ' ' << z.shift[1] << ' '
                << z.shift[2] << ' ' << z.a_l << ' ' << z.b_l << ' ' << z.a_m << ' ' << z.b_m << ' '
                << (z.along ? 1 : 0) << ' ' << z.first_element << ' ' << z.n_elements << '\n';
        }
        for (const auto& e : m_previous.elements) {
            out << e.zone << ' ' << e.s_l << ' ' << e.s_m << ' ' << e.normal[0] << ' '
                << e.normal[1] << ' ' << e.normal[2] << '\n';
        }
        out.flags(flags);
    }

    /// What the next detection remembers of the last one (keep_orientation).
    const Detection& history() const noexcept { return m_previous; }

    /// Replaces that memory (a copy of history() taken at a committed state, when an attempt
    /// from that state failed and is retried).
    void set_history(Detection d) {
        m_previous = std::move(d);
        m_previous_index.clear();
        for (std::size_t z = 0; z < m_previous.zones.size(); ++z) {
            const auto& pz = m_previous.zones[z];
            m_previous_index.push_back({pz.fibre_l, pz.fibre_m, pz.shift, z});
        }
        std::sort(m_previous_index.begin(), m_previous_index.end());
    }

    /// Restores what save_history() wrote.
    void load_history(std::istream& in) {
        io::read_section(in, "detection_history", "ContactDetector::load_history");
        std::size_t nz = 0;
        std::size_t ne = 0;
        in >> nz >> ne;
        Detection d;
        d.zones.resize(nz);
        for (auto& z : d.zones) {
            int along = 0;
            in >> z.fibre_l >> z.fibre_m >> z.shift[0] >> z.shift[1] >> z.shift[2];
            for (double* v : {&z.a_l, &z.b_l, &z.a_m, &z.b_m}) {
                *v = io::read_double(in);
            }
            in >> along >> z.first_element >> z.n_elements;
            z.along = along != 0;
            require(
                static_cast<bool>(in) && z.first_element >= 0 && z.n_elements >= 0
                    && static_cast<std::size_t>(z.first_element)
                               + static_cast<std::size_t>(z.n_elements)
                           <= ne,
                "ContactDetector::load_history: zone elements", z.first_element,
                "a range of the saved elements");
        }
        d.elements.resize(ne);
        for (auto& e : d.elements) {
            in >> e.zone;
            e.s_l = io::read_double(in);
            e.s_m = io::read_double(in);
            for (int k = 0; k < 3; ++k) {
                e.normal[k] = io::read_double(in);
            }
        }
        require(
            static_cast<bool>(in), "ContactDetector::load_history: data", "truncated", "complete");
        set_history(std::move(d));
    }

    /// Whether the start (end = false) or the end of fibre f was a periodic junction at the last
    /// detection: the line goes on through the opposite face (see find_junctions).
    bool periodic_junction(std::size_t f, bool end) const noexcept {
        return f < m_junction.size() && m_junction[f][end ? 1 : 0];
    }

    /// Number of broad-phase rebuilds so far (the Verlet skin saves the others).
    std::size_t broad_phase_rebuilds() const noexcept { return m_verlet.rebuilds(); }

  private:
    /// Marks the fibre ends that are periodic junctions: the end of a fibre that coincides,
    /// through a periodic translation of the cell, with the start of the next fibre of its chain
    /// (set_chains). There the line goes on through the opposite face, and a zone cut at the end
    /// is continued by the zone of the continuation: it is no tip (see build_elements). Ends on a
    /// face that is not periodic (the compressed faces) stay tips.
    template<class Element>
    void find_junctions(
        const assembly::ElasticFibres<Element>& fibres,
        const Vector& q,
        const geometry::PeriodicCell& cell);

    struct GroupEntry {
        std::size_t fl, fm;
        geometry::Shift shift;
        int el, em;
    };

    /// Closed abscissa intervals covered by a set of elements, merged when contiguous.
    template<class Element>
    static std::vector<std::pair<double, double>>
    element_ranges(const CentrelineView<Element>& v, std::vector<int> elems) {
        std::sort(elems.begin(), elems.end());
        elems.erase(std::unique(elems.begin(), elems.end()), elems.end());
        std::vector<std::pair<double, double>> r;
        for (const int e : elems) {
            const double a = v.element_start(e);
            const double b = a + v.element_length(e);
            if (!r.empty() && std::abs(r.back().second - a) <= 1e-12 * (1 + b)) {
                r.back().second = b;
            } else {
                r.emplace_back(a, b);
            }
        }
        return r;
    }

    struct Interval2 {
        double a_l, b_l, a_m, b_m;
    };

    /// Zones found by sampling `from` on its candidate ranges and projecting on `to`. A zone
    /// ends where the distance to `to` crosses the threshold, found between the two samples that
    /// bracket it (Illinois regula falsi, to round-off): the zone's ends, and with them its
    /// contact elements, then move continuously with the configuration, where ends at the
    /// samples would jump by a sample spacing each time a sample crosses the threshold (and the
    /// contact loop could cycle between two contact sets).
    template<class Element>
    void sample_zones(
        const CentrelineView<Element>& from,
        const std::vector<std::pair<double, double>>& from_ranges,
        const CentrelineView<Element>& to,
        const std::vector<std::pair<double, double>>& to_ranges,
        double threshold,
        double self_exclusion,
        std::vector<Interval2>& zones) const;

    template<class Element>
    void process_group(
        const assembly::ElasticFibres<Element>& fibres,
        const Vector& q,
        const geometry::PeriodicCell& cell,
        std::size_t g0,
        std::size_t g1,
        Detection& out) const;

    /// Where a zone stops because one fibre ends (not because the fibres part), the other
    /// fibre's interval is cut at the projection of that end, so that the two intervals match
    /// and the intermediate geometry pairs facing sections (a helix round a straight fibre, the
    /// overlap of two parallel fibres). Symmetric in l and m.
    template<class Element>
    static void trim_at_fibre_ends(
        const CentrelineView<Element>& vl, const CentrelineView<Element>& vm, ProximityZone& z) {
        const double tol_l = 1e-12 * (1 + vl.length());
        const double tol_m = 1e-12 * (1 + vm.length());
        // Ends of m's interval at m's fibre ends trim l's interval, and vice versa. An end of m
        // at a_m faces l's a_l side unless the zone is reversed.
        // The projection is searched on the interval (closest_abscissa stays in it): when the
        // end projects beyond it on the
        // kept side, the whole interval faces the other fibre and nothing is cut; beyond it on
        // the cut side, nothing faces it and the interval shrinks to a point, continuously (an
        // interval cut only where the projection falls inside it went from full to nothing as
        // the projection left it at the cut end, and loop A cycled between the two).
        auto trim = [](const auto& self, const auto& other, double other_end, bool at_low_side,
                       double& lo, double& hi) {
            (at_low_side ? lo : hi) = self.closest_abscissa(other.position(other_end), lo, hi);
        };
        const double a_l = z.a_l;
        const double b_l = z.b_l;
        if (z.a_m <= tol_m) {
            trim(vl, vm, z.a_m, !z.reversed, z.a_l, z.b_l);
        }
        if (z.b_m >= vm.length() - tol_m) {
            trim(vl, vm, z.b_m, z.reversed, z.a_l, z.b_l);
        }
        if (a_l <= tol_l) {
            trim(vm, vl, a_l, !z.reversed, z.a_m, z.b_m);
        }
        if (b_l >= vl.length() - tol_l) {
            trim(vm, vl, b_l, z.reversed, z.a_m, z.b_m);
        }
    }

    /// Abscissa where the centre line crosses the plane through c normal to n, by Newton from
    /// s0 (clamped to the fibre; kept when the line is parallel to the plane).
    template<class Element>
    static double cut_plane(
        const CentrelineView<Element>& v, const Vec3<double>& c, const Vec3<double>& n, double s0) {
        double s = s0;
        for (int it = 0; it < 25; ++it) {
            const SectionState st = v.at(s);
            const double f = (st.x0 - c).dot(n);
            const double fp = st.dx0.dot(n);
            if (!(std::abs(fp) > 1e-12 * st.dx0.norm())) {
                break;
            }
            const double next = std::clamp(s - f / fp, 0.0, v.length());
            if (std::abs(next - s) <= 1e-14 * (1 + v.length())) {
                s = next;
                break;
            }
            s = next;
        }
        return s;
    }

    /// Normal of the nearest element of the previous detection on the same fibres and image
    /// (material abscissae within four contact steps), or nullptr.
    const Vec3<double>*
    previous_normal(const ProximityZone& z, double s_l, double s_m, double step) const {
        if (!m_settings.keep_orientation || m_previous.elements.empty()) {
            return nullptr;
        }
        const ZoneKey lo{z.fibre_l, z.fibre_m, z.shift, 0};
        const ZoneKey hi{z.fibre_l, z.fibre_m, z.shift, std::numeric_limits<std::size_t>::max()};
        double best = std::numeric_limits<double>::infinity();
        const ContactElement* match = nullptr;
        for (auto it = std::lower_bound(m_previous_index.begin(), m_previous_index.end(), lo);
             it != m_previous_index.end() && !(hi < *it); ++it) {
            const auto& zp = m_previous.zones[std::get<3>(*it)];
            for (int i = zp.first_element; i < zp.first_element + zp.n_elements; ++i) {
                const auto& p = m_previous.elements[static_cast<std::size_t>(i)];
                const double dist = std::abs(p.s_l - s_l) + std::abs(p.s_m - s_m);
                if (dist < best) {
                    best = dist;
                    match = &p;
                }
            }
        }
        return (match != nullptr && best <= 4 * step + 1e-300) ? &match->normal : nullptr;
    }

    /// Zone parameter t of the closest approach of the two centre lines (coarse samples, golden
    /// section, then the root of the distance's derivative, so that it is reproducible to
    /// round-off), and the sine of the fibres' angle there. @p samples receives the squared
    /// distances at the 4k + 1 coarse samples (for other_minima()).
    template<class Element>
    std::pair<double, double> crossing_anchor(
        const CentrelineView<Element>& vl,
        const CentrelineView<Element>& vm,
        const ProximityZone& pz,
        int k,
        std::vector<double>& samples) const;

    /// Zone parameters of the local minima of the centre-line distance in a crossing zone
    /// other than the closest approach @p t_star: interior minima of the coarse samples @p g
    /// of crossing_anchor() more than two samples from t_star and from one another (the grid
    /// point nearest each becomes a `secondary` element, which a moving contact point takes
    /// to its own root).
    static std::vector<double> other_minima(const std::vector<double>& g, double t_star) {
        const int coarse = static_cast<int>(g.size()) - 1;
        std::vector<double> out;
        double last = t_star;
        for (int i = 1; i < coarse; ++i) {
            const auto u = static_cast<std::size_t>(i);
            const double t = static_cast<double>(i) / coarse;
            if (g[u] < g[u - 1] && g[u] < g[u + 1] && std::abs(t - t_star) > 2.0 / coarse
                && std::abs(t - last) > 2.0 / coarse) {
                out.push_back(t);
                last = t;
            }
        }
        return out;
    }

    /// The zone of the previous detection on the same fibres and image whose intervals overlap
    /// those of @p z on both fibres (the largest overlap), or nullptr.
    const ProximityZone* previous_zone(const ProximityZone& z) const {
        if (!m_settings.keep_orientation || m_previous.zones.empty()) {
            return nullptr;
        }
        const ZoneKey lo{z.fibre_l, z.fibre_m, z.shift, 0};
        const ZoneKey hi{z.fibre_l, z.fibre_m, z.shift, std::numeric_limits<std::size_t>::max()};
        const ProximityZone* match = nullptr;
        double best = 0;
        for (auto it = std::lower_bound(m_previous_index.begin(), m_previous_index.end(), lo);
             it != m_previous_index.end() && !(hi < *it); ++it) {
            const auto& p = m_previous.zones[std::get<3>(*it)];
            const double ol = std::min(p.b_l, z.b_l) - std::max(p.a_l, z.a_l);
            const double om = std::min(p.b_m, z.b_m) - std::max(p.a_m, z.a_m);
            if (ol >= 0 && om >= 0 && (match == nullptr || ol + om > best)) {
                match = &p;
                best = ol + om;
            }
        }
        return match;
    }

    /// The contact elements of a zone, in the zone parameter t: both ends and inner points one
    /// step h of intermediate geometry apart (or on the lattice of fibre l), with the grid
    /// points of a crossing's closest approaches.
    struct ElementGrid {
        std::vector<double> ts;     ///< 0, the inner points, 1
        int anchor = -1;            ///< the grid point of a crossing's closest approach
        std::vector<int> secondary; ///< those of its other local closest approaches

        double at(int i) const {
            const int k = static_cast<int>(ts.size()) - 1;
            return ts[static_cast<std::size_t>(std::clamp(i, 0, k))];
        }
    };

    /// The grid of zone pz (its length and whether it is a contact along a length are set on
    /// it).
    template<class Element>
    ElementGrid element_grid(
        const CentrelineView<Element>& vl,
        const CentrelineView<Element>& vm,
        ProximityZone& pz,
        double h) const;

    /// Contact element i of the grid: the plane cut of the intermediate geometry at g.at(i),
    /// its weight, the normal and the particles.
    template<class Element>
    ContactElement make_element(
        const CentrelineView<Element>& vl,
        const CentrelineView<Element>& vm,
        const ProximityZone& pz,
        const ElementGrid& g,
        int i,
        double h,
        int zone_index) const;

    template<class Element>
    void build_elements(
        const CentrelineView<Element>& vl,
        const CentrelineView<Element>& vm,
        ProximityZone& pz,
        double h,
        int zone_index,
        Detection& out) const;

    DetectionSettings m_settings;
    search::VerletList<Broad> m_verlet;
    using ZoneKey = std::tuple<std::size_t, std::size_t, geometry::Shift, std::size_t>;
    Detection m_previous;
    std::vector<ZoneKey> m_previous_index;
    std::vector<search::Piece> m_pieces;
    std::vector<std::pair<std::size_t, int>> m_piece_element;
    std::vector<GroupEntry> m_groups;
    std::vector<std::size_t> m_group_start;   ///< first entry of each group in m_groups
    std::vector<Detection> m_group_detection; ///< per group: its zones and elements
    std::vector<std::pair<int, double>> m_chains;
    std::vector<std::size_t> m_chain_order;      ///< fibres sorted by (chain, offset)
    std::vector<std::array<bool, 2>> m_junction; ///< per fibre: start, end a periodic junction
};

} // namespace tangle::contact

// The definitions of the larger member functions.
#include <tangle/contact/detail/contact_detector_elements.hpp>
#include <tangle/contact/detail/contact_detector_zones.hpp>
