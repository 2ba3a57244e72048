#pragma once
/// @file
/// @brief Contact-friction of fibres against rigid planes (the faces of a sample, a table),
/// with the same laws, adaptive penalty and material friction history as between fibres.

#include <tangle/assembly/concepts.hpp>
#include <tangle/assembly/elastic_fibres.hpp>
#include <tangle/assembly/sparse_system.hpp>
#include <tangle/beam/concepts.hpp>
#include <tangle/contact/contact_detector.hpp>
#include <tangle/contact/contact_kernel.hpp>
#include <tangle/contact/contact_point.hpp>
#include <tangle/contact/contact_term.hpp>
#include <tangle/contact/fibre_contact.hpp>
#include <tangle/contact/laws/concepts.hpp>
#include <tangle/contact/particle.hpp>
#include <tangle/contact/rigid_plane.hpp>
#include <tangle/core/error.hpp>
#include <tangle/core/types.hpp>
#include <tangle/io/checkpoint.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <istream>
#include <limits>
#include <numeric>
#include <ostream>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

namespace tangle::contact {

/// Fibres against rigid planes, an assembly term with the contact levels of
/// solver::solve_contact_step. A zone is one (plane, fibre) pair, with its own adaptive kc;
/// the friction history is kept against (plane, fibre, material abscissa). The gap is
/// d . n with d = x_particle - plane point; the friction slip is the particle's tangential
/// motion relative to the plane.
///
/// State and threads: prepare(q, lambda) (called by the model before every assembly) places the
/// particles and computes every element's response at q, which the observers report; add_to()
/// and energy() only read the term, their scratch is local, so concurrent calls on one term
/// (into distinct systems) are safe. prepare(), the contact levels, commit(), revert() and the
/// state I/O modify the term: one thread at a time, none of them during add_to().
template<
    beam::BeamElement Element,
    NormalLaw NL = RegularizedPenalty,
    FrictionLaw FL = RegularizedCoulomb>
class PlaneContact : public ContactTerm<Element, NL, FL, PlaneElementState> {
    using Base = ContactTerm<Element, NL, FL, PlaneElementState>;
    using Base::account_friction;
    using Base::m_blocks;
    using Base::m_elements;
    using Base::m_fibres;
    using Base::m_friction;
    using Base::m_friction_dissipation;
    using Base::m_has_commit;
    using Base::m_lambda_n;
    using Base::m_normal;
    using Base::m_pattern_dirty;
    using Base::m_penalty_work;
    using Base::m_q_n;
    using Base::m_settings;

  public:
    using Base::symmetric;

    static constexpr assembly::Roles roles =
        assembly::Role::history | assembly::Role::dynamic_pattern | assembly::Role::configuration
        | assembly::Role::force_scale | assembly::Role::contact_levels;

    using P = Particle<Element>;

    PlaneContact(
        assembly::ElasticFibres<Element> fibres,
        std::vector<RigidPlane> planes,
        NL normal_law,
        FL friction_law,
        ContactSettings settings,
        PlaneContactSettings where = {})
        : Base(
            "PlaneContact",
            std::move(fibres),
            std::move(normal_law),
            std::move(friction_law),
            settings),
          m_planes(std::move(planes)), m_where(where), m_reference(m_fibres.reference()) {
        require(
            where.points_per_element >= 1, "PlaneContact: points per element",
            where.points_per_element, ">= 1");
        require(where.margin >= 0, "PlaneContact: margin", where.margin, ">= 0");
        for (auto& p : m_planes) {
            require_all_finite("PlaneContact: plane origin", p.origin);
            require_all_finite("PlaneContact: plane velocity", p.velocity);
            if (p.motion) {
                require_all_finite("PlaneContact: plane motion at lambda = 0", p.motion(0.0));
                require_all_finite("PlaneContact: plane motion at lambda = 1", p.motion(1.0));
            }
            require(
                p.normal.norm() > 0 && std::isfinite(p.normal.norm()),
                "PlaneContact: |plane normal|", p.normal.norm(), "a finite length > 0");
            p.normal.normalize();
        }
        m_zone_kc.assign(m_planes.size() * m_fibres.fibres(), settings.penalty);
        m_committed_kc = m_zone_kc;
        m_zone_max.assign(m_zone_kc.size(), 0.0);
    }

