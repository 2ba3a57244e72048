#pragma once
/// @file
/// @brief The compression of a random periodic sample of entangled fibres (Durville 2004,
/// "Simulation of the compression of a sample"): periodic in x and y, the fibre ends held on
/// the bottom and top faces, contact between fibres and with the two faces, the top face
/// lowered step by step. One LoadCase of the quasi-static driver (run_quasi_static()).

#include <tangle/assembly/dof_map.hpp>
#include <tangle/assembly/elastic_fibres.hpp>
#include <tangle/bc/held_end_friction.hpp>
#include <tangle/beam/enriched_beam.hpp>
#include <tangle/contact/laws/coulomb.hpp>
#include <tangle/contact/laws/penalty.hpp>
#include <tangle/contact/plane_contact.hpp>
#include <tangle/core/types.hpp>
#include <tangle/experiment/load_case.hpp>
#include <tangle/experiment/quasi_static.hpp>
#include <tangle/experiment/results.hpp>
#include <tangle/experiment/settings.hpp>
#include <tangle/geometry/periodic_cell.hpp>
#include <tangle/geometry/piecewise_linear.hpp>
#include <tangle/sample/periodic_sample.hpp>
#include <tangle/sample/random_sample.hpp>
#include <tangle/search/cell_sweep.hpp>
#include <tangle/solver/symmetric_pattern_lu.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <ostream>
#include <string_view>
#include <utility>
#include <vector>

namespace tangle::experiment {

/// The lateral conditions of a compression: the periodic cell, or four rigid walls.
enum class Lateral { periodic, walls };

/// The top face z = h0 lowered to h0 (1 - c(lambda)); the bottom face z = 0 fixed; the cell
/// periodic in x and y with the box's lengths, its height the top face's. Loads: the forces
/// of the fibres on the top face (upwards) and on the bottom face (downwards), through
/// fibre-face contact and through the fibre ends held on the faces. The affine motion scales
/// every z by the height's ratio.
///
/// The path c(lambda) of the compression is either monotonic, c lambda to the target c, or a
/// sequence of cycles: down to each peak compression and back up until the face returns to
/// its start (the held ends with it), lambda then the distance the face has travelled over
/// the whole path (target() the path's length, in compression). Each turn is a breakpoint of
/// the stepper (breakpoints()). The load vanishes on the way back up before the face has
/// returned when friction holds the fibres where the compression took them: that compression
/// is the cycle's residual compression (cycle_summaries()); above it the held ends pull the
/// sample up and the load turns negative.
///
/// Laterally the cell is periodic (Lateral::periodic, the paper's conditions), or the sample is
/// the part of the periodic line inside the box, held by four fixed rigid walls x = 0, Lx and
/// y = 0, Ly (Lateral::walls): no periodic ties (through the faces z = 0, h neither: the sample
/// is a box of separate fibres), every fibre end on a wall held there in the wall's normal
/// coordinate, and contact of the fibres with the walls (planes 2 to 5, after the bottom and
/// top faces), with friction. Every held end, on a wall or a face, slides on it with the same
/// friction while the plane pushes it, the hold's reaction the normal force (friction_holds(),
/// bc::HeldEndFriction):
/// without the periodic junctions, a piece whose two ends are held on two planes would
/// otherwise be a mechanism (a ladder on a frictionless wall and floor) that only its contacts
/// hold. With periodic conditions the held ends slide freely, as in the paper: each is tied
/// to its partner across the cell. The line's corner cuts shorter than a
/// fibre diameter, which no beam describes, are left out (loaded_sample()). The walls take no
/// work; their loads (IncrementRow::wall_x0, wall_x1, wall_y0, wall_y1) are the lateral
/// pressure that the confinement holds.
class Compression {
  public:
    Compression(const Vec3<double>& box, double compression, Lateral lateral = Lateral::periodic)
        : m_box(box), m_compression(compression), m_lateral(lateral) {
        check_box(box);
        require(
            std::isfinite(compression) && compression > 0 && compression < 1,
            "Compression: target compression", compression, "in (0, 1)");
    }

    /// Cycles to the compressions @p peaks, each followed by the face's return to its start.
    Compression(
        const Vec3<double>& box,
        const std::vector<double>& peaks,
        Lateral lateral = Lateral::periodic)
        : m_box(box), m_lateral(lateral) {
        check_box(box);
        require(!peaks.empty(), "Compression: cycles", peaks.size(), "at least one peak");
        std::vector<double> x{0.0};
        std::vector<double> y{0.0};
        double travel = 0;
        for (const double p : peaks) {
            require(
                std::isfinite(p) && p > 0 && p < 1, "Compression: peak compression", p,
                "in (0, 1)");
            m_compression = std::max(m_compression, p);
            for (const double c : {p, 0.0}) {
                travel += std::abs(c - y.back());
                x.push_back(travel);
                y.push_back(c);
            }
        }
        for (double& v : x) {
            v /= travel;
        }
        x.back() = 1.0;
        m_travel = travel;
        m_path = geometry::PiecewiseLinear(std::move(x), std::move(y));
    }

