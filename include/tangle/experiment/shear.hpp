#pragma once
/// @file
/// @brief Simple shear of a random periodic sample between its faces: the top face first
/// lowered to a compression, then moved along x, the fibre ends held on both faces. One
/// LoadCase of the quasi-static driver (run_quasi_static()).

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

#include <algorithm>
#include <cmath>
#include <ostream>
#include <string_view>
#include <utility>
#include <vector>

namespace tangle::experiment {

/// The cell periodic in x and y with the box's lengths, the bottom face z = 0 fixed. The path,
/// in lengths of the box's height h0 travelled by the top face: down to the compression c0
/// (its height h0 (1 - c0)), then along x by gamma h0 (1 - c0), a shear strain gamma of the
/// compressed sample; lambda is the share of that path, target() its length c0 + gamma (1 -
/// c0), and the turn from one to the other a breakpoint of the stepper. The fibre ends on the
/// faces are held there in all three directions (those on the top face follow it), so that
/// the faces carry the shear through them and through fibre-face contact with friction. The
/// periodic directions x and y are parallel to the faces, so the cell stays a box of the
/// compressed height; the line's continuation through the faces z = 0 and z = h (the random
/// line is periodic in z too) is shifted along x by the face's displacement, as the images of
/// Lees and Edwards are.
///
/// Loads: on the top face, the normal load (IncrementRow::load, the force of the fibres on it
/// upwards) and the shear load (shear_load: its force on the fibres along x); on the bottom
/// face, the same two from the fibres' side (load_bottom, shear_load_bottom); both pairs
/// balance at equilibrium. The external work is the top face's: normal load times its descent
/// plus shear load times its displacement, trapezoidal over the increments.
class Shear {
  public:
    Shear(const Vec3<double>& box, double precompression, double shear)
        : m_box(box), m_c0(precompression), m_gamma(shear) {
        require(
            box.allFinite() && box.minCoeff() > 0, "Shear: box", box.transpose(),
            "three lengths > 0");
        require(
            std::isfinite(precompression) && precompression >= 0 && precompression < 1,
            "Shear: compression before the shear", precompression, "in [0, 1)");
        require(std::isfinite(shear) && shear > 0, "Shear: shear", shear, "> 0");
    }

    static constexpr std::string_view name() noexcept { return "path (of the height)"; }
    /// The generated sample, as it is.
    sample::RandomSample loaded_sample(const sample::RandomSample& generated) const {
        return generated;
    }
    /// No held end slides with friction: the ends on both faces are held there in all three
    /// directions.
    std::vector<bc::Hold> friction_holds() const { return {}; }
    /// The length of the path over the height: compression plus the shear's displacement.
    double target() const noexcept { return m_c0 + m_gamma * (1 - m_c0); }

    /// The compression and the top face's displacement along x at lambda.
    double compression(double lambda) const noexcept { return std::min(lambda * target(), m_c0); }
    double displacement(double lambda) const noexcept {
        return std::max(0.0, lambda * target() - m_c0) * m_box.z();
    }

    /// The end of the compression (none without one).
    std::vector<double> breakpoints() const {
        return m_c0 > 0 ? std::vector<double>{m_c0 / target()} : std::vector<double>{};
    }

    geometry::PeriodicCell cell(double lambda) const {
        Vec3<double> l = m_box;
        l.z() = m_box.z() * (1 - compression(lambda));
        return geometry::PeriodicCell(l, {true, true, false});
    }

    std::vector<contact::RigidPlane> planes() const {
        const double h0 = m_box.z();
        return {
            contact::RigidPlane{{0, 0, 0}, {0, 0, 1}, {0, 0, 0}},
            contact::RigidPlane{{0, 0, h0}, {0, 0, -1}, {0, 0, 0}, [*this, h0](double l) {
                                    return Vec3<double>(displacement(l), 0, -h0 * compression(l));
                                }}};
    }