    /// No contact points on fibre f within arc length `length` of its start (at_start) or end
    /// on plane p: a fibre end held on a face has its centre on the plane.
    void exclude_end(std::size_t p, std::size_t f, bool at_start, double length) {
        require(
            p < m_planes.size() && f < m_fibres.fibres(), "PlaneContact::exclude_end: plane", p,
            "an existing plane and fibre");
        const double l = m_fibres.fibre(f).length();
        exclude_range(p, f, at_start ? -1.0 : l - length, at_start ? length : l + 1.0);
    }

    /// The end of fibre @p previous continues as the start of fibre @p next (a junction of a
    /// periodic line): neither end section is a contact point (refresh_elements()).
    void join_ends(std::size_t previous, std::size_t next) {
        require(
            previous < m_fibres.fibres() && next < m_fibres.fibres(),
            "PlaneContact::join_ends: fibres", tangle::detail::concat(previous, ", ", next),
            tangle::detail::concat("fibres below ", m_fibres.fibres()));
        m_joined.resize(m_fibres.fibres(), {false, false});
        m_joined[previous][1] = true;
        m_joined[next][0] = true;
    }

    /// No contact points on fibre f with material abscissa in (s0, s1) on plane p.
    void exclude_range(std::size_t p, std::size_t f, double s0, double s1) {
        require(
            p < m_planes.size() && f < m_fibres.fibres(), "PlaneContact::exclude_range: plane", p,
            "an existing plane and fibre");
        require(s0 <= s1, "PlaneContact::exclude_range: range start", s0, "<= its end");
        m_exclusions.push_back({p, f, s0, s1});
    }

    void declare(assembly::SparseSystem& sys) {
        m_blocks.clear();
        std::array<Index, Element::dofs> d{};
        for (const auto& c : m_elements) {
            std::iota(d.begin(), d.end(), m_fibres.dof(c.fibre, Element::order * c.element, 0));
            m_blocks.push_back(sys.add_block(d));
        }
        m_pattern_dirty = false;
    }

    /// The state of the elements at q, before an assembly at q (assembly::ConfigurationTerm:
    /// called by the model before every assembly): with follow_section, every particle moved to
    /// the point of its section facing the plane; then the response of every element
    /// (penetration, normal force, friction traction and slip), which the observers report.
    void prepare(const Vector& q, double lambda) {
        if (m_where.follow_section) {
            for (auto& c : m_elements) {
                place_particle(q, c);
            }
        }
        for (auto& c : m_elements) {
            const KernelResult r = response(q, lambda, c, P::coefficients(c.zeta, c.xi), false);
            c.penetration = r.penetration;
            c.normal_force = r.normal_force;
            c.traction = r.traction;
            c.slip = r.slip;
            c.sliding = r.sliding;
        }
    }

    /// Residual and tangent of the elements as placed by the last prepare() (at the same q);
    /// the term itself is left untouched.
    void add_to(const Vector& q, double lambda, assembly::SparseSystem& sys) const {
        const bool matrix = sys.wants_matrix();
        Eigen::Matrix<double, Element::dofs, 1> fe;
        Eigen::Matrix<double, Element::dofs, Element::dofs> ke;
        for (std::size_t i = 0; i < m_elements.size(); ++i) {
            const auto& c = m_elements[i];
            const auto co = P::coefficients(c.zeta, c.xi);
            const KernelResult r = response(q, lambda, c, co, matrix);
            if (!contributes(r, matrix)) {
                continue;
            }
            scatter(co, r, matrix, fe, ke);
            if (matrix && c.facing) {
                add_particle_derivative(q, c, co, r, ke);
            }
            if (matrix) {
                sys.add(m_blocks[i], fe, ke);
            } else {
                sys.add_vector(m_blocks[i], fe);
            }
        }
    }

