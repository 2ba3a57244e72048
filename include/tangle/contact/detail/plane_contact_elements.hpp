#pragma once
/// @file
/// @brief PlaneContact: loop A's contact points (refresh_elements()), at the midpoints of the
/// elements' parts and at the fibres' end sections.

#include <tangle/contact/plane_contact.hpp>

namespace tangle::contact {

template<beam::BeamElement Element, NormalLaw NL, FrictionLaw FL>
void PlaneContact<Element, NL, FL>::refresh_elements(const Vector& q, double lambda) {
    if (!m_has_commit) {
        commit(q, lambda);
    }
    std::vector<PlaneElementState> next;
    const int np = m_where.points_per_element;
    for (std::size_t f = 0; f < m_fibres.fibres(); ++f) {
        const auto& fibre = m_fibres.fibre(f);
        const int last = fibre.elements() - 1;
        double s0 = 0;
        for (int e = 0; e <= last; ++e) {
            const auto& el = fibre.element(e);
            const auto qe = m_fibres.element_vector(q, f, e);
            const double part = el.length() / np;
            if (e == 0) {
                add_end_point(next, q, lambda, qe, f, e, -1.0, s0, 0.5 * part);
            }
            for (int j = 0; j < np; ++j) {
                const double zeta = -1.0 + (2.0 * j + 1.0) / np;
                for (std::size_t p = 0; p < m_planes.size(); ++p) {
                    add_point(next, q, lambda, qe, p, f, e, zeta, s0, part);
                }
            }
            if (e == last) {
                add_end_point(next, q, lambda, qe, f, e, 1.0, s0, 0.5 * part);
            }
            s0 += el.length();
        }
    }
    const bool same =
        next.size() == m_elements.size()
        && std::equal(
            next.begin(), next.end(), m_elements.begin(), [](const auto& x, const auto& y) {
                return x.fibre == y.fibre && x.element == y.element;
            });
    m_elements = std::move(next);
    if (!same) {
        m_pattern_dirty = true;
    }
}

template<beam::BeamElement Element, NormalLaw NL, FrictionLaw FL>
template<class ElementVector>
void PlaneContact<Element, NL, FL>::add_point(
    std::vector<PlaneElementState>& next,
    const Vector& q,
    double lambda,
    const ElementVector& qe,
    std::size_t p,
    std::size_t f,
    int e,
    double zeta,
    double s0,
    double weight) const {
    const auto& el = m_fibres.fibre(f).element(e);
    const double r = m_fibres.fibre(f).radius();
    const auto& pl = m_planes[p];
    const Vec3<double> x0 = el.centreline(qe, zeta);
    const double dist = (x0 - pl.point(lambda)).dot(pl.normal);
    const double s = s0 + el.length() * (zeta + 1) / 2;
    if (dist >= r * (1 + m_where.margin) || excluded(p, f, s)) {
        return;
    }
    SectionState st;
    st.element = e;
    st.zeta = zeta;
    st.x0 = x0;
    st.dx0 = el.centreline_derivative(qe, zeta);
    st.g1 = el.section_vector(qe, zeta, 1);
    st.g2 = el.section_vector(qe, zeta, 2);
    PlaneElementState c;
    c.plane = p;
    c.fibre = f;
    c.zone = static_cast<int>(p * m_fibres.fibres() + f);
    c.element = e;
    c.zeta = zeta;
    c.s = s;
    c.facing = facing_point(st.g1, st.g2, r, pl.normal, c.xi);
    if (!c.facing) {
        c.xi = outline_point(st, r, -pl.normal, -pl.normal);
    }
    c.facing = c.facing && m_where.follow_section;
    c.weight = weight;
    c.kc = m_zone_kc[static_cast<std::size_t>(c.zone)];
    const auto co = P::coefficients(c.zeta, c.xi);
    set_offset_and_start(c, co);
    std::tie(c.e_n, c.t_n) = recovered_slip(c);
    c.penetration = -pl.normal.dot(relative_position(q, lambda, c, co));
    next.push_back(c);
}

template<beam::BeamElement Element, NormalLaw NL, FrictionLaw FL>
template<class ElementVector>
void PlaneContact<Element, NL, FL>::add_end_point(
    std::vector<PlaneElementState>& next,
    const Vector& q,
    double lambda,
    const ElementVector& qe,
    std::size_t f,
    int e,
    double zeta,
    double s0,
    double weight) const {
    if (!m_joined.empty() && m_joined[f][zeta > 0 ? 1 : 0]) {
        return;
    }
    const auto& el = m_fibres.fibre(f).element(e);
    const Vec3<double> x_ref = el.centreline(m_fibres.element_vector(m_reference, f, e), zeta);
    const double r = m_fibres.fibre(f).radius();
    for (std::size_t p = 0; p < m_planes.size(); ++p) {
        const auto& pl = m_planes[p];
        if (std::abs((x_ref - pl.point(0.0)).dot(pl.normal)) <= 1e-9 * r) {
            continue; // held on this face
        }
        add_point(next, q, lambda, qe, p, f, e, zeta, s0, weight);
    }
}

} // namespace tangle::contact
