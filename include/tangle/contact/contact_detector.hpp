#pragma once
/// @file
/// @brief Automatic contact detection of Durville (2004): proximity zones between centre
/// lines, intermediate geometries, contact elements and their normal directions.

#include <tangle/assembly/elastic_fibres.hpp>
#include <tangle/contact/centreline.hpp>
#include <tangle/contact/element_pieces.hpp>
#include <tangle/core/error.hpp>
#include <tangle/core/parallel.hpp>
#include <tangle/core/serialize.hpp>
#include <tangle/core/types.hpp>
#include <tangle/geometry/periodic_cell.hpp>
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

/// Settings of the detection (lengths relative to the fibres' radii and element lengths).
struct DetectionSettings {
    /// Two centre lines are "close" when their distance is below (r_l + r_m)(1 + margin);
    /// the element boxes of the broad phase are inflated by margin r too.
    double margin = 0.5;
    /// Coarse samples per element for the proximity zones (the paper's coarse step).
    int samples_per_element = 2;
    /// Contact element spacing along the intermediate geometry, as a fraction of the smallest
    /// element length of the two fibres (the paper: one half for quadratic elements).
    double step_fraction = 0.5;
    /// Below this angle between the two tangents the normal is the direction between the
    /// section centres, above it the normalised cross product of the tangents (degrees).
    double crossing_angle_deg = 3.0;
    /// Parts of one fibre closer than this arc length (in radii) are never paired.
    double self_exclusion_radii = 10.0;
    /// Verlet skin of the broad phase (in radii): the candidate pairs are reused while no
    /// element box has moved by more than half of it (0: a new search at every detection).
    double skin = 0.5;
    /// Orient each new normal like the nearest normal of the previous detection on the same
    /// fibre pair (within two contact steps of material abscissa), so that no normal flips
    /// between iterations, even when the rule switches or the centres pass each other.
    bool keep_orientation = true;
    /// Anchor the contact-element grid of a crossing zone at the closest approach of the centre
    /// lines (one element on it, the others every step from it) instead of the zone's middle,
    /// and that of a zone of nearly parallel fibres (or longer than 8 steps) at the multiple of
    /// the step (in the
    /// abscissa of fibre l) nearest its middle, so that its inner points stay put when its ends
    /// move.
    /// A crossing is narrower than the step: anchored at the middle, the element nearest the
    /// penetration peak may sit up to half a step from it (the middle of an asymmetric zone is
    /// not the crossing), and the peak is under-sampled. Off by default (the validation cases
    /// of tests/contact are symmetric crossings, where both agree); the compression driver uses
    /// it.
    bool anchor_crossings = false;
};

/// A proximity zone PZ = ([a_l, b_l] on fibre l, [a_m, b_m] on fibre m), fibre m seen through
/// the periodic image `shift`. When `reversed`, abscissae on m run from b_m to a_m as those on l
/// run from a_l to b_l (antiparallel fibres), so that the intermediate geometry pairs matching
/// points.
struct ProximityZone {
    std::size_t fibre_l = 0;
    std::size_t fibre_m = 0;
    geometry::Shift shift{0, 0, 0};
    double a_l = 0, b_l = 0, a_m = 0, b_m = 0;
    bool reversed = false;
    /// The zone reaches the end of a fibre that is a tip (not a periodic junction): its
    /// elements then stand for at least two contact steps (see ContactDetector).
    bool at_tip = false;
    double length = 0; ///< length of the intermediate geometry
    /// The element grid is on the lattice of fibre l (a contact along a length: nearly parallel
    /// fibres, or a zone longer than 8 steps), not anchored at a crossing's closest approach.
    bool along = false;
    int first_element = 0;
    int n_elements = 0;

    /// Abscissa on m matched with relative coordinate t in [0, 1].
    double s_m(double t) const noexcept {
        return reversed ? b_m + t * (a_m - b_m) : a_m + t * (b_m - a_m);
    }
    double s_l(double t) const noexcept { return a_l + t * (b_l - a_l); }
};

/// Which rule gave a contact element its normal.
enum class NormalRule : unsigned char { crossing, centres };

/// Section coordinates of the outline point of a section in direction d (|xi| = r): the
/// ray x0 + lambda d meets the deformed outline {x0 + G xi, |xi| = r} where G xi // d.
inline Eigen::Vector2d
outline_point(const SectionState& st, double r, const Vec3<double>& d, const Vec3<double>& normal) {
    Eigen::Matrix<double, 3, 2> gm;
    gm.col(0) = st.g1;
    gm.col(1) = st.g2;
    const double area = st.g1.cross(st.g2).norm();
    if (!(area > 1e-8 * st.g1.norm() * st.g2.norm())) {
        throw InvalidArgument(tangle::detail::concat(
            "contact detection: section vectors |g1| = ", st.g1.norm(), ", |g2| = ", st.g2.norm(),
            ", |g1 x g2| = ", area, ": expected a non-degenerate section (independent g1, g2)"));
    }
    const Eigen::Matrix2d gtg = gm.transpose() * gm;
    Eigen::Vector2d w = gtg.ldlt().solve(gm.transpose() * d);
    // The centre direction lies along the fibre (sections cut at a fibre end, or centres
    // on top of each other): fall back on the side given by the normal.
    if (!(w.norm() * std::sqrt(gtg.trace()) > 1e-6 * d.norm())) {
        w = gtg.ldlt().solve(gm.transpose() * (d.dot(normal) > 0 ? normal : Vec3<double>(-normal)));
    }
    return r * w / w.norm();
}