    /// The periodic conditions and the ends on the faces: the ends on the faces z = 0 and
    /// z = h held there in x, y and z (those on the top face following it), the line's
    /// continuation through those faces tied in its section vectors only (its position across
    /// them is set by the two faces, the top one shifted by the shear's displacement: the
    /// shift of the images of Lees and Edwards); through the periodic faces x and y, the two
    /// ends of the line tied in all nine coordinates (the image of one is the other), so that
    /// the periodic faces carry no load of their own and the two faces carry the whole shear.
    /// (sample::apply_sample_conditions(), for the compression, also holds the crossing
    /// point's normal coordinate on the periodic face.)
    template<class Element>
    void prescribe(
        assembly::DofMap& dofs,
        const assembly::ElasticFibres<Element>& fibres,
        const Vector& reference,
        const sample::RandomSample& smp) {
        require(
            fibres.fibres() == smp.fibres.size(), "Shear: fibres", fibres.fibres(),
            "one per fibre of the sample");
        for (auto* v : {&m_bottom_x, &m_bottom_z, &m_top_x, &m_top_z}) {
            v->clear();
        }
        const double h0 = m_box.z();
        for_each_end(fibres, smp, [&](std::size_t f, int node, const sample::Face& face) {
            if (face.axis != 2) {
                return; // a periodic face: tied to the continuation below
            }
            const Index x = fibres.dof(f, node, 0);
            const Index y = fibres.dof(f, node, 1);
            const Index z = fibres.dof(f, node, 2);
            dofs.fix(y, reference[y]);
            if (face.side == 0) {
                dofs.fix(x, reference[x]);
                dofs.fix(z, reference[z]);
                m_bottom_x.push_back(x);
                m_bottom_z.push_back(z);
            } else {
                dofs.fix_motion(
                    x, [x0 = reference[x], s = *this](double l) { return x0 + s.displacement(l); });
                dofs.fix_motion(z, [z0 = reference[z], h0, s = *this](double l) {
                    return z0 - h0 * s.compression(l);
                });
                m_top_x.push_back(x);
                m_top_z.push_back(z);
            }
        });
        for (const auto& link : smp.links) {
            const int last = fibres.fibre(link.previous).nodes() - 1;
            for (int c = 0; c < 9; ++c) {
                if (link.face.axis == 2 && c < 3) {
                    continue; // set by the face conditions above
                }
                const Index master = fibres.dof(link.previous, last, c);
                const Index slave = fibres.dof(link.next, 0, c);
                dofs.tie(slave, master, reference[slave] - reference[master]);
            }
        }
    }

    /// The state at ln carried to l by the affine motion of the cell: every z scaled by the
    /// heights' ratio, then every x moved by the face's displacement times z / height.
    void affine(const Vector& qn, double ln, double l, Vector& qref) const {
        qref = qn;
        const double h = m_box.z() * (1 - compression(l));
        const double ratio = (1 - compression(l)) / (1 - compression(ln));
        const double du = displacement(l) - displacement(ln);
        for (Index i = 0; i + 2 < qref.size(); i += 9) {
            qref[i + 2] *= ratio;
            qref[i] += du * qref[i + 2] / h;
        }
    }

    /// Compression, volume fraction and shear strain; the normal and shear loads of both faces
    /// (contact plus held ends); the top face's work.
    void measure(const LoadProbe& p, IncrementRow& row) const {
        row.compression = compression(p.lambda);
        row.volume_fraction = p.initial_volume_fraction / (1 - row.compression);
        row.shear = displacement(p.lambda) / (m_box.z() * (1 - m_c0));
        const Vector& rf = *p.full_residual;
        row.load = p.plane_forces[1].z();
        row.load_bottom = -p.plane_forces[0].z();
        row.shear_load = -p.plane_forces[1].x();
        row.shear_load_bottom = p.plane_forces[0].x();
        for (const Index i : m_top_z) {
            row.load -= rf[i];
        }
        for (const Index i : m_bottom_z) {
            row.load_bottom += rf[i];
        }
        for (const Index i : m_top_x) {
            row.shear_load += rf[i];
        }
        for (const Index i : m_bottom_x) {
            row.shear_load_bottom -= rf[i];
        }
        const IncrementRow& before = *p.before;
        const double h0 = m_box.z();
        const double u = displacement(p.lambda);
        const double u_before = before.shear * h0 * (1 - m_c0);
        row.external_work =
            before.external_work
            + 0.5 * (before.load + row.load) * h0 * (row.compression - before.compression)
            + 0.5 * (before.shear_load + row.shear_load) * (u - u_before);
    }

  private:
    Vec3<double> m_box;
    double m_c0;
    double m_gamma;
    std::vector<Index> m_bottom_x, m_bottom_z, m_top_x, m_top_z;
};

/// Runs the shear of one sample (Shear after the compression s.compression, to the shear
/// s.shear) with Durville's laws, as run_compression() does the compression.
template<
    beam::BeamElement Element = beam::QuadraticBeam,
    solver::LinearSolver Linear = solver::SymmetricPatternLu,
    search::BroadPhase Broad = search::CellSweep>
CompressionResult run_shear(
    const CompressionSettings& s,
    std::ostream* progress = nullptr,
    bool resume = false,
    const RunHooks& hooks = {}) {
    s.check();
    require(s.shear > 0, "run_shear: shear", s.shear, "> 0");
    return run_with_durville_laws<Element, Linear, Broad>(
        Shear(s.sample.box, s.compression, s.shear), s, progress, resume, hooks);
}

} // namespace tangle::experiment