    double energy(const Vector& q, double lambda) const {
        double e = 0;
        for (const auto& c : m_elements) {
            const Vec3<double> d = relative_position(q, lambda, c, P::coefficients(c.zeta, c.xi));
            e += c.weight * c.kc * m_normal.energy(-m_planes[c.plane].normal.dot(d));
        }
        return e;
    }

    void commit(const Vector& q, double lambda) {
        m_history.clear();
        for (auto& c : m_elements) {
            const auto co = P::coefficients(c.zeta, c.xi);
            const Vec3<double> d = relative_position(q, lambda, c, co);
            const Vec3<double>& normal = m_planes[c.plane].normal;
            const KernelResult r = contact_kernel(
                m_normal, m_friction, c.kc, c.weight, normal, d, c.d_n, c.e_n, false);
            account_friction(r, c.t_n, c.weight, normal, d, c.d_n);
            if (m_has_commit) {
                this->account_penalty(
                    c.weight, c.kc, m_committed_kc[static_cast<std::size_t>(c.zone)],
                    -normal.dot(d));
            }
            c.d_n = d;
            c.e_n = r.normal_force > 0 ? r.slip : Vec3<double>::Zero();
            c.t_n = r.normal_force > 0 ? r.traction : Vec3<double>::Zero();
            if (r.normal_force > 0) {
                m_history.push_back({c.plane, c.fibre, c.s, c.e_n, c.t_n});
            }
        }
        std::sort(m_history.begin(), m_history.end(), [](const auto& x, const auto& y) {
            return std::tie(x.plane, x.fibre, x.s) < std::tie(y.plane, y.fibre, y.s);
        });
        m_q_n = q;
        m_lambda_n = lambda;
        m_committed_kc = m_zone_kc;
        m_has_commit = true;
    }

    /// Writes the committed history (friction records, penalties, committed configuration) to a
    /// checkpoint, every number exact (hexadecimal floating point).
    void save_state(std::ostream& out) const {
        require(m_has_commit, "PlaneContact::save_state: committed state", "none", "a commit");
        const auto flags = out.flags();
        out << std::hexfloat;
        io::write_section(out, "plane_contact");
        out << m_history.size() << ' ' << m_committed_kc.size() << ' ' << m_lambda_n << ' '
            << m_friction_dissipation << ' ' << m_penalty_work << '\n';
        for (const auto& h : m_history) {
            out << h.plane << ' ' << h.fibre << ' ' << h.s << ' ' << h.e[0] << ' ' << h.e[1] << ' '
                << h.e[2] << ' ' << h.t[0] << ' ' << h.t[1] << ' ' << h.t[2] << '\n';
        }
        for (const double kc : m_committed_kc) {
            out << kc << '\n';
        }
        io::write_vector(out, m_q_n);
        out.flags(flags);
    }

    /// Restores what save_state() wrote.
    void load_state(std::istream& in) {
        io::read_section(in, "plane_contact", "PlaneContact::load_state");
        std::size_t nh = 0;
        std::size_t nk = 0;
        in >> nh >> nk;
        m_lambda_n = io::read_double(in);
        m_friction_dissipation = io::read_double(in);
        m_penalty_work = io::read_double(in);
        require(
            static_cast<bool>(in) && nk == m_zone_kc.size(), "PlaneContact::load_state: zones", nk,
            tangle::detail::concat(m_zone_kc.size(), " (the same planes and fibres)"));
        m_history.resize(nh);
        for (auto& h : m_history) {
            in >> h.plane >> h.fibre;
            h.s = io::read_double(in);
            for (int k = 0; k < 3; ++k) {
                h.e[k] = io::read_double(in);
            }
            for (int k = 0; k < 3; ++k) {
                h.t[k] = io::read_double(in);
            }
        }
        for (double& kc : m_committed_kc) {
            kc = io::read_double(in);
        }
        m_q_n = io::read_vector(in);
        require(static_cast<bool>(in), "PlaneContact::load_state: data", "truncated", "complete");
        revert();
        m_has_commit = true;
    }

