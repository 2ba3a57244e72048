#pragma once
/// @file
/// @brief Unilateral contact of fibre ends with rigid planes, with friction: the end's centre
/// pressed on its plane by a regularised penalty with its own adaptive stiffness, free to
/// leave it.

#include <tangle/assembly/concepts.hpp>
#include <tangle/assembly/sparse_system.hpp>
#include <tangle/contact/contact_kernel.hpp>
#include <tangle/contact/contact_term.hpp>
#include <tangle/contact/laws/concepts.hpp>
#include <tangle/contact/rigid_plane.hpp>
#include <tangle/core/error.hpp>
#include <tangle/core/types.hpp>
#include <tangle/io/checkpoint.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <istream>
#include <ostream>
#include <span>
#include <tuple>
#include <utility>
#include <vector>

namespace tangle::bc {

/// A fibre end on a rigid plane: the node whose centre touches the plane.
struct EndOnPlane {
    Index node = 0;    ///< full index of the node's first DOF (the x of its centre)
    int plane = 0;     ///< the plane's index among the term's planes
    double radius = 0; ///< the fibre's radius: the penetration target is a fraction of it
    /// The length of fibre the end stands for: kc weight is the contact's stiffness per unit
    /// penetration (with the adaptive penalty, only the start depends on it).
    double weight = 0;
};

/// Fibre ends against rigid planes (EndOnPlane), one contact element each at the end's centre:
/// the relative position d = x - plane point (the plane moving with the load factor), the
/// penetration p = -n . d, the normal force R_N = kc w phi(p) of the normal law NL (the
/// regularised penalty of Durville 2004, eq. 7), and the regularised Coulomb friction FL on
/// the end's motion on the plane since the last commit (contact::contact_kernel(), the kernel
/// of every contact element). A plane pushes the end, and never pulls it: an end that its
/// fibre pulls away leaves the plane, where a hold (a prescribed normal coordinate) would keep
/// it on the plane and let it slide freely. Each end has its own penalty kc, raised between
/// Newton solves while its penetration exceeds ContactSettings::penetration_target times the
/// fibre's radius, as the contact zones' (contact::raised_penalty()).
///
/// The tangent is exact: k3 of the kernel on the node's centre. The term's forces on each
/// plane (force_on_plane()), its potential energy (energy()), the work of its penalty raises
/// (penalty_work()) and the friction's dissipation (friction_dissipation()) enter the loads and
/// the energy balance of a run as the fibre-plane contact's do.
///
/// add_to() records each end's normal force and traction (last_force(), force_on_plane(),
/// force_scale()): one assembly at a time on a term, as the model makes them.
template<contact::NormalLaw NL, contact::FrictionLaw FL>
class EndContact {
  public:
    static constexpr assembly::Roles roles =
        assembly::Role::history | assembly::Role::force_scale | assembly::Role::contact_levels;

    /// The ends, the planes they touch, the laws, the penalty settings (penalty, adaptive,
    /// penetration_target, adapt_goal, max_penalty_factor) and the reference configuration
    /// @p reference (full DOFs) at load factor @p lambda0, from which the slips count until the
    /// first commit.
    EndContact(
        std::vector<EndOnPlane> ends,
        std::vector<contact::RigidPlane> planes,
        NL normal,
        FL friction,
        const contact::ContactSettings& settings,
        const Vector& reference,
        double lambda0 = 0.0)
        : m_ends(std::move(ends)), m_planes(std::move(planes)), m_normal(std::move(normal)),
          m_friction(std::move(friction)), m_settings(settings) {
        require(
            std::isfinite(settings.penalty) && settings.penalty > 0, "EndContact: penalty",
            settings.penalty, "a finite value > 0");
        require(
            std::isfinite(settings.penetration_target) && settings.penetration_target > 0,
            "EndContact: penetration target", settings.penetration_target, "a finite value > 0");
        for (auto& p : m_planes) {
            require(
                p.normal.allFinite() && p.normal.norm() > 0, "EndContact: |plane normal|",
                p.normal.norm(), "a finite length > 0");
            p.normal.normalize();
        }
        for (const EndOnPlane& e : m_ends) {
            require(
                e.node >= 0 && e.node % 9 == 0 && e.node + 9 <= reference.size(),
                "EndContact: first DOF of the node of an end", e.node,
                tangle::detail::concat("a multiple of 9 below ", reference.size()));
            require(
                e.plane >= 0 && static_cast<std::size_t>(e.plane) < m_planes.size(),
                "EndContact: plane of an end", e.plane,
                tangle::detail::concat("one of the ", m_planes.size(), " planes"));
            require(
                std::isfinite(e.radius) && e.radius > 0, "EndContact: radius of an end", e.radius,
                "a finite length > 0");
            require(
                std::isfinite(e.weight) && e.weight > 0, "EndContact: weight of an end", e.weight,
                "a finite length > 0");
            m_committed.push_back(
                {relative(reference, lambda0, e), Vec3<double>::Zero(), Vec3<double>::Zero(),
                 settings.penalty});
        }
        m_kc.assign(m_ends.size(), settings.penalty);
        m_last.assign(m_ends.size(), {});
    }