    static constexpr std::string_view name() noexcept { return "compression"; }
    /// The generated sample with periodic conditions; between walls, without the fibres
    /// shorter than their diameter (sample::without_short_fibres()): the corner cuts of the
    /// line, whose ends are held on two or three faces, pieces of a few tenths of a radius in
    /// the paper's samples that no beam describes and that the contact of their neighbours
    /// does not see.
    sample::RandomSample loaded_sample(const sample::RandomSample& generated) const {
        if (m_lateral == Lateral::walls) {
            return sample::without_short_fibres(generated, 2 * generated.parameters.radius);
        }
        return generated;
    }
    /// The target compression (monotonic), or the length of the path of the cycles (the sum
    /// of twice their peaks): what the stepping settings' lengths are measured against.
    double target() const noexcept { return cycling() ? m_travel : m_compression; }
    bool cycling() const noexcept { return !m_path.identity(); }

    /// c(lambda).
    double compression(double lambda) const noexcept {
        return cycling() ? m_path(lambda) : m_compression * lambda;
    }

    /// The cycle lambda is in (1, 2, ...; 1 for a monotonic path) and whether the face is on
    /// its way back up there.
    std::pair<int, bool> branch(double lambda) const noexcept {
        if (!cycling()) {
            return {1, false};
        }
        const auto& x = m_path.knots();
        std::size_t k = 1;
        while (k + 1 < x.size() && lambda > x[k] + 1e-12) {
            ++k;
        }
        return {static_cast<int>((k + 1) / 2), k % 2 == 0};
    }

    /// The turns of the path (cycles), where the stepper lands exactly.
    std::vector<double> breakpoints() const {
        if (!cycling()) {
            return {};
        }
        const auto& x = m_path.knots();
        return {x.begin() + 1, x.end() - 1};
    }

    Lateral lateral() const noexcept { return m_lateral; }

    geometry::PeriodicCell cell(double lambda) const {
        Vec3<double> l = m_box;
        l.z() = m_box.z() * (1 - compression(lambda));
        const bool periodic = m_lateral == Lateral::periodic;
        return geometry::PeriodicCell(l, {periodic, periodic, false});
    }

    /// The bottom and top faces; with walls, then x = 0, x = Lx, y = 0, y = Ly.
    std::vector<contact::RigidPlane> planes() const {
        const double h0 = m_box.z();
        std::vector<contact::RigidPlane> p{contact::RigidPlane{{0, 0, 0}, {0, 0, 1}, {0, 0, 0}}};
        if (!cycling()) {
            p.emplace_back(
                Vec3<double>(0, 0, h0), Vec3<double>(0, 0, -1),
                Vec3<double>(0, 0, -m_compression * h0));
        } else {
            p.emplace_back(
                Vec3<double>(0, 0, h0), Vec3<double>(0, 0, -1), Vec3<double>::Zero(),
                [h0, c = m_path](double l) { return Vec3<double>(0, 0, -h0 * c(l)); });
        }
        if (m_lateral == Lateral::walls) {
            for (int k = 0; k < 4; ++k) {
                const int axis = k / 2;
                Vec3<double> origin = Vec3<double>::Zero();
                Vec3<double> normal = Vec3<double>::Zero();
                origin[axis] = k % 2 == 0 ? 0.0 : m_box[axis];
                normal[axis] = k % 2 == 0 ? 1.0 : -1.0;
                p.emplace_back(origin, normal);
            }
        }
        return p;
    }

    /// The periodic ties and the face conditions (sample::apply_sample_conditions()), the ends
    /// on the top face following its path; keeps the z DOFs of the fibre ends held on the
    /// bottom and top faces, whose reactions are the part of the face loads that does not go
    /// through fibre-face contact.
    template<class Element>
    void prescribe(
        assembly::DofMap& dofs,
        const assembly::ElasticFibres<Element>& fibres,
        const Vector& reference,
        const sample::RandomSample& smp) {
        sample::apply_sample_conditions(
            dofs, fibres, reference, smp, cycling() ? 0.0 : m_compression,
            m_lateral == Lateral::periodic);
        m_bottom_ends.clear();
        m_top_ends.clear();
        for (auto& w : m_wall_ends) {
            w.clear();
        }
        m_holds.clear();
        for_each_end(fibres, smp, [&](std::size_t f, int node, const sample::Face& face) {
            const Index i = fibres.dof(f, node, face.axis);
            if (m_lateral == Lateral::walls) {
                // The planes: the bottom and top faces (0, 1), then the walls x = 0, Lx,
                // y = 0, Ly (2 to 5).
                const int plane = face.axis == 2 ? face.side : 2 + 2 * face.axis + face.side;
                m_holds.push_back(
                    {fibres.dof(f, node, 0), face.axis, face.side == 0 ? 1.0 : -1.0, plane});
            }
            if (face.axis == 2) {
                (face.side == 0 ? m_bottom_ends : m_top_ends).push_back(i);
            } else {
                const auto wall =
                    2 * static_cast<std::size_t>(face.axis) + static_cast<std::size_t>(face.side);
                m_wall_ends[wall].push_back(i);
            }
        });
        if (cycling()) {
            for (const Index i : m_top_ends) {
                dofs.fix_motion(i, [z0 = reference[i], h = m_box.z(), c = m_path](double l) {
                    return z0 - h * c(l);
                });
            }
        }
    }

