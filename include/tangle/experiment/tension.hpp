#pragma once
/// @file
/// @brief In-plane tension of a random periodic sample: the periodic cell stretched along x,
/// the faces z = 0 and z = h fixed. One LoadCase of the quasi-static driver
/// (run_quasi_static()).

#include <tangle/assembly/dof_map.hpp>
#include <tangle/assembly/elastic_fibres.hpp>
#include <tangle/bc/held_end_friction.hpp>
#include <tangle/contact/laws/coulomb.hpp>
#include <tangle/contact/laws/penalty.hpp>
#include <tangle/contact/plane_contact.hpp>
#include <tangle/core/error.hpp>
#include <tangle/core/types.hpp>
#include <tangle/experiment/load_case.hpp>
#include <tangle/experiment/quasi_static.hpp>
#include <tangle/experiment/results.hpp>
#include <tangle/experiment/settings.hpp>
#include <tangle/geometry/periodic_cell.hpp>
#include <tangle/sample/periodic_sample.hpp>
#include <tangle/sample/random_sample.hpp>
#include <tangle/search/cell_sweep.hpp>
#include <tangle/solver/symmetric_pattern_lu.hpp>

#include <cmath>
#include <ostream>
#include <string_view>
#include <vector>

namespace tangle::experiment {

/// The cell's length along x stretched to L (1 + e lambda), e the target stretch; y periodic
/// at its length, the faces z = 0 and z = h fixed with the fibre ends held on them in z (the
/// conditions of the compression, sample::apply_sample_conditions(), with the face x = L
/// moving). Where the random line crosses the periodic face x = L, its end there follows the
/// face and its continuation at x = 0 stays; the two are tied in every other coordinate. Loads:
/// the forces along x of the face x = L on the fibres (IncrementRow::load, the tension) and of
/// the face x = 0 (load_bottom, along -x), which balance at equilibrium up to the friction of
/// the faces z = 0, h; the external work is the face x = L's, trapezoidal in the stretch.
class Tension {
  public:
    Tension(const Vec3<double>& box, double stretch) : m_box(box), m_stretch(stretch) {
        require(
            box.allFinite() && box.minCoeff() > 0, "Tension: box", box.transpose(),
            "three lengths > 0");
        require(
            std::isfinite(stretch) && stretch > 0 && stretch <= 10, "Tension: stretch", stretch,
            "in (0, 10]");
    }

    static constexpr std::string_view name() noexcept { return "stretch"; }
    /// The generated sample, as it is.
    sample::RandomSample loaded_sample(const sample::RandomSample& generated) const {
        return generated;
    }
    /// No held end slides with friction: the periodic cell ties every end to its partner.
    std::vector<bc::Hold> friction_holds() const { return {}; }
    double target() const noexcept { return m_stretch; }

    geometry::PeriodicCell cell(double lambda) const {
        Vec3<double> l = m_box;
        l.x() = m_box.x() * (1 + m_stretch * lambda);
        return geometry::PeriodicCell(l, {true, true, false});
    }

    std::vector<contact::RigidPlane> planes() const {
        return {
            contact::RigidPlane{{0, 0, 0}, {0, 0, 1}, {0, 0, 0}},
            contact::RigidPlane{{0, 0, m_box.z()}, {0, 0, -1}, {0, 0, 0}}};
    }

    /// The compression's conditions at no compression, the ends on the face x = L moving with
    /// it; keeps the x DOFs of the ends on both faces x = 0 and x = L.
    template<class Element>
    void prescribe(
        assembly::DofMap& dofs,
        const assembly::ElasticFibres<Element>& fibres,
        const Vector& reference,
        const sample::RandomSample& smp) {
        sample::apply_sample_conditions(dofs, fibres, reference, smp, 0.0);
        m_left.clear();
        m_right.clear();
        for_each_end(fibres, smp, [&](std::size_t f, int node, const sample::Face& face) {
            if (face.axis != 0) {
                return;
            }
            const Index x = fibres.dof(f, node, 0);
            if (face.side == 1) {
                dofs.fix(x, reference[x], m_stretch * m_box.x());
                m_right.push_back(x);
            } else {
                m_left.push_back(x);
            }
        });
    }

    /// The state at ln carried to l: every x scaled by the ratio of the cell's lengths.
    void affine(const Vector& qn, double ln, double l, Vector& qref) const {
        qref = qn;
        const double ratio = (1 + m_stretch * l) / (1 + m_stretch * ln);
        for (Index i = 0; i < qref.size(); i += 9) {
            qref[i] *= ratio;
        }
    }

    /// Stretch and volume fraction; the tension on the faces x = L and x = 0; the work of the
    /// face x = L.
    void measure(const LoadProbe& p, IncrementRow& row) const {
        row.stretch = m_stretch * p.lambda;
        row.volume_fraction = p.initial_volume_fraction / (1 + row.stretch);
        const Vector& rf = *p.full_residual;
        row.load = 0;
        row.load_bottom = 0;
        for (const Index i : m_right) {
            row.load += rf[i];
        }
        for (const Index i : m_left) {
            row.load_bottom -= rf[i];
        }
        const IncrementRow& before = *p.before;
        row.external_work =
            before.external_work
            + 0.5 * (before.load + row.load) * m_box.x() * (row.stretch - before.stretch);
    }

  private:
    Vec3<double> m_box;
    double m_stretch;
    std::vector<Index> m_left;
    std::vector<Index> m_right;
};

/// Runs the tension of one sample (Tension to s.stretch) with Durville's laws, as
/// run_compression() does the compression.
template<
    beam::BeamElement Element = beam::QuadraticBeam,
    solver::LinearSolver Linear = solver::SymmetricPatternLu,
    search::BroadPhase Broad = search::CellSweep>
CompressionResult run_tension(
    double stretch,
    const CompressionSettings& s,
    std::ostream* progress = nullptr,
    bool resume = false,
    const RunHooks& hooks = {}) {
    require(
        !s.lateral_walls, "run_tension: rigid lateral walls", s.lateral_walls,
        "0 (the tension stretches the periodic cell)");
    return run_with_durville_laws<Element, Linear, Broad>(
        Tension(s.sample.box, stretch), s, progress, resume, hooks);
}

} // namespace tangle::experiment