    void revert() {
        m_zone_kc = m_committed_kc;
        m_elements.clear();
        m_pattern_dirty = true;
    }

    /// Loop A: contact points of every element whose centre is within r (1 + margin) of a
    /// plane (or beyond it): the midpoints of the element's equal parts, each standing for a
    /// part, and the fibre's two end sections, each standing for half a part, on the planes
    /// their reference centre is not on (an end held on a face has its centre on it; an end
    /// that slides along one wall into another meets the other with its end section).
    void refresh_elements(const Vector& q, double lambda);

    /// Plane normals are fixed: nothing turns.
    double refresh_normals(const Vector& /*q*/, double /*lambda*/) noexcept { return 0.0; }

    int adapt_penalty(const Vector& q, double lambda) {
        std::fill(m_zone_max.begin(), m_zone_max.end(), 0.0);
        for (auto& c : m_elements) {
            c.penetration = -m_planes[c.plane].normal.dot(
                relative_position(q, lambda, c, P::coefficients(c.zeta, c.xi)));
            auto& m = m_zone_max[static_cast<std::size_t>(c.zone)];
            m = std::max(m, c.penetration);
        }
        if (!m_settings.adaptive) {
            return 0;
        }
        int raised = 0;
        const double kc_max = m_settings.penalty * m_settings.max_penalty_factor;
        for (std::size_t z = 0; z < m_zone_kc.size(); ++z) {
            const double kc = raised_penalty(
                m_normal, m_zone_kc[z], m_zone_max[z],
                m_settings.penetration_target * zone_radius(z), m_settings.adapt_goal, kc_max);
            raised += kc != m_zone_kc[z] ? 1 : 0;
            m_zone_kc[z] = kc;
        }
        for (auto& c : m_elements) {
            c.kc = m_zone_kc[static_cast<std::size_t>(c.zone)];
        }
        return raised;
    }

    const std::vector<RigidPlane>& planes() const noexcept { return m_planes; }

    /// Total force the fibres exert on plane p at the last assembly (the load on a face).
    Vec3<double> force_on_plane(std::size_t p) const {
        Vec3<double> f = Vec3<double>::Zero();
        for (const auto& c : m_elements) {
            if (c.plane == p) {
                f -= c.weight * (c.normal_force * m_planes[p].normal - c.traction);
            }
        }
        return f;
    }

    /// Largest penetration of the last assembly over its target.
    double penetration_ratio() const {
        double r = 0;
        for (const auto& c : m_elements) {
            r = std::max(
                r,
                c.penetration / (m_settings.penetration_target * m_fibres.fibre(c.fibre).radius()));
        }
        return r;
    }

  private:
    struct Exclusion {
        std::size_t plane, fibre;
        double s0, s1;
    };
    std::vector<Exclusion> m_exclusions;

    struct HistoryRecord {
        std::size_t plane, fibre;
        double s;
        Vec3<double> e;
        Vec3<double> t; ///< the traction there
    };

    bool excluded(std::size_t p, std::size_t f, double s) const {
        for (const auto& x : m_exclusions) {
            if (x.plane == p && x.fibre == f && s > x.s0 && s < x.s1) {
                return true;
            }
        }
        return false;
    }

    double zone_radius(std::size_t z) const {
        return m_fibres.fibre(z % m_fibres.fibres()).radius();
    }

    /// The contact kernel of element c at q. The fibre plays l and the plane m: d = x - plane
    /// point, force on the fibre -f3.
    KernelResult response(
        const Vector& q,
        double lambda,
        const PlaneElementState& c,
        const typename P::Coefficients& co,
        bool matrix) const {
        return contact_kernel(
            m_normal, m_friction, c.kc, c.weight, m_planes[c.plane].normal,
            relative_position(q, lambda, c, co), c.d_n, c.e_n, matrix);
    }