    /// The held ends that slide on their plane with friction (after prescribe()): between walls,
    /// every fibre end; with periodic conditions, none.
    const std::vector<bc::Hold>& friction_holds() const noexcept { return m_holds; }

    /// The state at ln carried to l: every z scaled by the ratio of the heights.
    void affine(const Vector& qn, double ln, double l, Vector& qref) const {
        qref = qn;
        const double ratio = (1 - compression(l)) / (1 - compression(ln));
        for (Index i = 2; i < qref.size(); i += 9) {
            qref[i] *= ratio;
        }
    }

    /// Compression and volume fraction, the cycle and branch; the loads on the top (plane 1)
    /// and bottom (plane 0) faces, contact plus held ends, and on the walls; the work of the
    /// top face, trapezoidal in its travel.
    void measure(const LoadProbe& p, IncrementRow& row) const {
        row.compression = compression(p.lambda);
        row.volume_fraction = p.initial_volume_fraction / (1 - row.compression);
        const auto [cycle, unloading] = branch(p.lambda);
        row.cycle = cycle;
        row.unloading = unloading;
        const Vector& rf = *p.full_residual;
        row.load = p.plane_forces[1].z();
        row.load_bottom = -p.plane_forces[0].z();
        for (const Index i : m_top_ends) {
            row.load -= rf[i];
        }
        for (const Index i : m_bottom_ends) {
            row.load_bottom += rf[i];
        }
        if (m_lateral == Lateral::walls) {
            double* walls[4] = {&row.wall_x0, &row.wall_x1, &row.wall_y0, &row.wall_y1};
            for (std::size_t k = 0; k < 4; ++k) {
                // Outwards, the wall's normal reversed: the contact and the held ends' reactions.
                const double out = k % 2 == 0 ? -1.0 : 1.0;
                double w = out * p.plane_forces[2 + k][static_cast<Index>(k / 2)];
                for (const Index i : m_wall_ends[k]) {
                    w -= out * rf[i];
                }
                *walls[k] = w;
            }
        }
        const IncrementRow& before = *p.before;
        row.external_work =
            before.external_work
            + 0.5 * (before.load + row.load) * m_box.z() * (row.compression - before.compression);
    }

  private:
    static void check_box(const Vec3<double>& box) {
        require(
            box.allFinite() && box.minCoeff() > 0, "Compression: box", box.transpose(),
            "three lengths > 0");
    }

    Vec3<double> m_box;
    double m_compression = 0;         ///< the target (monotonic), the largest peak (cycles)
    double m_travel = 0;              ///< the path's length in compression (cycles)
    geometry::PiecewiseLinear m_path; ///< c(lambda) of the cycles; empty: monotonic
    Lateral m_lateral = Lateral::periodic;
    std::vector<Index> m_bottom_ends;
    std::vector<Index> m_top_ends;
    std::array<std::vector<Index>, 4> m_wall_ends; ///< normal DOFs of the ends on each wall
    std::vector<bc::Hold> m_holds;                 ///< friction_holds()
};

/// Runs the compression of one sample (Compression, run_quasi_static()): Durville's laws
/// (regularised penalty with the regularisation s.regularization x s.penetration_target x r,
/// regularised Coulomb with s.friction and the reversible slip s.slip x r).
///
/// Linear: the sparse solver of Newton's steps (solver::LinearSolver; the default,
/// solver::SymmetricPatternLu, keeps the symmetric pattern of the tangent; solver::Lu pivots
/// by rows). Broad: the broad phase of the contact detection (its default, the CellSweep of
/// the instruction set the translation unit is built for, also keeps the instantiations of
/// units built with different flags apart).
template<
    beam::BeamElement Element = beam::QuadraticBeam,
    solver::LinearSolver Linear = solver::SymmetricPatternLu,
    search::BroadPhase Broad = search::CellSweep>
CompressionResult run_compression(
    const CompressionSettings& s,
    std::ostream* progress = nullptr,
    bool resume = false,
    const RunHooks& hooks = {}) {
    s.check(); // before the case is built from it
    const Lateral lateral = s.lateral_walls ? Lateral::walls : Lateral::periodic;
    return run_with_durville_laws<Element, Linear, Broad>(
        s.cycles > 0 ? Compression(s.sample.box, s.peaks(), lateral)
                     : Compression(s.sample.box, s.compression, lateral),
        s, progress, resume, hooks);
}

} // namespace tangle::experiment