/// Normal direction of a contact element, from m to l (Durville 2004, section "normal
/// direction"): near crossings the normalised cross product of the two fibre directions t_l,
/// t_m, which keeps the fictitious plane between the particles well oriented, else the
/// direction between the section centres. tangle passes the section directors g1 x g2 as the
/// fibre directions: they are interpolated from nodal values, hence continuous along the fibre,
/// where the centre-line tangent of C0 elements jumps at every node (a contact point sitting on a
/// node would then see its normal flip between two tilts from one detection to the next). They
/// differ from the tangent by the shear angle only. The rule switches at the angle whose sine is @p
/// sin_switch (blended up to 2 sin_switch); the sign is that of the centre direction x0_l - x0_m,
/// or, when @p keep is given, that of *keep (so a normal never flips between iterations). The
/// crossing rule also needs the centre direction near the cross product; both switches are smooth
/// blends (see below).
inline std::pair<Vec3<double>, NormalRule> normal_direction(
    const Vec3<double>& x0_l,
    const Vec3<double>& t_l,
    const Vec3<double>& x0_m,
    const Vec3<double>& t_m,
    double sin_switch,
    const Vec3<double>* keep = nullptr) {
    const Vec3<double> d = x0_l - x0_m;
    const Vec3<double> cross = t_l.normalized().cross(t_m.normalized());
    // The crossing rule only where the centres face each other across the crossing (the centre
    // direction near the cross product): near fibre ends the closest sections need not (two
    // tips, an end beside another fibre), and a gap measured along the cross product would
    // report a penetration between sections that are far apart. Both switches are blended
    // (smoothstep weights from the sine of the fibres' angle, sin_switch to 2 sin_switch, and
    // from the cosine between the centre direction and the cross product, cos 75 to cos 45
    // degrees), so that the normal is a continuous function of the configuration: a hard switch
    // turned normals by up to 70 degrees between two passes of loop B, where the two rules
    // disagree, and the contact loop could not settle.
    const double dn = d.norm();
    const double c = cross.norm();
    auto smooth = [](double x) {
        x = std::clamp(x, 0.0, 1.0);
        return x * x * (3 - 2 * x);
    };
    double w = 0;
    if (c > 0 && dn > 0) {
        constexpr double cos75 = 0.25881904510252074;
        constexpr double cos45 = 0.7071067811865476;
        const double facing = std::abs(d.dot(cross)) / (dn * c);
        const double by_angle = sin_switch > 0 ? smooth((c - sin_switch) / sin_switch) : 1.0;
        w = by_angle * smooth((facing - cos75) / (cos45 - cos75));
    } else if (c > 0) {
        w = 1; // centres on top of each other: only the crossing says anything
    }
    Vec3<double> n;
    NormalRule rule;
    if (w > 0) {
        Vec3<double> nc = cross / c;
        if (nc.dot(d) < 0) {
            nc = -nc;
        }
        n = dn > 0 ? Vec3<double>(w * nc + (1 - w) * d / dn) : nc;
        n.normalize();
        rule = w >= 0.5 ? NormalRule::crossing : NormalRule::centres;
    } else {
        n = d.normalized();
        rule = NormalRule::centres;
    }
    if (keep != nullptr && n.dot(*keep) < 0) {
        n = -n;
    }
    return {n, rule};
}

/// A pair of material particles predicted to touch: on the outline of the section of fibre l
/// at abscissa s_l (section coordinates xi_l, |xi_l| = r_l) and of fibre m at s_m (through the
/// zone's image shift). Sign convention, used everywhere in tangle: the normal points from m to
/// l, gap = (x_l - x_m) . N >= 0 when apart, penetration = max(0, -gap).
struct ContactElement {
    int zone = 0;
    double t = 0; ///< relative abscissa on the intermediate geometry
    double s_l = 0, s_m = 0;
    int element_l = 0, element_m = 0;
    double zeta_l = 0, zeta_m = 0;
    Eigen::Vector2d xi_l = Eigen::Vector2d::Zero();
    Eigen::Vector2d xi_m = Eigen::Vector2d::Zero();
    Vec3<double> x_l = Vec3<double>::Zero(), x_m = Vec3<double>::Zero();
    Vec3<double> normal = Vec3<double>::Zero();
    NormalRule rule = NormalRule::centres;
    double gap = 0;
    double penetration = 0;
    double weight = 0; ///< length of intermediate geometry this element stands for
    double step = 0;   ///< the zone's contact step h (the spacing of its inner elements)
    /// The element of a crossing zone at the closest approach of the centre lines
    /// (anchor_crossings, a zone that is not `along`); false everywhere else.
    bool anchor = false;
    /// The element of a crossing zone nearest another local closest approach of the centre
    /// lines than the anchor's (two curved fibres that touch twice in one zone); false
    /// everywhere else.
    bool secondary = false;
};

