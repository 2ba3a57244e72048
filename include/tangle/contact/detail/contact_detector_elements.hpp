#pragma once
/// @file
/// @brief ContactDetector: the contact elements of a proximity zone (the intermediate geometry, the
/// anchor of a crossing, the plane cuts, the particles and the normals).

#include <tangle/contact/contact_detector.hpp>

namespace tangle::contact {

template<search::BroadPhase Broad>
template<class Element>
std::pair<double, double> ContactDetector<Broad>::crossing_anchor(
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

template<search::BroadPhase Broad>
template<class Element>
auto ContactDetector<Broad>::element_grid(
    const CentrelineView<Element>& vl,
    const CentrelineView<Element>& vm,
    ProximityZone& pz,
    double h) const -> ElementGrid {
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
    ElementGrid g;
    std::vector<double>& ts = g.ts;
    ts.push_back(0.0);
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
    const int k = static_cast<int>(g.ts.size()) - 1;
    // Weights by the midpoint rule: they sum to the zone's length, or to two steps in a zone
    // at a fibre tip shorter than that. Only a zone cut at fibre ends is that short while in
    // contact (a contacting crossing spans more than 4 r of distances under the threshold):
    // the tips of two fibres, or the end of one on the side of another, whose intermediate
    // geometry has no length to measure the contact by; it would give the contact a weight
    // that jumps with the projections of the ends (loop A then cycles). max() keeps the
    // weights continuous in the length. A zone cut at a periodic junction is continued by
    // the zone of the continuation through the opposite face, which carries the rest of the
    // contact: it keeps its own length (padded, the two would count the contact twice).
    auto grid = [&](int i) { return g.at(i); };
    // The anchor of a crossing zone: the grid point nearest the closest approach.
    if (m_settings.anchor_crossings && !pz.along) {
        g.anchor = 0;
        for (int i = 1; i <= k; ++i) {
            if (std::abs(grid(i) - t_star) < std::abs(grid(g.anchor) - t_star)) {
                g.anchor = i;
            }
        }
    }
    // The other local closest approaches of a crossing zone, each at its nearest grid
    // point.
    if (g.anchor >= 0) {
        for (const double tm : other_minima(samples, t_star)) {
            int best = 0;
            for (int i = 1; i <= k; ++i) {
                if (std::abs(grid(i) - tm) < std::abs(grid(best) - tm)) {
                    best = i;
                }
            }
            if (best != g.anchor
                && std::find(g.secondary.begin(), g.secondary.end(), best) == g.secondary.end()) {
                g.secondary.push_back(best);
            }
        }
    }
    return g;
}

template<search::BroadPhase Broad>
template<class Element>
ContactElement ContactDetector<Broad>::make_element(
    const CentrelineView<Element>& vl,
    const CentrelineView<Element>& vm,
    const ProximityZone& pz,
    const ElementGrid& g,
    int i,
    double h,
    int zone_index) const {
    const double len = pz.length;
    const double sin_switch = std::sin(m_settings.crossing_angle_deg * std::numbers::pi / 180);
    const double t = g.at(i);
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
    ce.s_l =
        std::clamp(cut_plane(vl, xc, tan, sl0), std::min(pz.a_l, pz.b_l), std::max(pz.a_l, pz.b_l));
    ce.s_m =
        std::clamp(cut_plane(vm, xc, tan, sm0), std::min(pz.a_m, pz.b_m), std::max(pz.a_m, pz.b_m));
    const SectionState l = vl.at(ce.s_l);
    const SectionState m = vm.at(ce.s_m);
    ce.element_l = l.element;
    ce.zeta_l = l.zeta;
    ce.element_m = m.element;
    ce.zeta_m = m.zeta;
    Vec3<double> d = m.x0 - l.x0;
    ce.weight = (pz.at_tip ? std::max(len, 2 * h) : len) * 0.5 * (g.at(i + 1) - g.at(i - 1));
    ce.step = h;
    ce.anchor = i == g.anchor;
    ce.secondary = std::find(g.secondary.begin(), g.secondary.end(), i) != g.secondary.end();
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
    return ce;
}

template<search::BroadPhase Broad>
template<class Element>
void ContactDetector<Broad>::build_elements(
    const CentrelineView<Element>& vl,
    const CentrelineView<Element>& vm,
    ProximityZone& pz,
    double h,
    int zone_index,
    Detection& out) const {
    const ElementGrid g = element_grid(vl, vm, pz, h);
    const int k = static_cast<int>(g.ts.size()) - 1;
    pz.first_element = static_cast<int>(out.elements.size());
    for (int i = 0; i <= k; ++i) {
        out.elements.push_back(make_element(vl, vm, pz, g, i, h, zone_index));
    }
    pz.n_elements = k + 1;
}

} // namespace tangle::contact
