#pragma once
/// @file
/// @brief Coulomb friction on the fibre ends held on a plane: the reaction of the hold as the
/// normal force of a friction law, the slip the end's motion on the plane.

#include <tangle/assembly/concepts.hpp>
#include <tangle/assembly/sparse_system.hpp>
#include <tangle/contact/laws/concepts.hpp>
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
#include <utility>
#include <vector>

namespace tangle::bc {

/// A node held on a plane normal to a coordinate axis: its centre's coordinate along the axis
/// is prescribed (a fixed DOF of the DOF map), the other two are free to slide on the plane.
struct Hold {
    Index node = 0;      ///< full index of the node's first DOF (the x of its centre)
    int axis = 0;        ///< the plane's normal axis, 0 to 2: the held DOF is node + axis
    double inward = 1.0; ///< the sign of the plane's normal towards the fibre's side: +1 or -1
    int plane = -1;      ///< the plane's index among a load case's planes (its loads), or -1
};

/// Friction on held nodes (Hold): the force R the plane exerts on the node along its normal
/// (the residual at the held DOF) makes the normal force R_N = max(0, inward R) of the friction
/// law FL (the regularised Coulomb law of Durville 2004, as between fibres): a plane that
/// pushes the end carries friction, one that pulls it (the end would leave the plane, which
/// only the hold keeps it from) carries none, as a contact would not. The slip is the node's
/// motion on the plane since the last commit, added to the reversible slip stored then: the
/// trial slip e = e_n + P (x - x_n), P the projection onto the node's free position DOFs (the
/// plane's two directions, less any that another hold or a support prescribes: a corner end
/// held on two planes slides along their edge only). The plane exerts -t on the node, t the
/// law's traction.
///
/// The reaction is what the other terms of the model put at the held DOF: the term must be the
/// last of the model's terms, and reads the reaction (SparseSystem::reaction()) and its row of
/// the tangent (SparseSystem::track_reaction_rows(), reaction_row()) after them. Its tangent
/// is then exact: dt/de on the free DOFs of the node, and (dt/dR_N) inward dR/dq coupling
/// the free DOFs to every unknown the reaction depends on (entries the pattern holds, since
/// every block that holds the normal DOF holds the whole node).
///
/// add_to() records each hold's normal force and traction (last_force(), force_scale(), and
/// the normal forces commit() uses): one assembly at a time on a term, as the model makes them.
///
/// Without it, a fibre whose two ends are held on two planes (a piece of the line between two
/// walls, or between a wall and a face) is a mechanism that only its contacts hold: a ladder
/// on a frictionless wall and floor.
template<contact::FrictionLaw FL>
class HeldEndFriction {
  public:
    static constexpr assembly::Roles roles = assembly::Role::history | assembly::Role::force_scale;

    /// The holds, the law and the reference configuration @p reference (full DOFs), from which
    /// the slips count until the first commit.
    HeldEndFriction(std::vector<Hold> holds, FL law, const Vector& reference)
        : m_holds(std::move(holds)), m_law(std::move(law)) {
        for (const Hold& h : m_holds) {
            require(
                h.axis >= 0 && h.axis <= 2, "HeldEndFriction: axis of hold", h.axis, "0, 1 or 2");
            require(
                h.inward == 1.0 || h.inward == -1.0, "HeldEndFriction: inward sign of hold",
                h.inward, "+1 or -1");
            require(
                h.node >= 0 && h.node % 9 == 0 && h.node + 9 <= reference.size(),
                "HeldEndFriction: first DOF of the node of hold", h.node,
                tangle::detail::concat("a multiple of 9 below ", reference.size()));
            m_committed.push_back(
                {reference.segment<3>(h.node), Vec3<double>::Zero(), Vec3<double>::Zero()});
        }
        m_last.assign(m_holds.size(), {});
        m_free.assign(m_holds.size(), Vec3<double>::Zero());
        m_reduced.assign(m_holds.size(), {-1, -1, -1});
    }

    std::span<const Hold> holds() const noexcept { return m_holds; }

    /// One block per hold (its node's centre), and the rows of the held DOFs kept at every
    /// assembly of the matrix. Throws InvalidArgument for a held DOF that is not prescribed.
    void declare(assembly::SparseSystem& sys) {
        m_blocks.clear();
        std::vector<Index> rows;
        for (std::size_t k = 0; k < m_holds.size(); ++k) {
            const Hold& h = m_holds[k];
            const Index n = h.node + h.axis;
            require(
                sys.dofs().reduced(n) < 0, "HeldEndFriction: held DOF", n,
                "a prescribed DOF (the hold's normal coordinate)");
            rows.push_back(n);
            for (int a = 0; a < 3; ++a) {
                m_reduced[k][static_cast<std::size_t>(a)] = sys.dofs().reduced(h.node + a);
                m_free[k][a] = m_reduced[k][static_cast<std::size_t>(a)] >= 0 ? 1.0 : 0.0;
            }
            const std::array<Index, 3> c{h.node, h.node + 1, h.node + 2};
            m_blocks.push_back(sys.add_block(c));
        }
        sys.track_reaction_rows(rows);
    }