/// Result of one detection: zones and their contact elements (zone.first_element ..).
struct Detection {
    std::vector<ProximityZone> zones;
    std::vector<ContactElement> elements;
    std::size_t candidate_pairs = 0;

    std::size_t active() const noexcept {
        return static_cast<std::size_t>(std::count_if(
            elements.begin(), elements.end(), [](const auto& e) { return e.penetration > 0; }));
    }
};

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
        const geometry::PeriodicCell& cell) {
        require(
            q.size() == fibres.dofs(), "ContactDetector: configuration size", q.size(),
            "9 x nodes");
        Detection out;
        double rmax = 0;
        for (std::size_t f = 0; f < fibres.fibres(); ++f) {
            rmax = std::max(rmax, fibres.fibre(f).radius());
        }
        make_element_pieces(fibres, q, m_settings.margin * rmax, m_pieces);
        // Element index of each piece.
        m_piece_element.clear();
        for (std::size_t f = 0; f < fibres.fibres(); ++f) {
            for (int e = 0; e < fibres.fibre(f).elements(); ++e) {
                m_piece_element.emplace_back(f, e);
            }
        }
        if (!m_chains.empty()) {
            require(
                m_chains.size() == fibres.fibres(), "ContactDetector: chains", m_chains.size(),
                "one per fibre");
            for (std::size_t i = 0; i < m_pieces.size(); ++i) {
                const auto& [chain, offset] = m_chains[m_piece_element[i].first];
                m_pieces[i].chain = chain;
                m_pieces[i].s0 += offset;
                m_pieces[i].s1 += offset;
            }
        }
        find_junctions(fibres, q, cell);
        search::SearchSettings ss;
        ss.exclusion_length = m_settings.self_exclusion_radii * rmax;
        if (m_verlet.margin() != m_settings.skin * rmax) {
            m_verlet = search::VerletList<Broad>(m_settings.skin * rmax);
        }
        m_verlet.update(m_pieces, cell, ss);
        const auto& pairs = m_verlet.pairs();
        out.candidate_pairs = pairs.size();
        // Group candidate element pairs by (fibre l <= fibre m, image).
        m_groups.clear();
        for (const auto& p : pairs) {
            auto [fa, ea] = m_piece_element[static_cast<std::size_t>(p.a)];
            auto [fb, eb] = m_piece_element[static_cast<std::size_t>(p.b)];
            geometry::Shift s = p.shift;
            if (fa > fb) {
                std::swap(fa, fb);
                std::swap(ea, eb);
                s = {-s[0], -s[1], -s[2]};
            }
            m_groups.push_back({fa, fb, s, ea, eb});
        }
        std::sort(m_groups.begin(), m_groups.end(), [](const GroupEntry& x, const GroupEntry& y) {
            return std::tie(x.fl, x.fm, x.shift, x.el, x.em)
                   < std::tie(y.fl, y.fm, y.shift, y.el, y.em);
        });
        // The pairs of fibres (and image) are independent: each is processed on the threads
        // into its own detection, and the zones and elements are gathered in the groups' order
        // afterwards (the same detection for any number of threads).
        m_group_start.clear();
        for (std::size_t g = 0; g < m_groups.size(); ++g) {
            if (g == 0 || m_groups[g].fl != m_groups[g - 1].fl
                || m_groups[g].fm != m_groups[g - 1].fm
                || m_groups[g].shift != m_groups[g - 1].shift) {
                m_group_start.push_back(g);
            }
        }
        m_group_start.push_back(m_groups.size());
        const auto groups = static_cast<Index>(m_group_start.size()) - 1;
        m_group_detection.resize(static_cast<std::size_t>(groups));
        parallel::for_each(
            groups,
            [&](Index k) {
                const auto uk = static_cast<std::size_t>(k);
                Detection& d = m_group_detection[uk];
                d.zones.clear();
                d.elements.clear();
                process_group(fibres, q, cell, m_group_start[uk], m_group_start[uk + 1], d);
            },
            8);
        for (const Detection& d : m_group_detection) {
            const auto zone_offset = static_cast<int>(out.zones.size());
            const auto element_offset = static_cast<int>(out.elements.size());
            for (ProximityZone z : d.zones) {
                z.first_element += element_offset;
                out.zones.push_back(z);
            }
            for (ContactElement e : d.elements) {
                e.zone += zone_offset;
                out.elements.push_back(e);
            }
        }
        if (m_settings.keep_orientation) {
            m_previous = out;
            m_previous_index.clear();
            for (std::size_t z = 0; z < m_previous.zones.size(); ++z) {
                const auto& pz = m_previous.zones[z];
                m_previous_index.push_back({pz.fibre_l, pz.fibre_m, pz.shift, z});
            }
            std::sort(m_previous_index.begin(), m_previous_index.end());
        }
        return out;
    }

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
        out << std::hexfloat << "detection_history " << m_previous.zones.size() << ' '
            << m_previous.elements.size() << '\n';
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
        std::string tag;
        std::size_t nz = 0;
        std::size_t ne = 0;
        in >> tag >> nz >> ne;
        require(
            static_cast<bool>(in) && tag == "detection_history",
            "ContactDetector::load_history: section", tag,
            "a detection_history section written by save_history()");
        Detection d;
        d.zones.resize(nz);
        for (auto& z : d.zones) {
            int along = 0;
            in >> z.fibre_l >> z.fibre_m >> z.shift[0] >> z.shift[1] >> z.shift[2];
            for (double* v : {&z.a_l, &z.b_l, &z.a_m, &z.b_m}) {
                *v = read_double(in);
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
            e.s_l = read_double(in);
            e.s_m = read_double(in);
            for (int k = 0; k < 3; ++k) {
                e.normal[k] = read_double(in);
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
        const geometry::PeriodicCell& cell) {
        m_junction.assign(fibres.fibres(), {false, false});
        if (m_chains.empty() || !cell.any_periodic()) {
            return;
        }
        // Fibres by (chain, offset) (set_chains): the successor of f starts where f ends along
        // its line.
        for (std::size_t k = 0; k + 1 < m_chain_order.size(); ++k) {
            const std::size_t f = m_chain_order[k];
            const std::size_t g = m_chain_order[k + 1];
            if (m_chains[f].first != m_chains[g].first) {
                continue;
            }
            const CentrelineView<Element> vf(fibres, f, q);
            const CentrelineView<Element> vg(fibres, g, q);
            const double end = m_chains[f].second + vf.length();
            if (std::abs(end - m_chains[g].second) > 1e-9 * (1 + std::abs(end))) {
                continue;
            }
            const Vec3<double> direct = vf.position(vf.length()) - vg.position(0.0);
            const double tol = 1e-6 * std::min(vf.radius(), vg.radius());
            // Through a translation only: a joint without one is an ordinary kink of the line.
            if (cell.minimum_image(direct).norm() <= tol && direct.norm() > tol) {
                m_junction[f][1] = true;
                m_junction[g][0] = true;
            }
        }
    }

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
        std::vector<Interval2>& zones) const {
        // Distance from the point of `from` at s to `to`, and the abscissa of its closest point;
        // with a window, on the part of `to` within it of t_near only.
        auto distance = [&](double s, double t_near = 0,
                            double window = std::numeric_limits<double>::infinity()) {
            const Vec3<double> p = from.position(s);
            double best = std::numeric_limits<double>::infinity();
            double best_t = 0;
            for (const auto& [ra_to, rb_to] : to_ranges) {
                // Self-contact: never project a sample onto its own neighbourhood.
                std::array<std::pair<double, double>, 2> parts{
                    std::pair{ra_to, rb_to}, std::pair{1.0, 0.0}};
                if (self_exclusion > 0) {
                    parts = {
                        std::pair{ra_to, std::min(rb_to, s - self_exclusion)},
                        std::pair{std::max(ra_to, s + self_exclusion), rb_to}};
                }
                for (auto [ta, tb] : parts) {
                    ta = std::max(ta, t_near - window);
                    tb = std::min(tb, t_near + window);
                    if (!(ta <= tb)) {
                        continue;
                    }
                    const double t = to.closest_abscissa(p, ta, tb);
                    const double d = (to.position(t) - p).norm();
                    if (d < best) {
                        best = d;
                        best_t = t;
                    }
                }
            }
            return std::pair{best, best_t};
        };
        // Threshold crossing between s_out (distance >= threshold) and s_in (below), on the part
        // of `to` that the zone faces: the bisection points are projected on `to` within
        // `window` of t_in, the closest point of s_in. Projected on the whole of `to`, a point
        // between the two samples could find its closest point on another part of a fibre that
        // comes back (close to `from` only between the two samples), and the zone's interval on
        // `to` then grew over both parts (the paper sample, seed 5 at 88.4 %: 1.4 long on `to`
        // against 0.11 on `from`, its elements pairing sections that do not face each other).
        auto crossing = [&](double s_out, double f_out, double s_in, double f_in, double t_in,
                            double window) {
            double a = s_out;
            double b = s_in;
            double t_b = t_in; // closest abscissa on `to` of the point at b
            double fa = f_out - threshold;
            double fb = f_in - threshold;
            double s = b;
            int side = 0;
            for (int it = 0; it < 60 && std::abs(b - a) > 1e-15 * (1 + std::abs(a)); ++it) {
                s = std::isfinite(fa) && fa != fb ? (a * fb - b * fa) / (fb - fa) : 0.5 * (a + b);
                if (!(std::min(a, b) < s && s < std::max(a, b))) {
                    s = 0.5 * (a + b);
                }
                const auto [d_s, t_s] = distance(s, t_in, window);
                const double fs = d_s - threshold;
                if (fs == 0) {
                    break;
                }
                if (fs > 0) {
                    a = s;
                    fa = fs;
                    if (side == 1) {
                        fb *= 0.5;
                    }
                    side = 1;
                } else {
                    b = s;
                    fb = fs;
                    t_b = t_s;
                    if (side == -1) {
                        fa *= 0.5;
                    }
                    side = -1;
                }
            }
            // The inside end of the final bracket, with its closest point.
            return std::pair{b, t_b};
        };
        for (const auto& [ra, rb] : from_ranges) {
            const int n_el =
                std::max(1, static_cast<int>(std::round((rb - ra) / from.element_length(0))));
            const int n = std::max(2, n_el * m_settings.samples_per_element) + 1;
            const double step = (rb - ra) / (n - 1);
            // Between two samples the closest point moves along `to` by about the sample
            // spacing times the cosine of the angle between the fibres; farther is a jump.
            const double jump = 2 * step + threshold;
            bool open = false;
            Interval2 z{};
            double s_prev = ra;
            double d_prev = 0;
            double t_prev = 0;
            for (int i = 0; i < n; ++i) {
                const double s = i + 1 == n ? rb : ra + step * i;
                const auto [best, best_t] = distance(s);
                const bool close = best < threshold;
                bool jumped = false;
                if (close && open && std::abs(best_t - t_prev) > jump) {
                    // The closest point jumped to another part of `to` (a fibre that comes back
                    // near `from`): the zone ends here and another begins, each on its own part
                    // of `to`. One zone over both paired sections that face neither, and the
                    // contact the two parts make went without elements.
                    zones.push_back(z);
                    open = false;
                    jumped = true;
                }
                if (close && !open) {
                    open = true;
                    z = {s, s, best_t, best_t};
                    if (i > 0 && !jumped) {
                        const auto [se, te] = crossing(s_prev, d_prev, s, best, best_t, jump);
                        z.a_l = se;
                        z.a_m = std::min(z.a_m, te);
                        z.b_m = std::max(z.b_m, te);
                    }
                }
                if (close) {
                    z.b_l = s;
                    z.a_m = std::min(z.a_m, best_t);
                    z.b_m = std::max(z.b_m, best_t);
                }
                if (!close && open) {
                    const auto [se, te] = crossing(s, best, s_prev, d_prev, t_prev, jump);
                    z.b_l = se;
                    z.a_m = std::min(z.a_m, te);
                    z.b_m = std::max(z.b_m, te);
                    zones.push_back(z);
                    open = false;
                }
                s_prev = s;
                d_prev = best;
                t_prev = best_t;
            }
            if (open) {
                zones.push_back(z);
            }
        }
    }

    template<class Element>
    void process_group(
        const assembly::ElasticFibres<Element>& fibres,
        const Vector& q,
        const geometry::PeriodicCell& cell,
        std::size_t g0,
        std::size_t g1,
        Detection& out) const {
        const GroupEntry& g = m_groups[g0];
        const CentrelineView<Element> vl(fibres, g.fl, q);
        const CentrelineView<Element> vm(fibres, g.fm, q, cell.translation(g.shift));
        std::vector<int> el;
        std::vector<int> em;
        for (std::size_t k = g0; k < g1; ++k) {
            el.push_back(m_groups[k].el);
            em.push_back(m_groups[k].em);
        }
        const auto rl = element_ranges(vl, el);
        const auto rm = element_ranges(vm, em);
        const double threshold = (vl.radius() + vm.radius()) * (1 + m_settings.margin);
        std::vector<Interval2> from_l;
        std::vector<Interval2> from_m;
        const bool self = g.fl == g.fm && g.shift == geometry::Shift{0, 0, 0};
        const double rmax = std::max(vl.radius(), vm.radius());
        const double excl = self ? m_settings.self_exclusion_radii * rmax : 0.0;
        sample_zones(vl, rl, vm, rm, threshold, excl, from_l);
        sample_zones(vm, rm, vl, rl, threshold, excl, from_m);
        // Both sides as (l interval, m interval), then merge overlapping ones: the union does not
        // depend on which fibre is l.
        std::vector<Interval2> all = from_l;
        for (const auto& z : from_m) {
            all.push_back({z.a_m, z.b_m, z.a_l, z.b_l});
        }
        std::sort(
            all.begin(), all.end(), [](const auto& x, const auto& y) { return x.a_l < y.a_l; });
        // Merge zones that overlap on both fibres, until no two do (transitive closure).
        std::vector<Interval2> merged = all;
        const double tol = 1e-12 * (1 + vl.length() + vm.length());
        auto overlap = [tol](const Interval2& x, const Interval2& y) {
            return x.a_l <= y.b_l + tol && y.a_l <= x.b_l + tol && x.a_m <= y.b_m + tol
                   && y.a_m <= x.b_m + tol;
        };
        for (bool changed = true; changed;) {
            changed = false;
            for (std::size_t i = 0; i < merged.size() && !changed; ++i) {
                for (std::size_t j = i + 1; j < merged.size(); ++j) {
                    if (overlap(merged[i], merged[j])) {
                        const Interval2 y = merged[j];
                        Interval2& x = merged[i];
                        x = {
                            std::min(x.a_l, y.a_l), std::max(x.b_l, y.b_l), std::min(x.a_m, y.a_m),
                            std::max(x.b_m, y.b_m)};
                        merged.erase(merged.begin() + static_cast<std::ptrdiff_t>(j));
                        changed = true;
                        break;
                    }
                }
            }
        }
        double h_min = std::numeric_limits<double>::infinity();
        for (int e = 0; e < vl.elements(); ++e) {
            h_min = std::min(h_min, vl.element_length(e));
        }
        for (int e = 0; e < vm.elements(); ++e) {
            h_min = std::min(h_min, vm.element_length(e));
        }
        const double h = m_settings.step_fraction * h_min;
        for (const auto& z : merged) {
            ProximityZone pz;
            pz.fibre_l = g.fl;
            pz.fibre_m = g.fm;
            pz.shift = g.shift;
            pz.a_l = z.a_l;
            pz.b_l = z.b_l;
            pz.a_m = z.a_m;
            pz.b_m = z.b_m;
            const Vec3<double> tl = vl.at(0.5 * (z.a_l + z.b_l)).dx0;
            const Vec3<double> tm = vm.at(0.5 * (z.a_m + z.b_m)).dx0;
            pz.reversed = tl.dot(tm) < 0;
            {
                // Before the trim, which moves the intervals off the fibre ends.
                const double tol_l = 1e-12 * (1 + vl.length());
                const double tol_m = 1e-12 * (1 + vm.length());
                auto tip = [&](std::size_t f, int side) { return !m_junction[f][side]; };
                pz.at_tip = (z.a_l <= tol_l && tip(g.fl, 0))
                            || (z.b_l >= vl.length() - tol_l && tip(g.fl, 1))
                            || (z.a_m <= tol_m && tip(g.fm, 0))
                            || (z.b_m >= vm.length() - tol_m && tip(g.fm, 1));
            }
            trim_at_fibre_ends(vl, vm, pz);
            build_elements(vl, vm, pz, h, static_cast<int>(out.zones.size()), out);
            out.zones.push_back(pz);
        }
    }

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
        std::vector<double>& samples) const {
        auto gap2 = [&](double t) {
            return (vl.position(pz.s_l(t)) - vm.position(pz.s_m(t))).squaredNorm();
        };
        double t_star = 0;
        {
            const int coarse = 4 * k;
            samples.resize(static_cast<std::size_t>(coarse) + 1);
            for (int i = 0; i <= coarse; ++i) {
                samples[static_cast<std::size_t>(i)] = gap2(static_cast<double>(i) / coarse);
            }
            double best = samples[0];
            for (int i = 1; i <= coarse; ++i) {
                const double g = samples[static_cast<std::size_t>(i)];
                if (g < best) {
                    best = g;
                    t_star = static_cast<double>(i) / coarse;
                }
            }
            double lo = std::max(0.0, t_star - 1.0 / coarse);
            double hi = std::min(1.0, t_star + 1.0 / coarse);
            constexpr double golden = 0.6180339887498949;
            double x1 = hi - golden * (hi - lo);
            double x2 = lo + golden * (hi - lo);
            double f1 = gap2(x1);
            double f2 = gap2(x2);
            for (int it = 0; it < 40 && hi - lo > 1e-12; ++it) {
                if (f1 < f2) {
                    hi = x2;
                    x2 = x1;
                    f2 = f1;
                    x1 = hi - golden * (hi - lo);
                    f1 = gap2(x1);
                } else {
                    lo = x1;
                    x1 = x2;
                    f1 = f2;
                    x2 = lo + golden * (hi - lo);
                    f2 = gap2(x2);
                }
            }
            double t_fine = 0.5 * (lo + hi);
            // The minimum of a flat function is found to sqrt(eps) only: finish on the root of
            // its derivative (Illinois regula falsi), so that t_star is reproducible to round-off
            // and the contact set settles to the loop's tolerance.
            const double dsm = pz.reversed ? (pz.a_m - pz.b_m) : (pz.b_m - pz.a_m);
            auto slope = [&](double t) {
                const SectionState a = vl.at(pz.s_l(t));
                const SectionState b = vm.at(pz.s_m(t));
                return (a.x0 - b.x0).dot(a.dx0 * (pz.b_l - pz.a_l) - b.dx0 * dsm);
            };
            double a = std::max(0.0, t_fine - 2.0 / coarse);
            double b = std::min(1.0, t_fine + 2.0 / coarse);
            double fa = slope(a);
            double fb = slope(b);
            if (fa < 0 && fb > 0) {
                int side = 0;
                for (int it = 0; it < 60 && b - a > 1e-15; ++it) {
                    const double t = (a * fb - b * fa) / (fb - fa);
                    const double ft = slope(t);
                    if (ft == 0) {
                        a = b = t;
                        break;
                    }
                    if (ft < 0) {
                        a = t;
                        fa = ft;
                        if (side == -1) {
                            fb *= 0.5;
                        }
                        side = -1;
                    } else {
                        b = t;
                        fb = ft;
                        if (side == 1) {
                            fa *= 0.5;
                        }
                        side = 1;
                    }
                }
                t_fine = 0.5 * (a + b);
            }
            if (gap2(t_fine) <= best * (1 + 1e-12)) {
                t_star = t_fine;
            }
        }
        const Vec3<double> tl = vl.at(pz.s_l(t_star)).dx0.normalized();
        const Vec3<double> tm = vm.at(pz.s_m(t_star)).dx0.normalized();
        return {t_star, tl.cross(tm).norm()};
    }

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

    template<class Element>
    void build_elements(
        const CentrelineView<Element>& vl,
        const CentrelineView<Element>& vm,
        ProximityZone& pz,
        double h,
        int zone_index,
        Detection& out) const {
        auto centre = [&](double t) -> Vec3<double> {
            return 0.5 * (vl.position(pz.s_l(t)) + vm.position(pz.s_m(t)));
        };
        // Length of the intermediate geometry.
        constexpr int sub = 16;
        double len = 0;
        Vec3<double> last = centre(0);
        for (int i = 1; i <= sub; ++i) {
            const Vec3<double> x = centre(static_cast<double>(i) / sub);
            len += (x - last).norm();
            last = x;
        }
        pz.length = len;
        const double sin_switch = std::sin(m_settings.crossing_angle_deg * std::numbers::pi / 180);
        // The grid of contact elements: both ends of the zone, and inner points one step h of
        // intermediate geometry apart (dt = h / len in the zone parameter), anchored at t_star.
        // With anchor_crossings t_star is the closest approach of the two centre lines in a
        // crossing zone, so that one element sits on the narrow contact of a crossing; otherwise
        // (and in zones of nearly parallel fibres) the zone's middle. The step does not depend
        // on the zone's length: when the zone grows, points appear at its ends, where the
        // fibres are a margin apart and carry no force, and the inner points move with the
        // anchor. The forces of a zone therefore vary continuously with the configuration
        // (with a step of len / k, a change of k moved and reweighted every point at once).
        const double dt = len > h ? h / len : 1.0;
        const int coarse = std::max(2, static_cast<int>(1 / dt));
        double t_star = 0.5;
        bool on_lattice = false;
        std::vector<double> samples; // the coarse squared distances of crossing_anchor()
        if (m_settings.anchor_crossings) {
            // A crossing is narrow: a few steps. A zone longer than 8 steps is a contact along
            // a length (nearly parallel fibres, or crossing at a shallow angle), where the
            // distance is flat and its minimum jumps between detections; so is a zone of fibres
            // at less than crossing_angle_deg (only a crossing has a narrow contact to follow).
            // The two grids differ everywhere, so the choice has hysteresis: a zone that
            // continues one of the previous detection keeps its grid until its length or angle
            // is an eighth (a fifth for the angle) past the threshold. A sharp switch made loop
            // A cycle for ever between the two grids of a zone whose intermediate geometry
            // measured 7.99 and 8.01 steps in turn (paper sample, seed 3, 78 %: residual
            // 1.0e-6 / 1.9e-6 with the new elements), and between a crossing grid and a
            // lattice at a fibre tip near the angle threshold (seed 4, 65 %).
            const ProximityZone* before = previous_zone(pz);
            double long_zone = 8;
            double shallow = 1;
            if (before != nullptr) {
                long_zone = before->along ? 7 : 9;
                shallow = before->along ? 1.2 : 0.8;
            }
            bool along = len > long_zone * h;
            if (!along) {
                const auto [t, sin_angle] = crossing_anchor(vl, vm, pz, coarse, samples);
                along = !(sin_angle > shallow * sin_switch);
                t_star = t;
            }
            pz.along = along;
            if (along) {
                // Nearly parallel fibres: every inner point on the lattice of multiples of h in
                // the abscissa of fibre l, fixed material points of l whatever the zone's ends
                // do (the distance threshold along a flat distance moves them). Centred on the
                // zone's middle, all the points moved by half the ends' motion, and at 63 % of
                // the paper sample (seed 3) loop A cycled for ever between two grids of a
                // parallel contact half a step apart (its residual alternating 1.2e-6 /
                // 5.6e-7). Anchored at the lattice point nearest the middle but spaced by h of
                // intermediate geometry, the points away from the anchor still moved with the
                // zone's length and jumped when the anchor did: at 77 % (seed 3 again) two
                // crossings at the ends of a 16-step parallel zone alternated between grids
                // 0.6 step apart (residual 3.2e-6 / 2.5e-6 with the new elements).
                const double span = pz.b_l - pz.a_l;
                on_lattice = span > h;
                t_star = 0.5;
            }
        }
        std::vector<double> ts{0.0};
        if (on_lattice) {
            const double span = pz.b_l - pz.a_l;
            for (double j = std::floor(pz.a_l / h) + 1;; ++j) {
                const double t = (j * h - pz.a_l) / span;
                if (!(t < 1)) {
                    break;
                }
                if (t > 0) {
                    ts.push_back(t);
                }
            }
            ts.push_back(1.0);
        } else {
            const int below = static_cast<int>(std::ceil(t_star / dt)) - 1;
            for (int j = below; j >= 1; --j) {
                ts.push_back(t_star - j * dt);
            }
            if (t_star > 0 && t_star < 1) {
                ts.push_back(t_star);
            }
            for (int j = 1; t_star + j * dt < 1; ++j) {
                ts.push_back(t_star + j * dt);
            }
            ts.push_back(1.0);
        }
        const int k = static_cast<int>(ts.size()) - 1;
        // Weights by the midpoint rule: they sum to the zone's length, or to two steps in a zone
        // at a fibre tip shorter than that. Only a zone cut at fibre ends is that short while in
        // contact (a contacting crossing spans more than 4 r of distances under the threshold):
        // the tips of two fibres, or the end of one on the side of another, whose intermediate
        // geometry has no length to measure the contact by; it would give the contact a weight
        // that jumps with the projections of the ends (loop A then cycles). max() keeps the
        // weights continuous in the length. A zone cut at a periodic junction is continued by
        // the zone of the continuation through the opposite face, which carries the rest of the
        // contact: it keeps its own length (padded, the two would count the contact twice).
        auto grid = [&](int i) { return ts[static_cast<std::size_t>(std::clamp(i, 0, k))]; };
        // The anchor of a crossing zone: the grid point nearest the closest approach.
        int anchor = -1;
        if (m_settings.anchor_crossings && !pz.along) {
            anchor = 0;
            for (int i = 1; i <= k; ++i) {
                if (std::abs(grid(i) - t_star) < std::abs(grid(anchor) - t_star)) {
                    anchor = i;
                }
            }
        }
        // The other local closest approaches of a crossing zone, each at its nearest grid
        // point.
        std::vector<int> secondary;
        if (anchor >= 0) {
            for (const double tm : other_minima(samples, t_star)) {
                int best = 0;
                for (int i = 1; i <= k; ++i) {
                    if (std::abs(grid(i) - tm) < std::abs(grid(best) - tm)) {
                        best = i;
                    }
                }
                if (best != anchor
                    && std::find(secondary.begin(), secondary.end(), best) == secondary.end()) {
                    secondary.push_back(best);
                }
            }
        }
        pz.first_element = static_cast<int>(out.elements.size());
        for (int i = 0; i <= k; ++i) {
            const double t = grid(i);
            const double sl0 = pz.s_l(t);
            const double sm0 = pz.s_m(t);
            const SectionState l0 = vl.at(sl0);
            const SectionState m0 = vm.at(sm0);
            const Vec3<double> xc = 0.5 * (l0.x0 + m0.x0);
            // Tangent of the intermediate geometry: d x_PZ / dt.
            const double dsm = pz.reversed ? (pz.a_m - pz.b_m) : (pz.b_m - pz.a_m);
            Vec3<double> tan = 0.5 * (l0.dx0 * (pz.b_l - pz.a_l) + m0.dx0 * dsm);
            if (!(tan.norm() > 1e-12 * (l0.dx0.norm() + m0.dx0.norm()) * (1 + len))) {
                // A point-like zone: the bisector of the two tangents.
                tan = l0.dx0.normalized() + (pz.reversed ? -1.0 : 1.0) * m0.dx0.normalized();
            }
            tan.normalize();
            ContactElement ce;
            ce.zone = zone_index;
            ce.t = t;
            // The sections where the plane normal to the intermediate geometry cuts the fibres,
            // kept on the zone's intervals: in a zone shrunk to a point on one fibre (the end
            // of the other fibre against its side, a T contact), the tangent of the
            // intermediate geometry is ill-defined and the plane cut that fibre up to a step
            // outside, on either side of the zone from one detection to the next (loop A
            // cycled between the two on the paper sample at 82 %).
            ce.s_l = std::clamp(
                cut_plane(vl, xc, tan, sl0), std::min(pz.a_l, pz.b_l), std::max(pz.a_l, pz.b_l));
            ce.s_m = std::clamp(
                cut_plane(vm, xc, tan, sm0), std::min(pz.a_m, pz.b_m), std::max(pz.a_m, pz.b_m));
            const SectionState l = vl.at(ce.s_l);
            const SectionState m = vm.at(ce.s_m);
            ce.element_l = l.element;
            ce.zeta_l = l.zeta;
            ce.element_m = m.element;
            ce.zeta_m = m.zeta;
            Vec3<double> d = m.x0 - l.x0;
            ce.weight =
                (pz.at_tip ? std::max(len, 2 * h) : len) * 0.5 * (grid(i + 1) - grid(i - 1));
            ce.step = h;
            ce.anchor = i == anchor;
            ce.secondary = std::find(secondary.begin(), secondary.end(), i) != secondary.end();
            // Orientation memory: the normal of the nearest element of the previous detection.
            const Vec3<double>* prev = previous_normal(pz, ce.s_l, ce.s_m, h);
            std::tie(ce.normal, ce.rule) =
                normal_direction(l.x0, l.g1.cross(l.g2), m.x0, m.g1.cross(m.g2), sin_switch, prev);
            // Particles facing each other along the normal's side: when the centres have passed
            // each other (m on the + side of l), the centre direction is reflected.
            if (d.dot(ce.normal) > 0) {
                d -= 2 * d.dot(ce.normal) * ce.normal;
            }
            ce.xi_l = outline_point(l, vl.radius(), d, ce.normal);
            ce.xi_m = outline_point(m, vm.radius(), -d, ce.normal);
            ce.x_l = l.x0 + ce.xi_l[0] * l.g1 + ce.xi_l[1] * l.g2;
            ce.x_m = m.x0 + ce.xi_m[0] * m.g1 + ce.xi_m[1] * m.g2;
            ce.gap = (ce.x_l - ce.x_m).dot(ce.normal);
            ce.penetration = std::max(0.0, -ce.gap);
            out.elements.push_back(ce);
        }
        pz.n_elements = k + 1;
    }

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
