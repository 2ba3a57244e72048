#pragma once
/// @file
/// @brief FibreContact: the potential of the normal reactions (energy()), the history (commit,
/// revert, the friction history recovered on the material, the penalty a new zone inherits),
/// the state I/O of checkpoints and the contact motion of an increment.

#include <tangle/contact/fibre_contact.hpp>

namespace tangle::contact {

template<
    beam::BeamElement Element,
    NormalLaw NL,
    FrictionLaw FL,
    search::BroadPhase Broad,
    class Detect>
    requires Detector<Detect, Element>
double FibreContact<Element, NL, FL, Broad, Detect>::energy(const Vector& q, double lambda) const {
    const geometry::PeriodicCell cell = m_cell(lambda);
    double e = 0;
    for (std::size_t i = 0; i < m_elements.size(); ++i) {
        const auto& c = m_elements[i];
        if (c.beyond) {
            continue;
        }
        const auto& [cl, cm] = m_coefficients[i];
        e +=
            c.weight * c.kc * m_normal.energy(-c.normal.dot(relative_position(q, cell, c, cl, cm)));
    }
    return e;
}

template<
    beam::BeamElement Element,
    NormalLaw NL,
    FrictionLaw FL,
    search::BroadPhase Broad,
    class Detect>
    requires Detector<Detect, Element>
void FibreContact<Element, NL, FL, Broad, Detect>::commit(const Vector& q, double lambda) {
    const geometry::PeriodicCell cell = m_cell(lambda);
    m_history.clear();
    for (std::size_t i = 0; i < m_elements.size(); ++i) {
        auto& c = m_elements[i];
        const auto& [cl, cm] = m_coefficients[i];
        const Vec3<double> d = relative_position(q, cell, c, cl, cm);
        if (c.motion != PointMotion::fixed && m_has_commit) {
            c.d_n = relative_position(m_q_n, m_cell(m_lambda_n), c, cl, cm);
        }
        const KernelResult r =
            contact_kernel(m_normal, m_friction, c.kc, c.weight, c.normal, d, c.d_n, c.e_n, false);
        const bool loaded = r.normal_force > 0 && !c.beyond;
        if (loaded) {
            account_friction(r, c.t_n, c.weight, c.normal, d, c.d_n);
        }
        if (!c.beyond) {
            this->account_penalty(
                c.weight, c.kc, m_zones[static_cast<std::size_t>(c.zone)].kc_n, -c.normal.dot(d));
        }
        c.d_n = d;
        c.e_n = loaded ? r.slip : Vec3<double>::Zero();
        c.t_n = loaded ? r.traction : Vec3<double>::Zero();
        if (loaded) {
            m_history.push_back({c.fibre_l, c.fibre_m, c.shift, c.s_l, c.s_m, c.e_n, c.t_n});
        }
    }
    std::sort(m_history.begin(), m_history.end(), [](const auto& x, const auto& y) {
        return std::tie(x.fl, x.fm, x.shift, x.s_l) < std::tie(y.fl, y.fm, y.shift, y.s_l);
    });
    for (auto& z : m_zones) {
        z.kc_n = z.kc;
    }
    m_q_n = q;
    m_lambda_n = lambda;
    m_committed_zones = m_zones;
    m_committed_elements = m_elements;
    m_committed_detection = m_detector.history();
    m_has_commit = true;
    m_fresh = true;
}

template<
    beam::BeamElement Element,
    NormalLaw NL,
    FrictionLaw FL,
    search::BroadPhase Broad,
    class Detect>
    requires Detector<Detect, Element>
void FibreContact<Element, NL, FL, Broad, Detect>::revert() {
    // The detector's memory too: a retry detects from the committed state as a run resumed
    // from its checkpoint does, not with the grids and normals of the failed attempt (seed
    // 5 stopped at 88.8 % where its resume from the checkpoint of that increment went on).
    m_detector.set_history(m_committed_detection);
    m_zones = m_committed_zones;
    m_elements.clear();
    m_coefficients.clear();
    m_pattern_dirty = true;
    m_fresh = true;
}

template<
    beam::BeamElement Element,
    NormalLaw NL,
    FrictionLaw FL,
    search::BroadPhase Broad,
    class Detect>
    requires Detector<Detect, Element>
void FibreContact<Element, NL, FL, Broad, Detect>::save_state(std::ostream& out) const {
    require(m_has_commit, "FibreContact::save_state: committed state", "none", "a commit");
    const auto flags = out.flags();
    out << std::hexfloat;
    io::write_section(out, "fibre_contact");
    out << m_history.size() << ' ' << m_committed_zones.size() << ' ' << m_lambda_n << ' '
        << m_friction_dissipation << ' ' << m_penalty_work << '\n';
    for (const auto& h : m_history) {
        out << h.fl << ' ' << h.fm << ' ' << h.shift[0] << ' ' << h.shift[1] << ' ' << h.shift[2]
            << ' ' << h.s_l << ' ' << h.s_m << ' ' << h.e[0] << ' ' << h.e[1] << ' ' << h.e[2]
            << ' ' << h.t[0] << ' ' << h.t[1] << ' ' << h.t[2] << '\n';
    }
    for (const auto& z : m_committed_zones) {
        out << z.fibre_l << ' ' << z.fibre_m << ' ' << z.shift[0] << ' ' << z.shift[1] << ' '
            << z.shift[2] << ' ' << z.a_l << ' ' << z.b_l << ' ' << z.a_m << ' ' << z.b_m << ' '
            << z.kc << ' ' << z.target << ' ' << z.max_penetration << '\n';
    }
    io::write_vector(out, m_q_n);
    // The committed contact elements: the next refresh keeps their particles (keep_reach).
    out << "elements " << m_committed_elements.size() << '\n';
    for (const auto& c : m_committed_elements) {
        out << c.fibre_l << ' ' << c.fibre_m << ' ' << c.shift[0] << ' ' << c.shift[1] << ' '
            << c.shift[2] << ' ' << c.zone << ' ' << c.element_l << ' ' << c.element_m << ' '
            << static_cast<int>(c.rule) << ' ' << static_cast<int>(c.motion) << ' '
            << static_cast<int>(c.patch);
        for (const double v :
             {c.zeta_l,  c.zeta_m,  c.s_l,       c.s_m,       c.xi_l[0],   c.xi_l[1],
              c.xi_m[0], c.xi_m[1], c.normal[0], c.normal[1], c.normal[2], c.weight,
              c.step,    c.kc,      c.d_n[0],    c.d_n[1],    c.d_n[2],    c.e_n[0],
              c.e_n[1],  c.e_n[2],  c.t_n[0],    c.t_n[1],    c.t_n[2],    c.normal_force}) {
            out << ' ' << v;
        }
        out << '\n';
    }
    out.flags(flags);
}

template<
    beam::BeamElement Element,
    NormalLaw NL,
    FrictionLaw FL,
    search::BroadPhase Broad,
    class Detect>
    requires Detector<Detect, Element>
void FibreContact<Element, NL, FL, Broad, Detect>::load_state(std::istream& in) {
    io::read_section(in, "fibre_contact", "FibreContact::load_state");
    std::size_t nh = 0;
    std::size_t nz = 0;
    in >> nh >> nz;
    m_lambda_n = io::read_double(in);
    m_friction_dissipation = io::read_double(in);
    m_penalty_work = io::read_double(in);
    require(static_cast<bool>(in), "FibreContact::load_state: counts", "unreadable", "two counts");
    m_history.resize(nh);
    for (auto& h : m_history) {
        in >> h.fl >> h.fm >> h.shift[0] >> h.shift[1] >> h.shift[2];
        h.s_l = io::read_double(in);
        h.s_m = io::read_double(in);
        for (int k = 0; k < 3; ++k) {
            h.e[k] = io::read_double(in);
        }
        for (int k = 0; k < 3; ++k) {
            h.t[k] = io::read_double(in);
        }
    }
    m_committed_zones.resize(nz);
    for (auto& z : m_committed_zones) {
        in >> z.fibre_l >> z.fibre_m >> z.shift[0] >> z.shift[1] >> z.shift[2];
        for (double* v : {&z.a_l, &z.b_l, &z.a_m, &z.b_m, &z.kc, &z.target, &z.max_penetration}) {
            *v = io::read_double(in);
        }
        z.kc_n = z.kc;
    }
    m_q_n = io::read_vector(in);
    std::size_t ne = 0;
    std::string tag;
    in >> tag >> ne;
    require(
        static_cast<bool>(in) && tag == "elements", "FibreContact::load_state: elements", tag,
        "the committed contact elements");
    m_committed_elements.assign(ne, ContactElementState{});
    for (auto& c : m_committed_elements) {
        int rule = 0;
        int motion = 0;
        int patch = 0;
        in >> c.fibre_l >> c.fibre_m >> c.shift[0] >> c.shift[1] >> c.shift[2] >> c.zone
            >> c.element_l >> c.element_m >> rule >> motion >> patch;
        c.patch = patch != 0;
        c.rule = static_cast<NormalRule>(rule);
        c.motion = static_cast<PointMotion>(motion);
        for (double* v :
             {&c.zeta_l,  &c.zeta_m,  &c.s_l,       &c.s_m,       &c.xi_l[0],   &c.xi_l[1],
              &c.xi_m[0], &c.xi_m[1], &c.normal[0], &c.normal[1], &c.normal[2], &c.weight,
              &c.step,    &c.kc,      &c.d_n[0],    &c.d_n[1],    &c.d_n[2],    &c.e_n[0],
              &c.e_n[1],  &c.e_n[2],  &c.t_n[0],    &c.t_n[1],    &c.t_n[2],    &c.normal_force}) {
            *v = io::read_double(in);
        }
    }
    require(static_cast<bool>(in), "FibreContact::load_state: data", "truncated", "complete");
    revert();
    // As right after the commit: the committed elements are the ones the next refresh keeps.
    m_elements = m_committed_elements;
    for (const auto& c : m_elements) {
        m_coefficients.emplace_back(coefficients(c.zeta_l, c.xi_l), coefficients(c.zeta_m, c.xi_m));
    }
    m_has_commit = true;
}

template<
    beam::BeamElement Element,
    NormalLaw NL,
    FrictionLaw FL,
    search::BroadPhase Broad,
    class Detect>
    requires Detector<Detect, Element>
std::pair<Vec3<double>, Vec3<double>>
FibreContact<Element, NL, FL, Broad, Detect>::recovered_slip(const ContactElementState& c) const {
    const HistoryRecord lo{c.fibre_l, c.fibre_m, c.shift, -1e300, 0, {}, {}};
    auto it =
        std::lower_bound(m_history.begin(), m_history.end(), lo, [](const auto& x, const auto& y) {
            return std::tie(x.fl, x.fm, x.shift, x.s_l) < std::tie(y.fl, y.fm, y.shift, y.s_l);
        });
    const double reach = m_settings.history_reach * c.step;
    double best = std::numeric_limits<double>::infinity();
    const HistoryRecord* nearest = nullptr;
    for (; it != m_history.end() && it->fl == c.fibre_l && it->fm == c.fibre_m
           && it->shift == c.shift;
         ++it) {
        const double dist = std::abs(it->s_l - c.s_l) + std::abs(it->s_m - c.s_m);
        if (dist < best) {
            best = dist;
            nearest = &*it;
        }
    }
    if (nearest == nullptr || !(best <= reach)) {
        return {Vec3<double>::Zero(), Vec3<double>::Zero()};
    }
    return {nearest->e, nearest->t};
}

template<
    beam::BeamElement Element,
    NormalLaw NL,
    FrictionLaw FL,
    search::BroadPhase Broad,
    class Detect>
    requires Detector<Detect, Element>
ContactMotion FibreContact<Element, NL, FL, Broad, Detect>::contact_motion() const {
    ContactMotion m;
    using Key = std::tuple<std::size_t, std::size_t, int, int, int>;
    auto key = [](const ContactElementState& c) {
        return Key{c.fibre_l, c.fibre_m, c.shift[0], c.shift[1], c.shift[2]};
    };
    auto loads = [&](const std::vector<ContactElementState>& elements, double& total) {
        std::vector<std::pair<Key, double>> out;
        for (const auto& c : elements) {
            if (c.normal_force > 0 && !c.beyond) {
                out.emplace_back(key(c), c.weight * c.normal_force);
                total += c.weight * c.normal_force;
            }
        }
        std::sort(out.begin(), out.end());
        std::vector<std::pair<Key, double>> merged;
        for (const auto& [k, f] : out) {
            if (!merged.empty() && merged.back().first == k) {
                merged.back().second += f;
            } else {
                merged.emplace_back(k, f);
            }
        }
        return merged;
    };
    for (const auto& c : m_elements) {
        if (c.normal_force > 0 && !c.beyond && c.step > 0) {
            const Vec3<double> dd = c.d - c.d_n;
            const Vec3<double> t = dd - dd.dot(c.normal) * c.normal;
            m.slide = std::max(m.slide, t.norm() / c.step);
        }
    }
    if (!m_has_commit) {
        return m;
    }
    double now_total = 0;
    double then_total = 0;
    const auto now = loads(m_elements, now_total);
    const auto then = loads(m_committed_elements, then_total);
    double changed = 0;
    std::size_t i = 0;
    std::size_t j = 0;
    while (i < now.size() || j < then.size()) {
        if (j == then.size() || (i < now.size() && now[i].first < then[j].first)) {
            changed += now[i++].second;
        } else if (i == now.size() || then[j].first < now[i].first) {
            changed += then[j++].second;
        } else {
            ++i;
            ++j;
        }
    }
    const double total = std::max(now_total, then_total);
    m.changed = total > 0 ? changed / total : 0.0;
    return m;
}

template<
    beam::BeamElement Element,
    NormalLaw NL,
    FrictionLaw FL,
    search::BroadPhase Broad,
    class Detect>
    requires Detector<Detect, Element>
void FibreContact<Element, NL, FL, Broad, Detect>::inherit_penalty(ZoneState& z) const {
    const double pad =
        2 * std::max(m_fibres.fibre(z.fibre_l).radius(), m_fibres.fibre(z.fibre_m).radius());
    double kc = 0;
    double kc_n = 0;
    for (const auto& o : m_zones) {
        if (o.fibre_l == z.fibre_l && o.fibre_m == z.fibre_m && o.shift == z.shift
            && o.a_l <= z.b_l + pad && z.a_l <= o.b_l + pad && o.a_m <= z.b_m + pad
            && z.a_m <= o.b_m + pad) {
            kc = std::max(kc, o.kc);
            kc_n = std::max(kc_n, o.kc_n);
        }
    }
    z.kc = kc > 0 ? kc : m_settings.penalty;
    z.kc_n = kc > 0 ? kc_n : m_settings.penalty;
}

} // namespace tangle::contact
