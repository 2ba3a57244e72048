#pragma once
/// @file
/// @brief FibreContact: the levels of the solution loop (loop A's contact elements, loop B's normals, the penalties' adaptation).

#include <tangle/contact/fibre_contact.hpp>

namespace tangle::contact {

template<
    beam::BeamElement Element,
    NormalLaw NL,
    FrictionLaw FL,
    search::BroadPhase Broad,
    class Detect>
    requires Detector<Detect, Element>
void FibreContact<Element, NL, FL, Broad, Detect>::refresh_elements(
    const Vector& q, double lambda) {
    const ScopedTimer timer(m_timings.refresh_elements_seconds);
    ++m_timings.element_refreshes;
    if (!m_has_commit) {
        commit(q, lambda);
    }
    const geometry::PeriodicCell cell = m_cell(lambda);
    const geometry::PeriodicCell cell_n = m_cell(m_lambda_n);
    {
        const ScopedTimer detect_timer(m_timings.detect_seconds);
        m_detection = m_detector.detect(m_fibres, q, cell);
    }
    refresh_zones();
    index_previous_elements();
    std::vector<ContactElementState> elements = detected_elements(q, cell);
    place_elements(elements, q, cell, cell_n, m_coefficients);
    merge_coincident(elements);
    share_crossing_steps(elements);
    if (m_settings.moving_points && m_settings.crossing_patch) {
        add_patch_elements(elements, q, cell, cell_n);
    }
    const bool same_blocks =
        elements.size() == m_elements.size()
        && std::equal(
            elements.begin(), elements.end(), m_elements.begin(), [](const auto& x, const auto& y) {
                return x.fibre_l == y.fibre_l && x.fibre_m == y.fibre_m
                       && x.element_l == y.element_l && x.element_m == y.element_m;
            });
    m_elements = std::move(elements);
    m_fresh = false;
    if (!same_blocks) {
        m_pattern_dirty = true;
    }
}

/// The zones of the new detection, each with its penetration target and inherited penalty.
template<
    beam::BeamElement Element,
    NormalLaw NL,
    FrictionLaw FL,
    search::BroadPhase Broad,
    class Detect>
    requires Detector<Detect, Element>
void FibreContact<Element, NL, FL, Broad, Detect>::refresh_zones() {
    std::vector<ZoneState> zones;
    zones.reserve(m_detection.zones.size());
    for (const auto& z : m_detection.zones) {
        ZoneState zs;
        zs.fibre_l = z.fibre_l;
        zs.fibre_m = z.fibre_m;
        zs.shift = z.shift;
        zs.a_l = z.a_l;
        zs.b_l = z.b_l;
        zs.a_m = z.a_m;
        zs.b_m = z.b_m;
        zs.target =
            m_settings.penetration_target
            * std::min(m_fibres.fibre(z.fibre_l).radius(), m_fibres.fibre(z.fibre_m).radius());
        inherit_penalty(zs);
        zones.push_back(zs);
    }
    m_zones = std::move(zones);
}

/// The current elements sorted by fibre pair, image and abscissa on l (kept_elements()).
template<
    beam::BeamElement Element,
    NormalLaw NL,
    FrictionLaw FL,
    search::BroadPhase Broad,
    class Detect>
    requires Detector<Detect, Element>
void FibreContact<Element, NL, FL, Broad, Detect>::index_previous_elements() {
    // The previous elements, by fibre pair, image and abscissa on l, for kept_element().
    m_keep_index.clear();
    if (m_settings.keep_reach > 0) {
        m_keep_index.resize(m_elements.size());
        std::iota(m_keep_index.begin(), m_keep_index.end(), std::size_t{0});
        std::sort(m_keep_index.begin(), m_keep_index.end(), [&](std::size_t x, std::size_t y) {
            const auto& a = m_elements[x];
            const auto& b = m_elements[y];
            return std::tie(a.fibre_l, a.fibre_m, a.shift, a.s_l)
                   < std::tie(b.fibre_l, b.fibre_m, b.shift, b.s_l);
        });
    }
}

/// The elements of the new detection: the line elements of the zones whose points move, the
/// crossings' closest approaches, the fixed particles of the other zones.
template<
    beam::BeamElement Element,
    NormalLaw NL,
    FrictionLaw FL,
    search::BroadPhase Broad,
    class Detect>
    requires Detector<Detect, Element>
auto FibreContact<Element, NL, FL, Broad, Detect>::detected_elements(
    const Vector& q, const geometry::PeriodicCell& cell) const -> std::vector<ContactElementState> {
    std::vector<ContactElementState> elements;
    elements.reserve(m_detection.elements.size());
    const std::vector<ZoneTreatment> treatments = zone_treatments(q, cell);
    for (const auto& e : m_detection.elements) {
        const auto& z = m_detection.zones[static_cast<std::size_t>(e.zone)];
        const ZoneTreatment& t = treatments[static_cast<std::size_t>(e.zone)];
        const bool moving = t.line != PointMotion::fixed;
        if (moving && t.point_share < 1
            && &e == &m_detection.elements[static_cast<std::size_t>(z.first_element)]) {
            add_line_elements(z, e.zone, t, elements);
        }
        if (moving && (t.point_share <= 0 || (!e.anchor && !e.secondary))) {
            continue; // a crossing's point elements are at its closest approaches
        }
        const PointMotion motion = moving ? PointMotion::crossing : PointMotion::fixed;
        ContactElementState c;
        c.motion = motion;
        c.point_share = moving ? t.point_share : 0;
        c.substeps = t.substeps;
        c.fibre_l = z.fibre_l;
        c.fibre_m = z.fibre_m;
        c.shift = z.shift;
        c.zone = e.zone;
        c.element_l = e.element_l;
        c.element_m = e.element_m;
        c.zeta_l = e.zeta_l;
        c.zeta_m = e.zeta_m;
        c.s_l = e.s_l;
        c.s_m = e.s_m;
        c.xi_l = e.xi_l;
        c.xi_m = e.xi_m;
        c.normal = e.normal;
        c.rule = e.rule;
        // A crossing's element is a point contact: it stands for one contact step of
        // intermediate geometry (its share of it in the blend band), whatever the zone's
        // length (which the distance threshold sets, and which changes with the
        // configuration).
        c.weight = motion == PointMotion::crossing ? t.point_share * e.step : e.weight;
        c.step = e.step;
        c.kc = m_zones[static_cast<std::size_t>(e.zone)].kc;
        elements.push_back(c);
    }
    return elements;
}

/// Each element takes the particles of the current element it keeps (or a normal where its
/// point moved to, if new), its point is moved, its relative positions and friction history
/// (kept, or recovered from the nearest committed material pair) are set, and its
/// interpolation coefficients go to @p placed.
template<
    beam::BeamElement Element,
    NormalLaw NL,
    FrictionLaw FL,
    search::BroadPhase Broad,
    class Detect>
    requires Detector<Detect, Element>
void FibreContact<Element, NL, FL, Broad, Detect>::place_elements(
    std::vector<ContactElementState>& elements,
    const Vector& q,
    const geometry::PeriodicCell& cell,
    const geometry::PeriodicCell& cell_n,
    std::vector<std::pair<Coefficients, Coefficients>>& placed) {
    const std::vector<std::size_t> kept = kept_elements(elements);
    placed.clear();
    placed.reserve(elements.size());
    for (std::size_t i = 0; i < elements.size(); ++i) {
        auto& c = elements[i];
        const ContactElementState* k = kept[i] < m_elements.size() ? &m_elements[kept[i]] : nullptr;
        if (k != nullptr) {
            c.element_l = k->element_l;
            c.element_m = k->element_m;
            c.zeta_l = k->zeta_l;
            c.zeta_m = k->zeta_m;
            c.s_l = k->s_l;
            c.s_m = k->s_m;
            c.xi_l = k->xi_l;
            c.xi_m = k->xi_m;
            c.normal = k->normal;
            c.rule = k->rule;
        }
        if (c.motion != PointMotion::fixed) {
            bool moved = move_point(c, q, cell.translation(c.shift));
            if (k == nullptr) {
                // A new element: its normal where its point has moved to.
                set_normal(c, q, cell);
                moved = move_point(c, q, cell.translation(c.shift)) || moved;
            }
            if (moved) {
                m_pattern_dirty = true;
            }
        }
        const auto& [cl, cm] =
            placed.emplace_back(coefficients(c.zeta_l, c.xi_l), coefficients(c.zeta_m, c.xi_m));
        c.d_n = relative_position(m_q_n, cell_n, c, cl, cm);
        if (k != nullptr) {
            c.e_n = k->e_n;
            c.t_n = k->t_n;
        } else {
            std::tie(c.e_n, c.t_n) = recovered_slip(c);
        }
        c.d = relative_position(q, cell, c, cl, cm);
        c.penetration = -c.normal.dot(c.d);
    }
}

/// Two closest approaches of one crossing zone that moved to the same root become one.
template<
    beam::BeamElement Element,
    NormalLaw NL,
    FrictionLaw FL,
    search::BroadPhase Broad,
    class Detect>
    requires Detector<Detect, Element>
void FibreContact<Element, NL, FL, Broad, Detect>::merge_coincident(
    std::vector<ContactElementState>& elements) {
    // Two closest approaches of one crossing zone that moved to the same root are one
    // contact (its elements are consecutive); share_crossing_steps() makes the weights
    // continuous through the merge.
    for (std::size_t i = 1; i < elements.size();) {
        bool same = false;
        const auto& b = elements[i];
        for (std::size_t j = i; j-- > 0 && elements[j].zone == b.zone;) {
            const auto& a = elements[j];
            same = same
                   || (a.motion == PointMotion::crossing && b.motion == PointMotion::crossing
                       && std::abs(a.s_l - b.s_l) + std::abs(a.s_m - b.s_m)
                              < coincident_roots * b.step);
        }
        if (same) {
            elements.erase(elements.begin() + static_cast<std::ptrdiff_t>(i));
            m_coefficients.erase(m_coefficients.begin() + static_cast<std::ptrdiff_t>(i));
        } else {
            ++i;
        }
    }
}

template<
    beam::BeamElement Element,
    NormalLaw NL,
    FrictionLaw FL,
    search::BroadPhase Broad,
    class Detect>
    requires Detector<Detect, Element>
auto FibreContact<Element, NL, FL, Broad, Detect>::zone_treatments(
    const Vector& q, const geometry::PeriodicCell& cell) const -> std::vector<ZoneTreatment> {
    std::vector<ZoneTreatment> out(m_detection.zones.size());
    if (!m_settings.moving_points) {
        return out;
    }
    const double lo = m_settings.point_angle_deg - m_settings.point_angle_blend_deg;
    const double width = 2 * m_settings.point_angle_blend_deg;
    auto share_at = [&](double sin2) {
        const double deg =
            std::asin(std::sqrt(std::clamp(sin2, 0.0, 1.0))) * 180 / std::numbers::pi;
        if (width <= 0) {
            return deg > lo ? 1.0 : 0.0;
        }
        const double t = std::clamp((deg - lo) / width, 0.0, 1.0);
        return t * t * (3 - 2 * t);
    };
    // The current elements' treatments, by fibre pair, image and abscissa on l.
    using Pair = std::tuple<std::size_t, std::size_t, int, int, int>;
    struct Kept {
        Pair pair;
        double s_l;
        double s_m;
        double share;
        int substeps;
    };
    auto before = [](const Kept& x, const Kept& y) {
        return std::tie(x.pair, x.s_l) < std::tie(y.pair, y.s_l);
    };
    std::vector<Kept> kept;
    if (!m_fresh) {
        kept.reserve(m_elements.size());
        for (const auto& c : m_elements) {
            kept.push_back(
                {{c.fibre_l, c.fibre_m, c.shift[0], c.shift[1], c.shift[2]},
                 c.s_l,
                 c.s_m,
                 c.point_share,
                 c.substeps});
        }
        std::sort(kept.begin(), kept.end(), before);
    }
    for (std::size_t zi = 0; zi < m_detection.zones.size(); ++zi) {
        const auto& z = m_detection.zones[zi];
        if (z.n_elements <= 0) {
            continue;
        }
        // The zone's anchor (a crossing's closest approach), or its middle element.
        const auto first = m_detection.elements.begin() + z.first_element;
        const auto last = first + z.n_elements;
        auto it = std::find_if(first, last, [](const auto& x) { return x.anchor; });
        const auto& e = it != last ? *it : *(first + z.n_elements / 2);
        const SectionJet<Element> a(m_fibres.element_vector(q, z.fibre_l, e.element_l), e.zeta_l);
        const SectionJet<Element> b(m_fibres.element_vector(q, z.fibre_m, e.element_m), e.zeta_m);
        const Vec3<double> translation = cell.translation(z.shift);
        auto& t = out[zi];
        const Pair pair{z.fibre_l, z.fibre_m, z.shift[0], z.shift[1], z.shift[2]};
        // The current element of the same fibres and image nearest the zone's anchor, among
        // those within a step of the zone on both fibres: two zones of one pair can overlap
        // on l (a fibre m that lies along l and comes back across it), and a lookup by l
        // alone gave the crossing the share of the line contact beside it (the paper
        // sample, seed 2, 88.8 %: fibres 3 and 8, loop A cycling through the lattice the
        // crossing wrongly became).
        const Kept* k = nullptr;
        {
            const double m_lo = std::min(z.a_m, z.b_m) - e.step;
            const double m_hi = std::max(z.a_m, z.b_m) + e.step;
            double best = std::numeric_limits<double>::infinity();
            for (auto j = std::lower_bound(
                     kept.begin(), kept.end(), Kept{pair, z.a_l - e.step, 0, 0, 0}, before);
                 j != kept.end() && j->pair == pair && j->s_l <= z.b_l + e.step; ++j) {
                const double dist = std::abs(j->s_l - e.s_l) + std::abs(j->s_m - e.s_m);
                if (j->s_m >= m_lo && j->s_m <= m_hi && dist < best) {
                    best = dist;
                    k = &*j;
                }
            }
        }
        if (k != nullptr) {
            t.point_share = k->share;
            t.substeps = k->substeps;
        } else {
            const double c = crossing_conditioning(a, b, translation);
            if (!z.along) {
                t.point_share = share_at(c);
            }
            // The gap of straight fibres crossing with conditioning c rises by
            // c d^2 / (2 (r_l + r_m)) at a distance d along l from the closest approach.
            const double rl = m_fibres.fibre(z.fibre_l).radius();
            const double rm = m_fibres.fibre(z.fibre_m).radius();
            const double rise =
                m_settings.line_resolution * m_settings.penetration_target * std::min(rl, rm);
            if (c > 0 && rise > 0) {
                const double spacing = 2 * std::sqrt(2 * (rl + rm) * rise / c);
                t.substeps = static_cast<int>(std::clamp(std::ceil(e.step / spacing), 1.0, 64.0));
            }
        }
        if (z.along || it == last) {
            t.point_share = 0; // no closest approach to put a point on
        }
        const Eigen::Vector2d iso = projection_conditioning(a, b, translation);
        t.line = iso[1] < 0.5 * iso[0] ? PointMotion::projection_on_l : PointMotion::projection;
    }
    return out;
}

template<
    beam::BeamElement Element,
    NormalLaw NL,
    FrictionLaw FL,
    search::BroadPhase Broad,
    class Detect>
    requires Detector<Detect, Element>
void FibreContact<Element, NL, FL, Broad, Detect>::add_line_elements(
    const ProximityZone& z,
    int zone,
    const ZoneTreatment& treatment,
    std::vector<ContactElementState>& out) const {
    const PointMotion motion = treatment.line;
    const bool on_m = motion == PointMotion::projection_on_l;
    const double a = on_m ? std::min(z.a_m, z.b_m) : z.a_l;
    const double b = on_m ? std::max(z.a_m, z.b_m) : z.b_l;
    const auto first = m_detection.elements.begin() + z.first_element;
    const auto last = first + z.n_elements;
    const double step = first->step;
    const double h = step / treatment.substeps;
    std::vector<double> points{a};
    for (double j = std::floor(a / h - 0.5) + 1; (j + 0.5) * h < b; ++j) {
        if ((j + 0.5) * h > a) {
            points.push_back((j + 0.5) * h);
        }
    }
    if (b > a) {
        points.push_back(b);
    }
    const double span = b - a;
    const double total = z.at_tip ? std::max(span, 2 * step) : span;
    const double scale = span > 0 ? total / span : 0;
    const std::size_t n = points.size();
    for (std::size_t i = 0; i < n; ++i) {
        const double s = points[i];
        // The detection's element nearest this point gives the first normal and outline
        // points (move_point() replaces them).
        const auto near = std::min_element(first, last, [&](const auto& x, const auto& y) {
            return std::abs((on_m ? x.s_m : x.s_l) - s) < std::abs((on_m ? y.s_m : y.s_l) - s);
        });
        ContactElementState c;
        c.motion = motion;
        c.fibre_l = z.fibre_l;
        c.fibre_m = z.fibre_m;
        c.shift = z.shift;
        c.zone = zone;
        c.xi_l = near->xi_l;
        c.xi_m = near->xi_m;
        c.normal = near->normal;
        c.rule = near->rule;
        // The other abscissa starts where the zone pairs this point.
        double other = 0;
        if (on_m) {
            const double dm = z.b_m - z.a_m;
            const double t = dm != 0 ? (z.reversed ? (z.b_m - s) : (s - z.a_m)) / dm : 0.5;
            other = z.s_l(std::clamp(t, 0.0, 1.0));
        } else {
            const double t = span > 0 ? (s - a) / span : 0.5;
            other = z.s_m(std::clamp(t, 0.0, 1.0));
        }
        c.s_l = on_m ? other : s;
        c.s_m = on_m ? s : other;
        locate_abscissa(m_starts[z.fibre_l], c.s_l, c.element_l, c.zeta_l);
        locate_abscissa(m_starts[z.fibre_m], c.s_m, c.element_m, c.zeta_m);
        const double lo = i > 0 ? points[i - 1] : s;
        const double hi = i + 1 < n ? points[i + 1] : s;
        c.weight = (1 - treatment.point_share) * (n == 1 ? total : scale * 0.5 * (hi - lo));
        c.point_share = treatment.point_share;
        c.substeps = treatment.substeps;
        c.step = step;
        c.kc = m_zones[static_cast<std::size_t>(zone)].kc;
        out.push_back(c);
    }
}

template<
    beam::BeamElement Element,
    NormalLaw NL,
    FrictionLaw FL,
    search::BroadPhase Broad,
    class Detect>
    requires Detector<Detect, Element>
std::vector<std::size_t> FibreContact<Element, NL, FL, Broad, Detect>::kept_elements(
    const std::vector<ContactElementState>& news) const {
    const std::size_t none = m_elements.size();
    std::vector<std::size_t> kept(news.size(), none);
    if (m_settings.keep_reach <= 0 || m_keep_index.empty()) {
        return kept;
    }
    struct Candidate {
        double dist;
        std::size_t fresh;
        std::size_t old;
    };
    std::vector<Candidate> candidates;
    for (std::size_t i = 0; i < news.size(); ++i) {
        const auto& c = news[i];
        const double reach = m_settings.keep_reach * c.step;
        // A crossing continues the crossing of the same zone, wherever the detection's coarse
        // anchor put it: a crossing can have two roots a few hundredths of an element apart,
        // and started from the anchor the new element found the other one, with which the
        // state Newton had converged to was out of balance again (the paper sample, mu = 0.4,
        // on the way back from 90 %: loop A cycling for ever).
        const bool crossing = c.motion == PointMotion::crossing;
        const auto& zone = m_zones[static_cast<std::size_t>(c.zone)];
        // A patch element is known by its material point alone (the other abscissa, a
        // projection, is only a first guess here): on l anywhere in its zone for one on m.
        const bool wide = crossing || (c.patch && c.motion == PointMotion::projection_on_l);
        const double lo_s = wide ? std::min(c.s_l - reach, zone.a_l - 2 * c.step) : c.s_l - reach;
        const double hi_s = wide ? std::max(c.s_l + reach, zone.b_l + 2 * c.step) : c.s_l + reach;
        auto in_zone = [&](const ContactElementState& o) {
            return o.s_l >= zone.a_l && o.s_l <= zone.b_l && o.s_m >= std::min(zone.a_m, zone.b_m)
                   && o.s_m <= std::max(zone.a_m, zone.b_m);
        };
        auto it =
            std::lower_bound(m_keep_index.begin(), m_keep_index.end(), 0, [&](std::size_t j, int) {
                const auto& o = m_elements[j];
                return std::tie(o.fibre_l, o.fibre_m, o.shift, o.s_l)
                       < std::tie(c.fibre_l, c.fibre_m, c.shift, lo_s);
            });
        for (; it != m_keep_index.end(); ++it) {
            const auto& o = m_elements[*it];
            if (!(o.fibre_l == c.fibre_l && o.fibre_m == c.fibre_m && o.shift == c.shift)
                || o.s_l > hi_s) {
                break;
            }
            double dist = std::abs(o.s_l - c.s_l) + std::abs(o.s_m - c.s_m);
            if (c.patch) {
                dist = o.motion != c.motion ? std::numeric_limits<double>::infinity()
                       : c.motion == PointMotion::projection ? std::abs(o.s_l - c.s_l)
                                                             : std::abs(o.s_m - c.s_m);
            }
            // The outline points of moving elements follow their normals: only their
            // abscissae tell whether they are the same contact.
            const bool moving = o.motion != PointMotion::fixed && c.motion != PointMotion::fixed;
            const bool same_crossing = crossing && o.motion == PointMotion::crossing && in_zone(o);
            if (o.patch == c.patch && (dist <= reach || same_crossing)
                && (moving
                    || (angle(o.xi_l, c.xi_l) <= m_settings.keep_angle
                        && angle(o.xi_m, c.xi_m) <= m_settings.keep_angle))) {
                candidates.push_back({dist + std::abs(o.weight - c.weight), i, *it});
            }
        }
    }
    std::sort(candidates.begin(), candidates.end(), [](const Candidate& a, const Candidate& b) {
        return std::tie(a.dist, a.fresh, a.old) < std::tie(b.dist, b.fresh, b.old);
    });
    std::vector<char> taken(m_elements.size(), 0);
    for (const auto& k : candidates) {
        if (kept[k.fresh] == none && taken[k.old] == 0) {
            kept[k.fresh] = k.old;
            taken[k.old] = 1;
        }
    }
    return kept;
}

template<
    beam::BeamElement Element,
    NormalLaw NL,
    FrictionLaw FL,
    search::BroadPhase Broad,
    class Detect>
    requires Detector<Detect, Element>
double
FibreContact<Element, NL, FL, Broad, Detect>::refresh_normals(const Vector& q, double lambda) {
    const ScopedTimer timer(m_timings.refresh_normals_seconds);
    ++m_timings.normal_refreshes;
    const geometry::PeriodicCell cell = m_cell(lambda);
    const double sin_switch =
        std::sin(m_detector.settings().crossing_angle_deg * std::numbers::pi / 180);
    double change = 0;
    for (auto& c : m_elements) {
        if (c.motion != PointMotion::fixed) {
            continue; // the normal follows the contact point (prepare())
        }
        const Vec3<double> old = c.normal;
        set_normal(c, q, cell, sin_switch);
        change = std::max(change, std::acos(std::clamp(old.dot(c.normal), -1.0, 1.0)));
    }
    place_points(q, lambda); // the support points of moving elements face the new normals
    return change;
}

template<
    beam::BeamElement Element,
    NormalLaw NL,
    FrictionLaw FL,
    search::BroadPhase Broad,
    class Detect>
    requires Detector<Detect, Element>
int FibreContact<Element, NL, FL, Broad, Detect>::adapt_penalty(const Vector& q, double lambda) {
    const geometry::PeriodicCell cell = m_cell(lambda);
    for (auto& z : m_zones) {
        z.max_penetration = 0;
    }
    for (std::size_t i = 0; i < m_elements.size(); ++i) {
        auto& c = m_elements[i];
        const auto& [cl, cm] = m_coefficients[i];
        c.d = relative_position(q, cell, c, cl, cm);
        c.penetration = -c.normal.dot(c.d);
        if (c.beyond) {
            continue;
        }
        auto& z = m_zones[static_cast<std::size_t>(c.zone)];
        z.max_penetration = std::max(z.max_penetration, c.penetration);
    }
    if (!m_settings.adaptive) {
        return 0;
    }
    int raised = 0;
    const double kc_max = m_settings.penalty * m_settings.max_penalty_factor;
    for (auto& z : m_zones) {
        const double kc = raised_penalty(
            m_normal, z.kc, z.max_penetration, z.target, m_settings.adapt_goal, kc_max);
        raised += kc != z.kc ? 1 : 0;
        z.kc = kc;
    }
    if (raised > 0) {
        for (auto& c : m_elements) {
            c.kc = m_zones[static_cast<std::size_t>(c.zone)].kc;
        }
    }
    return raised;
}

} // namespace tangle::contact
