#pragma once
/// @file
/// @brief ContactDetector: the detection of the proximity zones (the broad phase, the coarse sampling
/// of each centre line, the groups of samples merged into zones).

#include <tangle/contact/contact_detector.hpp>

namespace tangle::contact {

template<search::BroadPhase Broad>
template<class Element>
Detection ContactDetector<Broad>::detect(
    const assembly::ElasticFibres<Element>& fibres,
    const Vector& q,
    const geometry::PeriodicCell& cell) {
    require(
        q.size() == fibres.dofs(), "ContactDetector: configuration size", q.size(), "9 x nodes");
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
        if (g == 0 || m_groups[g].fl != m_groups[g - 1].fl || m_groups[g].fm != m_groups[g - 1].fm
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

template<search::BroadPhase Broad>
template<class Element>
void ContactDetector<Broad>::find_junctions(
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

template<search::BroadPhase Broad>
template<class Element>
void ContactDetector<Broad>::sample_zones(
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

template<search::BroadPhase Broad>
template<class Element>
void ContactDetector<Broad>::process_group(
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
    std::sort(all.begin(), all.end(), [](const auto& x, const auto& y) { return x.a_l < y.a_l; });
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

} // namespace tangle::contact