    Vec3<double> relative_position(
        const Vector& q,
        double lambda,
        const PlaneElementState& c,
        const typename P::Coefficients& co) const {
        const auto& pl = m_planes[c.plane];
        return P::position(m_fibres.element_vector(q, c.fibre, c.element), co) - pl.point(lambda)
               + c.offset * pl.normal;
    }

    /// Section coordinates of the point of the deformed outline {x0 + G xi, |xi| = r} that
    /// minimises n . x: xi = -r G^T n / |G^T n|, softened towards the centre within
    /// ContactSettings::support_softening of a section parallel to the plane (support_scale()).
    /// Unsoftened, false (xi untouched) for a section parallel to the plane (the fibre normal to
    /// it), which has no such point.
    bool facing_point(
        const Vec3<double>& g1,
        const Vec3<double>& g2,
        double r,
        const Vec3<double>& n,
        Eigen::Vector2d& xi) const {
        const Eigen::Vector2d w(-g1.dot(n), -g2.dot(n));
        const double soft = m_settings.support_softening;
        if (soft == 0 && !(w.norm() > 1e-6 * std::sqrt(g1.squaredNorm() + g2.squaredNorm()))) {
            return false;
        }
        xi = r * w / support_scale(w.norm(), soft);
        return true;
    }

    /// The initial penetration left free (the depth of the reference section's point facing
    /// the plane, the particle c.xi where the reference section has none) and the particle's
    /// position at the last commit, for the particle c.xi.
    void set_offset_and_start(PlaneElementState& c, const typename P::Coefficients& co) const {
        if (m_where.initial_penetration_free) {
            const auto& pl = m_planes[c.plane];
            const auto& el = m_fibres.fibre(c.fibre).element(c.element);
            const auto qr = m_fibres.element_vector(m_reference, c.fibre, c.element);
            Eigen::Vector2d xi = c.xi;
            facing_point(
                el.section_vector(qr, c.zeta, 1), el.section_vector(qr, c.zeta, 2),
                m_fibres.fibre(c.fibre).radius(), pl.normal, xi);
            const Vec3<double> x_ref = P::position(qr, P::coefficients(c.zeta, xi));
            c.offset = std::max(0.0, -pl.normal.dot(x_ref - pl.point(0.0)));
        }
        c.d_n = relative_position(m_q_n, m_lambda_n, c, co);
    }

    /// Moves the particle of c to the point of its section facing the plane at q.
    void place_particle(const Vector& q, PlaneElementState& c) const {
        const auto& el = m_fibres.fibre(c.fibre).element(c.element);
        const auto qe = m_fibres.element_vector(q, c.fibre, c.element);
        c.facing = facing_point(
            el.section_vector(qe, c.zeta, 1), el.section_vector(qe, c.zeta, 2),
            m_fibres.fibre(c.fibre).radius(), m_planes[c.plane].normal, c.xi);
        if (c.facing) {
            set_offset_and_start(c, P::coefficients(c.zeta, c.xi));
        } // else: a fibre normal to the plane keeps its particle
    }