    std::span<const EndOnPlane> ends() const noexcept { return m_ends; }
    std::span<const contact::RigidPlane> planes() const noexcept { return m_planes; }

    /// One block per end: its node's centre.
    void declare(assembly::SparseSystem& sys) {
        m_blocks.clear();
        for (const EndOnPlane& e : m_ends) {
            const std::array<Index, 3> c{e.node, e.node + 1, e.node + 2};
            m_blocks.push_back(sys.add_block(c));
        }
    }

    void add_to(const Vector& q, double lambda, assembly::SparseSystem& sys) const {
        const bool matrix = sys.wants_matrix();
        for (std::size_t k = 0; k < m_ends.size(); ++k) {
            const contact::KernelResult r = kernel(k, q, lambda, matrix);
            m_last[k] = {r.normal_force, r.traction, r.penetration};
            if (!contact::contributes(r, matrix)) {
                continue;
            }
            sys.add(m_blocks[k], r.f3, r.k3);
        }
    }

    /// The penalty potentials, sum of kc w energy(p).
    double energy(const Vector& q, double lambda) const {
        double e = 0;
        for (std::size_t k = 0; k < m_ends.size(); ++k) {
            const Vec3<double> d = relative(q, lambda, m_ends[k]);
            e += m_ends[k].weight * m_kc[k] * m_normal.energy(-normal(k).dot(d));
        }
        return e;
    }

    /// The friction's dissipation over the increment (w (t_n + t) / 2 . the end's tangential
    /// motion), the work of the penalty raises at this configuration, and the new history.
    void commit(const Vector& q, double lambda) {
        for (std::size_t k = 0; k < m_ends.size(); ++k) {
            State& c = m_committed[k];
            const Vec3<double> d = relative(q, lambda, m_ends[k]);
            const Vec3<double>& n = normal(k);
            const contact::KernelResult r = contact::contact_kernel(
                m_normal, m_friction, m_kc[k], m_ends[k].weight, n, d, c.d, c.e, false);
            const double w = m_ends[k].weight;
            if (r.normal_force > 0) {
                const Vec3<double> ds = d - c.d;
                m_dissipation += 0.5 * w * (c.t + r.traction).dot(ds - n * n.dot(ds));
            }
            if (m_kc[k] != c.kc) {
                m_penalty_work += w * (m_kc[k] - c.kc) * m_normal.energy(r.penetration);
            }
            c = {
                d, r.normal_force > 0 ? r.slip : Vec3<double>::Zero(),
                r.normal_force > 0 ? r.traction : Vec3<double>::Zero(), m_kc[k]};
        }
    }

    /// The penalties back to their committed values (the history is recomputed from the
    /// committed state at every assembly).
    void revert() noexcept {
        for (std::size_t k = 0; k < m_ends.size(); ++k) {
            m_kc[k] = m_committed[k].kc;
        }
    }

    /// Loop A: the ends are the elements, fixed.
    void refresh_elements(const Vector& /*q*/, double /*lambda*/) noexcept {}

    /// Loop B: the planes' normals are fixed.
    double refresh_normals(const Vector& /*q*/, double /*lambda*/) noexcept { return 0.0; }

    /// Raises the penalty of every end whose penetration exceeds its target; returns how many.
    int adapt_penalty(const Vector& q, double lambda) {
        if (!m_settings.adaptive) {
            return 0;
        }
        int raised = 0;
        const double kc_max = m_settings.penalty * m_settings.max_penalty_factor;
        for (std::size_t k = 0; k < m_ends.size(); ++k) {
            const double p = -normal(k).dot(relative(q, lambda, m_ends[k]));
            const double kc = contact::raised_penalty(
                m_normal, m_kc[k], p, m_settings.penetration_target * m_ends[k].radius,
                m_settings.adapt_goal, kc_max);
            raised += kc != m_kc[k] ? 1 : 0;
            m_kc[k] = kc;
        }
        return raised;
    }

    /// The sum of w (R_N + |t|) at the last assembly.
    double force_scale() const noexcept {
        double f = 0;
        for (std::size_t k = 0; k < m_ends.size(); ++k) {
            f += m_ends[k].weight * (m_last[k].normal + m_last[k].traction.norm());
        }
        return f;
    }

