#pragma once
/// @file
/// @brief FibreContact: the contact points that follow the configuration and the responses of the contact elements.

#include <tangle/contact/fibre_contact.hpp>

namespace tangle::contact {

template<
    beam::BeamElement Element,
    NormalLaw NL,
    FrictionLaw FL,
    search::BroadPhase Broad,
    class Detect>
    requires Detector<Detect, Element>
void FibreContact<Element, NL, FL, Broad, Detect>::add_to(
    const Vector& q, double lambda, assembly::SparseSystem& sys) const {
    const geometry::PeriodicCell cell = m_cell(lambda);
    const geometry::PeriodicCell cell_n = m_cell(m_lambda_n);
    const bool matrix = sys.wants_matrix();
    const auto n = static_cast<Index>(m_elements.size());
    const auto add = [&](Index i, const ElementVector& fe, const ElementMatrix& ke) {
        if (matrix) {
            sys.add(m_blocks[static_cast<std::size_t>(i)], fe, ke);
        } else {
            sys.add_vector(m_blocks[static_cast<std::size_t>(i)], fe);
        }
    };
    if (parallel::threads() == 1 || n < parallel_items) {
        ElementVector fe;
        ElementMatrix ke;
        for (Index i = 0; i < n; ++i) {
            if (element_response(q, cell, cell_n, static_cast<std::size_t>(i), matrix, fe, ke)) {
                add(i, fe, ke);
            }
        }
        return;
    }
    m_work.resize(m_elements.size());
    parallel::for_each(
        n,
        [&](Index i) {
            auto& w = m_work[static_cast<std::size_t>(i)];
            w.contributes =
                element_response(q, cell, cell_n, static_cast<std::size_t>(i), matrix, w.fe, w.ke);
        },
        parallel_items);
    using Terms = assembly::SparseSystem::BlockTerms<ElementVector, ElementMatrix>;
    sys.add_blocks(n, [&](Index i) {
        const auto ui = static_cast<std::size_t>(i);
        const auto& w = m_work[ui];
        return w.contributes ? Terms{m_blocks[ui], &w.fe, matrix ? &w.ke : nullptr} : Terms{};
    });
}

template<
    beam::BeamElement Element,
    NormalLaw NL,
    FrictionLaw FL,
    search::BroadPhase Broad,
    class Detect>
    requires Detector<Detect, Element>
void FibreContact<Element, NL, FL, Broad, Detect>::place_points(const Vector& q, double lambda) {
    if (!m_settings.moving_points) {
        return;
    }
    const geometry::PeriodicCell cell = m_cell(lambda);
    // On the threads, each element its own; whether any moved into another element after.
    m_moved.assign(m_elements.size(), 0);
    parallel::for_each(
        static_cast<Index>(m_elements.size()),
        [&](Index k) {
            const auto i = static_cast<std::size_t>(k);
            auto& c = m_elements[i];
            if (c.motion == PointMotion::fixed) {
                return;
            }
            m_moved[i] = move_point(c, q, cell.translation(c.shift)) ? 1 : 0;
            m_coefficients[i] = {coefficients(c.zeta_l, c.xi_l), coefficients(c.zeta_m, c.xi_m)};
        },
        parallel_items);
    if (std::find(m_moved.begin(), m_moved.end(), 1) != m_moved.end()) {
        m_pattern_dirty = true;
    }
    share_crossing_steps(m_elements);
}

template<
    beam::BeamElement Element,
    NormalLaw NL,
    FrictionLaw FL,
    search::BroadPhase Broad,
    class Detect>
    requires Detector<Detect, Element>
bool FibreContact<Element, NL, FL, Broad, Detect>::move_point(
    ContactElementState& c, const Vector& q, const Vec3<double>& translation) const {
    auto jet_l = [&](int e, double z) {
        return SectionJet<Element>(m_fibres.element_vector(q, c.fibre_l, e), z);
    };
    auto jet_m = [&](int e, double z) {
        return SectionJet<Element>(m_fibres.element_vector(q, c.fibre_m, e), z);
    };
    const int nl = m_fibres.fibre(c.fibre_l).elements();
    const int nm = m_fibres.fibre(c.fibre_m).elements();
    // The last placement's pins: a point placed again at the same configuration stays.
    PointState l{c.element_l, c.zeta_l, c.pinned_l && moves_l(c.motion)};
    PointState m{c.element_m, c.zeta_m, c.pinned_m && moves_m(c.motion)};
    bool move_l = moves_l(c.motion);
    bool move_m = moves_m(c.motion);
    if (!solve_contact_point<Element>(l, m, move_l, move_m, nl, nm, jet_l, jet_m, translation)
        && move_l && move_m) {
        l = {c.element_l, c.zeta_l, false};
        m = {c.element_m, c.zeta_m, false};
        move_l = false;
        solve_contact_point<Element>(l, m, false, true, nl, nm, jet_l, jet_m, translation);
    }
    const bool moved = l.element != c.element_l || m.element != c.element_m;
    c.element_l = l.element;
    c.zeta_l = l.zeta;
    c.element_m = m.element;
    c.zeta_m = m.zeta;
    c.pinned_l = !move_l || l.pinned;
    c.pinned_m = !move_m || m.pinned;
    auto at_junction = [&](const PointState& p, std::size_t f, int elements) {
        return p.pinned
               && ((p.element == 0 && p.zeta <= -1 && m_detector.periodic_junction(f, false))
                   || (p.element == elements - 1 && p.zeta >= 1
                       && m_detector.periodic_junction(f, true)));
    };
    c.beyond =
        (move_l && at_junction(l, c.fibre_l, nl)) || (move_m && at_junction(m, c.fibre_m, nm));
    c.s_l = abscissa(c.fibre_l, l.element, l.zeta);
    c.s_m = abscissa(c.fibre_m, m.element, m.zeta);
    // The normal along the centre difference at the contact point (normal to both section
    // directors at a crossing, to m's at a projection), oriented like the present one.
    const SectionJet<Element> a = jet_l(l.element, l.zeta);
    const SectionJet<Element> b = jet_m(m.element, m.zeta);
    const Vec3<double> g = a.x0 - b.x0 - translation;
    if (g.norm() > 1e-6 * m_fibres.fibre(c.fibre_l).radius()) {
        c.normal = (g.dot(c.normal) < 0 ? -1.0 : 1.0) * g.normalized();
    }
    const double soft = m_settings.support_softening;
    c.xi_l = support_point(a, m_fibres.fibre(c.fibre_l).radius(), c.normal, 1.0, soft);
    c.xi_m = support_point(b, m_fibres.fibre(c.fibre_m).radius(), c.normal, -1.0, soft);
    return moved;
}

template<
    beam::BeamElement Element,
    NormalLaw NL,
    FrictionLaw FL,
    search::BroadPhase Broad,
    class Detect>
    requires Detector<Detect, Element>
bool FibreContact<Element, NL, FL, Broad, Detect>::element_response(
    const Vector& q,
    const geometry::PeriodicCell& cell,
    const geometry::PeriodicCell& cell_n,
    std::size_t i,
    bool matrix,
    ElementVector& fe,
    ElementMatrix& ke) const {
    const auto& c = m_elements[i];
    if (c.motion != PointMotion::fixed) {
        return moving_response(q, cell, cell_n, i, matrix, fe, ke);
    }
    const auto& [cl, cm] = m_coefficients[i];
    const KernelResult r = contact_kernel(
        m_normal, m_friction, c.kc, c.weight, c.normal, relative_position(q, cell, c, cl, cm),
        c.d_n, c.e_n, matrix);
    if (!contributes(r, matrix)) {
        return false;
    }
    Eigen::Matrix<double, 2 * n3, 1> coef;
    coef << cl, -cm;
    scatter(coef, r, matrix, fe, ke);
    return true;
}

template<
    beam::BeamElement Element,
    NormalLaw NL,
    FrictionLaw FL,
    search::BroadPhase Broad,
    class Detect>
    requires Detector<Detect, Element>
bool FibreContact<Element, NL, FL, Broad, Detect>::moving_response(
    const Vector& q,
    const geometry::PeriodicCell& cell,
    const geometry::PeriodicCell& cell_n,
    std::size_t i,
    bool matrix,
    ElementVector& fe,
    ElementMatrix& ke) const {
    const auto& c = m_elements[i];
    if (c.beyond) {
        return false;
    }
    const MovingJets j = moving_jets(q, cell, cell_n, c);
    const auto& [a, b, an, bn, d, d_n] = j;
    const Vec3<double> translation = cell.translation(c.shift);
    const KernelResult r =
        contact_kernel(m_normal, m_friction, c.kc, c.weight, c.normal, d, d_n, c.e_n, matrix);
    if (!contributes(r, matrix)) {
        return false;
    }
    const auto& [cl, cm] = m_coefficients[i];
    Eigen::Matrix<double, 2 * n3, 1> coef;
    coef << cl, -cm;
    scatter(coef, r, matrix, fe, ke);
    if (!matrix) {
        return true;
    }
    Eigen::Matrix<double, 3, dofs> dn;
    const auto p = point_sensitivity<Element>(
        a, b, translation, !c.pinned_l, !c.pinned_m, c.normal, m_fibres.fibre(c.fibre_l).radius(),
        m_fibres.fibre(c.fibre_m).radius(), &dn, m_settings.support_softening);
    const Eigen::Matrix<double, 3, 6> g3 =
        r.k3 * particle_derivative(a, b, c.xi_l, c.xi_m)
        - r.k3_slip * particle_derivative(an, bn, c.xi_l, c.xi_m);
    const Eigen::Matrix<double, 3, dofs> gp = g3 * p + r.k3_normal * dn;
    for (int k = 0; k < 2 * n3; ++k) {
        ke.template middleRows<3>(3 * k) += coef[k] * gp;
    }
    ke.noalias() += coefficient_derivative(a, b, c.xi_l, c.xi_m, r.f3) * p;
    return true;
}

template<
    beam::BeamElement Element,
    NormalLaw NL,
    FrictionLaw FL,
    search::BroadPhase Broad,
    class Detect>
    requires Detector<Detect, Element>
void FibreContact<Element, NL, FL, Broad, Detect>::update_responses(
    const Vector& q, double lambda) {
    const geometry::PeriodicCell cell = m_cell(lambda);
    const geometry::PeriodicCell cell_n = m_cell(m_lambda_n);
    parallel::for_each(
        static_cast<Index>(m_elements.size()),
        [&](Index k) {
            const auto i = static_cast<std::size_t>(k);
            auto& c = m_elements[i];
            if (c.motion != PointMotion::fixed) {
                const MovingJets j = moving_jets(q, cell, cell_n, c);
                c.d = j.d;
                c.d_n = j.d_n;
            } else {
                const auto& [cl, cm] = m_coefficients[i];
                c.d = relative_position(q, cell, c, cl, cm);
            }
            if (c.beyond) {
                KernelResult none;
                none.penetration = -c.normal.dot(c.d);
                c.take(none);
                return;
            }
            c.take(contact_kernel(
                m_normal, m_friction, c.kc, c.weight, c.normal, c.d, c.d_n, c.e_n, false));
        },
        parallel_items);
}

} // namespace tangle::contact