    /// Adds to ke the part of the tangent through the facing particle's motion. With
    /// u = G^T n, xi = -r u / |u| moves as d xi = -r / |u| (I - uh uh^T) dG^T n (softened:
    /// support_scale() in place of |u|); that changes
    /// the relative position by G d xi, the reference position d_n by G_n d xi (the initial
    /// penetration left free is a constant of the section), and the particle's coefficients,
    /// whose derivative carries f3 to the section vectors. Unsoftened, n . G d xi = 0 (the gap
    /// is stationary along the outline at the facing point).
    void add_particle_derivative(
        const Vector& q,
        const PlaneElementState& c,
        const typename P::Coefficients& co,
        const KernelResult& r,
        Eigen::Matrix<double, Element::dofs, Element::dofs>& ke) const {
        constexpr int n = Element::dofs;
        constexpr int nodes = Element::order + 1;
        const auto& normal = m_planes[c.plane].normal;
        const SectionJet<Element> s(m_fibres.element_vector(q, c.fibre, c.element), c.zeta);
        const SectionJet<Element> sn(m_fibres.element_vector(m_q_n, c.fibre, c.element), c.zeta);
        const Eigen::Vector2d u(normal.dot(s.g1), normal.dot(s.g2));
        Eigen::Matrix<double, 2, n> du = Eigen::Matrix<double, 2, n>::Zero();
        for (int a = 0; a < nodes; ++a) {
            du.template block<1, 3>(0, 9 * a + 3) = s.n[a] * normal.transpose();
            du.template block<1, 3>(1, 9 * a + 6) = s.n[a] * normal.transpose();
        }
        const Eigen::Matrix<double, 2, n> dxi =
            support_point_derivative(
                u, m_fibres.fibre(c.fibre).radius(), 1.0, m_settings.support_softening)
            * du;
        Eigen::Matrix<double, 3, 2> dd;
        dd << s.g1, s.g2;
        Eigen::Matrix<double, 3, 2> dd_n;
        dd_n << sn.g1, sn.g2;
        const Eigen::Matrix<double, 3, n> gp = (r.k3 * dd - r.k3_slip * dd_n) * dxi;
        for (int j = 0; j < n / 3; ++j) {
            ke.template middleRows<3>(3 * j) += co[j] * gp;
        }
        for (int a = 0; a < nodes; ++a) {
            ke.template middleRows<3>(9 * a + 3) += (s.n[a] * r.f3) * dxi.row(0);
            ke.template middleRows<3>(9 * a + 6) += (s.n[a] * r.f3) * dxi.row(1);
        }
    }

    /// The contact element of plane p at the section (e, zeta) of fibre f, standing for the
    /// length @p weight of fibre, if its centre is within r (1 + margin) of the plane.
    template<class ElementVector>
    void add_point(
        std::vector<PlaneElementState>& next,
        const Vector& q,
        double lambda,
        const ElementVector& qe,
        std::size_t p,
        std::size_t f,
        int e,
        double zeta,
        double s0,
        double weight) const;

    /// The end section zeta = -1 of element 0 or zeta = 1 of the last element of fibre f, on
    /// every plane its reference centre does not lie on, unless the end is a junction
    /// (join_ends()).
    template<class ElementVector>
    void add_end_point(
        std::vector<PlaneElementState>& next,
        const Vector& q,
        double lambda,
        const ElementVector& qe,
        std::size_t f,
        int e,
        double zeta,
        double s0,
        double weight) const;

    std::pair<Vec3<double>, Vec3<double>> recovered_slip(const PlaneElementState& c) const {
        const HistoryRecord lo{c.plane, c.fibre, -1e300, {}, {}};
        auto it = std::lower_bound(
            m_history.begin(), m_history.end(), lo, [](const auto& x, const auto& y) {
                return std::tie(x.plane, x.fibre, x.s) < std::tie(y.plane, y.fibre, y.s);
            });
        double best = std::numeric_limits<double>::infinity();
        const HistoryRecord* nearest = nullptr;
        for (; it != m_history.end() && it->plane == c.plane && it->fibre == c.fibre; ++it) {
            const double dist = std::abs(it->s - c.s);
            if (dist < best) {
                best = dist;
                nearest = &*it;
            }
        }
        if (nearest == nullptr || !(best <= m_settings.history_reach * c.weight)) {
            return {Vec3<double>::Zero(), Vec3<double>::Zero()};
        }
        return {nearest->e, nearest->t};
    }

    std::vector<RigidPlane> m_planes;
    PlaneContactSettings m_where;
    Vector m_reference;                        ///< reference configuration (initial penetrations)
    std::vector<std::array<bool, 2>> m_joined; ///< per fibre: start, end a junction
    std::vector<double> m_zone_kc;
    std::vector<double> m_committed_kc;
    std::vector<double> m_zone_max;
    std::vector<HistoryRecord> m_history;
};

} // namespace tangle::contact

// The definitions of the contact points' placing.
#include <tangle/contact/detail/plane_contact_elements.hpp>