    /// The force of the fibres' ends on plane @p p at the last assembly.
    Vec3<double> force_on_plane(std::size_t p) const {
        Vec3<double> f = Vec3<double>::Zero();
        for (std::size_t k = 0; k < m_ends.size(); ++k) {
            if (static_cast<std::size_t>(m_ends[k].plane) == p) {
                f -= m_ends[k].weight * (m_last[k].normal * normal(k) - m_last[k].traction);
            }
        }
        return f;
    }

    /// The normal force w R_N and the traction w t of end @p k on its fibre at the last
    /// assembly (the plane exerts w (R_N n - t) on the end), and its penetration.
    std::tuple<double, Vec3<double>, double> last_force(std::size_t k) const {
        require(k < m_last.size(), "EndContact::last_force: end", k, "an existing end");
        const double w = m_ends[k].weight;
        return {w * m_last[k].normal, w * m_last[k].traction, m_last[k].penetration};
    }

    /// The largest penetration of the last assembly over its target.
    double penetration_ratio() const noexcept {
        double r = 0;
        for (std::size_t k = 0; k < m_ends.size(); ++k) {
            r = std::max(
                r, m_last[k].penetration / (m_settings.penetration_target * m_ends[k].radius));
        }
        return r;
    }

    /// The end's penalty kc (per unit length of its weight).
    double penalty(std::size_t k) const {
        require(k < m_kc.size(), "EndContact::penalty: end", k, "an existing end");
        return m_kc[k];
    }

    double friction_dissipation() const noexcept { return m_dissipation; }
    double penalty_work() const noexcept { return m_penalty_work; }

    /// The committed relative positions, slips, tractions and penalties, the dissipation and
    /// the penalty work.
    void save_state(std::ostream& out) const {
        const auto flags = out.flags();
        out << std::hexfloat;
        io::write_section(out, "end_contact");
        out << m_committed.size() << ' ' << m_dissipation << ' ' << m_penalty_work << '\n';
        for (const State& c : m_committed) {
            for (const Vec3<double>* v : {&c.d, &c.e, &c.t}) {
                out << (*v)[0] << ' ' << (*v)[1] << ' ' << (*v)[2] << ' ';
            }
            out << c.kc << '\n';
        }
        out.flags(flags);
    }

    /// Restores what save_state() wrote; the penalties are the committed ones.
    void load_state(std::istream& in) {
        io::read_section(in, "end_contact", "EndContact::load_state");
        std::size_t n = 0;
        in >> n;
        require(
            static_cast<bool>(in) && n == m_ends.size(), "EndContact::load_state: ends", n,
            tangle::detail::concat(m_ends.size(), " (the same ends)"));
        m_dissipation = io::read_double(in);
        m_penalty_work = io::read_double(in);
        for (State& c : m_committed) {
            for (Vec3<double>* v : {&c.d, &c.e, &c.t}) {
                for (int a = 0; a < 3; ++a) {
                    (*v)[a] = io::read_double(in);
                }
            }
            c.kc = io::read_double(in);
        }
        require(static_cast<bool>(in), "EndContact::load_state: data", "truncated", "complete");
        revert();
    }

  private:
    struct State {
        Vec3<double> d = Vec3<double>::Zero(); ///< the relative position
        Vec3<double> e = Vec3<double>::Zero(); ///< the reversible slip
        Vec3<double> t = Vec3<double>::Zero(); ///< the traction (per unit weight)
        double kc = 0;                         ///< the penalty
    };
    struct Last {
        double normal = 0;
        Vec3<double> traction = Vec3<double>::Zero();
        double penetration = 0;
    };

    const Vec3<double>& normal(std::size_t k) const {
        return m_planes[static_cast<std::size_t>(m_ends[k].plane)].normal;
    }

    Vec3<double> relative(const Vector& q, double lambda, const EndOnPlane& e) const {
        return q.segment<3>(e.node) - m_planes[static_cast<std::size_t>(e.plane)].point(lambda);
    }

    contact::KernelResult kernel(std::size_t k, const Vector& q, double lambda, bool matrix) const {
        const State& c = m_committed[k];
        return contact::contact_kernel(
            m_normal, m_friction, m_kc[k], m_ends[k].weight, normal(k),
            relative(q, lambda, m_ends[k]), c.d, c.e, matrix);
    }

    std::vector<EndOnPlane> m_ends;
    std::vector<contact::RigidPlane> m_planes;
    NL m_normal;
    FL m_friction;
    contact::ContactSettings m_settings;
    std::vector<assembly::BlockId> m_blocks;
    std::vector<State> m_committed;
    std::vector<double> m_kc;
    double m_dissipation = 0;
    double m_penalty_work = 0;
    mutable std::vector<Last> m_last; ///< the last assembly's forces
};

} // namespace tangle::bc
