#pragma once
/// @file
/// @brief What the contact detection produces and how it is composed: the settings of the
/// detection, proximity zones, contact elements and their normal directions, and the Detector
/// concept that FibreContact takes as its narrow phase.

#include <tangle/assembly/elastic_fibres.hpp>
#include <tangle/contact/centreline.hpp>
#include <tangle/core/types.hpp>
#include <tangle/geometry/periodic_cell.hpp>

#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <cmath>
#include <concepts>
#include <cstddef>
#include <istream>
#include <ostream>
#include <utility>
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

/// The narrow phase of the contact between fibres, as FibreContact uses it: detect() finds the
/// proximity zones and their contact elements at a configuration (the broad phase inside it),
/// settings() holds the lengths the contact term reads back (margin, crossing angle), and the
/// detector's memory of the last detection (history(), set_history(), save_history(),
/// load_history()) makes a reverted attempt and a resumed run detect as the uninterrupted run.
/// set_chains() says which fibres are parts of one line; periodic_junction() whether a fibre
/// end continues through a periodic face. Model: ContactDetector<Broad>; a user's detector
/// (another narrow phase, or one that wraps ContactDetector to record what it finds) is
/// composed into FibreContact as its last template argument.
template<class D, class Element>
concept Detector = std::constructible_from<D, DetectionSettings>
                   && requires(
                       D& d,
                       const D& cd,
                       const assembly::ElasticFibres<Element>& fibres,
                       const Vector& q,
                       const geometry::PeriodicCell& cell,
                       std::vector<std::pair<int, double>> chains,
                       Detection history,
                       std::ostream& out,
                       std::istream& in,
                       std::size_t f) {
                          { d.detect(fibres, q, cell) } -> std::same_as<Detection>;
                          { cd.settings() } -> std::convertible_to<const DetectionSettings&>;
                          d.set_chains(chains);
                          { cd.history() } -> std::convertible_to<const Detection&>;
                          d.set_history(history);
                          cd.save_history(out);
                          d.load_history(in);
                          { cd.periodic_junction(f, true) } -> std::convertible_to<bool>;
                      };

} // namespace tangle::contact
