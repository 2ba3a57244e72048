#pragma once
/// @file
/// @brief FibreContact: the patch elements beside each loaded crossing
/// (ContactSettings::crossing_patch).

#include <tangle/contact/fibre_contact.hpp>

namespace tangle::contact {

/// The patch elements of each crossing (ContactSettings::crossing_patch), placed like the
/// others (place_elements()) and put after their crossing's element.
template<
    beam::BeamElement Element,
    NormalLaw NL,
    FrictionLaw FL,
    search::BroadPhase Broad,
    class Detect>
    requires Detector<Detect, Element>
void FibreContact<Element, NL, FL, Broad, Detect>::add_patch_elements(
    std::vector<ContactElementState>& elements,
    const Vector& q,
    const geometry::PeriodicCell& cell,
    const geometry::PeriodicCell& cell_n) {
    std::vector<ContactElementState> patch;
    std::vector<std::size_t> root; // the crossing each patch element belongs to
    for (std::size_t i = 0; i < elements.size(); ++i) {
        const auto& c = elements[i];
        if (c.motion != PointMotion::crossing || c.beyond || !(c.point_share > 0)) {
            continue;
        }
        const auto& z = m_detection.zones[static_cast<std::size_t>(c.zone)];
        for (const bool on_l : {true, false}) {
            // Within the zone and two steps beyond it: a zone stops where a fibre ends, the
            // other fibre's interval cut at the projection of that end, and a patch can reach
            // past the cut (bounded by the zone, an element there loaded to 0.1 r came and went
            // with the cut's round-off, and loop A cycled: seed 1 at 89.9 %).
            const double s0 = on_l ? c.s_l : c.s_m;
            const double length = m_starts[on_l ? c.fibre_l : c.fibre_m].back();
            const double lo = std::max(0.0, (on_l ? z.a_l : std::min(z.a_m, z.b_m)) - 2 * c.step);
            const double hi =
                std::min(length, (on_l ? z.b_l : std::max(z.a_m, z.b_m)) + 2 * c.step);
            for (const int dir : {-1, 1}) {
                for (int k = 1;; ++k) {
                    const double s = s0 + dir * k * c.step;
                    if (s < lo || s > hi) {
                        break;
                    }
                    // A point nearer another closest approach of the zone is that one's.
                    // (A zone's elements are consecutive.)
                    bool nearer = false;
                    auto other = [&](const ContactElementState& o) {
                        nearer = nearer
                                 || (o.motion == PointMotion::crossing
                                     && std::abs((on_l ? o.s_l : o.s_m) - s) < std::abs(s0 - s));
                    };
                    for (std::size_t j = i; j-- > 0 && elements[j].zone == c.zone;) {
                        other(elements[j]);
                    }
                    for (std::size_t j = i + 1; j < elements.size() && elements[j].zone == c.zone;
                         ++j) {
                        other(elements[j]);
                    }
                    if (nearer) {
                        continue;
                    }
                    ContactElementState p = c;
                    p.motion = on_l ? PointMotion::projection : PointMotion::projection_on_l;
                    p.patch = true;
                    p.pinned_l = false;
                    p.pinned_m = false;
                    // The other abscissa starts where the zone pairs this point.
                    if (on_l) {
                        const double span = z.b_l - z.a_l;
                        p.s_l = s;
                        p.s_m = z.s_m(std::clamp(span > 0 ? (s - z.a_l) / span : 0.5, 0.0, 1.0));
                    } else {
                        const double dm = z.b_m - z.a_m;
                        const double t =
                            dm != 0 ? (z.reversed ? (z.b_m - s) : (s - z.a_m)) / dm : 0.5;
                        p.s_m = s;
                        p.s_l = z.s_l(std::clamp(t, 0.0, 1.0));
                    }
                    locate_abscissa(m_starts[p.fibre_l], p.s_l, p.element_l, p.zeta_l);
                    locate_abscissa(m_starts[p.fibre_m], p.s_m, p.element_m, p.zeta_m);
                    p.weight = 0.5 * c.point_share * c.step;
                    patch.push_back(p);
                    root.push_back(i);
                }
            }
        }
    }
    if (patch.empty()) {
        return;
    }
    std::vector<std::pair<Coefficients, Coefficients>> patch_coefficients;
    place_elements(patch, q, cell, cell_n, patch_coefficients);
    std::vector<std::pair<Coefficients, Coefficients>> coefficients = std::move(m_coefficients);
    // Only points whose outlines are within a tenth of the radii's sum: the others carry
    // nothing in this Newton solve (the late increments move the fibres far less), and each
    // one costs its projections and, when it moves to another beam element, a new pattern
    // (within a quarter: the five paper samples took 617 CPU s to 90 % against 584 s, with
    // the same audit).
    std::vector<ContactElementState> out;
    out.reserve(elements.size() + patch.size());
    m_coefficients.clear();
    m_coefficients.reserve(elements.size() + patch.size());
    std::size_t next = 0;
    for (std::size_t i = 0; i < elements.size(); ++i) {
        out.push_back(std::move(elements[i]));
        m_coefficients.push_back(coefficients[i]);
        for (; next < patch.size() && root[next] == i; ++next) {
            const auto& p = patch[next];
            const double reach =
                0.1 * (m_fibres.fibre(p.fibre_l).radius() + m_fibres.fibre(p.fibre_m).radius());
            // The centres on the normal's side, as at the crossing: where the fibres have
            // crossed over each other again beyond it (a fibre bent around the other), the
            // point measures the other side's distance as a penetration (5.4 r, seed 1 at
            // 89.9 %).
            const SectionJet<Element> a(
                m_fibres.element_vector(q, p.fibre_l, p.element_l), p.zeta_l);
            const SectionJet<Element> b(
                m_fibres.element_vector(q, p.fibre_m, p.element_m), p.zeta_m);
            const bool facing = (a.x0 - b.x0 - cell.translation(p.shift)).dot(p.normal) > 0;
            if (!p.beyond && facing && -p.penetration < reach) {
                out.push_back(p);
                m_coefficients.push_back(patch_coefficients[next]);
            }
        }
    }
    elements = std::move(out);
}

} // namespace tangle::contact