    void add_to(const Vector& q, double /*lambda*/, assembly::SparseSystem& sys) const {
        for (std::size_t k = 0; k < m_holds.size(); ++k) {
            const Hold& h = m_holds[k];
            const double normal = std::max(0.0, h.inward * sys.reaction(h.node + h.axis));
            const Vec3<double>& p = m_free[k];
            const contact::FrictionResponse r = response(k, q, p, normal);
            m_last[k] = {normal, r.traction};
            // At a zero trial slip the traction is zero but the stick stiffness is not.
            if (!(normal > 0)
                || (r.traction.isZero(0.0) && r.d_normal.isZero(0.0) && r.d_slip.isZero(0.0))) {
                continue;
            }
            const Mat3<double> ke = p.asDiagonal() * r.d_slip * p.asDiagonal();
            sys.add(m_blocks[k], r.traction, ke);
            if (!sys.wants_matrix()) {
                continue;
            }
            const auto reaction_row = sys.reaction_row(h.node + h.axis);
            for (int a = 0; a < 3; ++a) {
                const Index row = m_reduced[k][static_cast<std::size_t>(a)];
                const double c = h.inward * r.d_normal[a];
                if (row < 0 || c == 0) {
                    continue;
                }
                for (const auto& e : reaction_row) {
                    sys.add_entry(row, e.column, c * e.value);
                }
            }
        }
    }

    /// Friction is no potential: 0 (friction_dissipation() is what it takes).
    double energy(const Vector& /*q*/, double /*lambda*/) const noexcept { return 0.0; }

    /// The reversible slips and the positions at @p q, with the normal forces of the last
    /// assembly (Newton's, at the converged q); the work the friction took since the last
    /// commit, trapezoidal in the tractions, into friction_dissipation().
    void commit(const Vector& q, double /*lambda*/) {
        for (std::size_t k = 0; k < m_holds.size(); ++k) {
            const Hold& h = m_holds[k];
            const Vec3<double>& p = m_free[k];
            const contact::FrictionResponse r = response(k, q, p, m_last[k].normal);
            const Vec3<double> x = q.segment<3>(h.node);
            const Vec3<double> dx = p.cwiseProduct(x - m_committed[k].x);
            m_dissipation += 0.5 * (m_committed[k].t + r.traction).dot(dx);
            m_committed[k] = {x, r.slip, r.traction};
        }
    }

    /// Nothing to undo: the trial state is computed from the committed one at every assembly.
    void revert() noexcept {}

    /// The sum of the normal forces and of the tractions' magnitudes at the last assembly.
    double force_scale() const noexcept {
        double f = 0;
        for (const auto& l : m_last) {
            f += l.normal + l.traction.norm();
        }
        return f;
    }

    /// The normal force |R| and the traction t of hold @p k at the last assembly.
    std::pair<double, Vec3<double>> last_force(std::size_t k) const {
        require(k < m_last.size(), "HeldEndFriction::last_force: hold", k, "an existing hold");
        return {m_last[k].normal, m_last[k].traction};
    }

    /// The work the friction took from the fibres over the committed increments.
    double friction_dissipation() const noexcept { return m_dissipation; }

    /// The committed positions, slips and tractions, and the dissipation.
    void save_state(std::ostream& out) const {
        const auto flags = out.flags();
        out << std::hexfloat;
        io::write_section(out, "held_end_friction");
        out << m_committed.size() << ' ' << m_dissipation << '\n';
        for (const State& c : m_committed) {
            for (const Vec3<double>* v : {&c.x, &c.e, &c.t}) {
                out << (*v)[0] << ' ' << (*v)[1] << ' ' << (*v)[2] << ' ';
            }
            out << '\n';
        }
        out.flags(flags);
    }

    /// Restores what save_state() wrote.
    void load_state(std::istream& in) {
        io::read_section(in, "held_end_friction", "HeldEndFriction::load_state");
        std::size_t n = 0;
        in >> n;
        m_dissipation = io::read_double(in);
        require(
            static_cast<bool>(in) && n == m_holds.size(), "HeldEndFriction::load_state: holds", n,
            tangle::detail::concat(m_holds.size(), " (the same holds)"));
        for (auto& c : m_committed) {
            for (Vec3<double>* v : {&c.x, &c.e, &c.t}) {
                for (int a = 0; a < 3; ++a) {
                    (*v)[a] = io::read_double(in);
                }
            }
        }
        require(
            static_cast<bool>(in), "HeldEndFriction::load_state: data", "truncated", "complete");
    }

  private:
    struct State {
        Vec3<double> x = Vec3<double>::Zero(); ///< the node's centre
        Vec3<double> e = Vec3<double>::Zero(); ///< the reversible slip
        Vec3<double> t = Vec3<double>::Zero(); ///< the traction
    };
    struct Last {
        double normal = 0;
        Vec3<double> traction = Vec3<double>::Zero();
    };

    /// The law's response at @p q: the trial slip from the committed state.
    contact::FrictionResponse
    response(std::size_t k, const Vector& q, const Vec3<double>& p, double normal) const {
        const State& c = m_committed[k];
        const Vec3<double> x = q.segment<3>(m_holds[k].node);
        return m_law.response(Vec3<double>(c.e + p.cwiseProduct(x - c.x)), normal);
    }

    std::vector<Hold> m_holds;
    FL m_law;
    std::vector<assembly::BlockId> m_blocks;
    std::vector<State> m_committed;
    /// Per hold (declare()): the reduced indices of the node's position DOFs (-1 where
    /// prescribed), and 1 on the free (or tied) ones, 0 on the prescribed ones, for the slip.
    std::vector<std::array<Index, 3>> m_reduced;
    std::vector<Vec3<double>> m_free;
    double m_dissipation = 0;
    mutable std::vector<Last> m_last; ///< the last assembly's forces (force_scale(), commit())
};

} // namespace tangle::bc
