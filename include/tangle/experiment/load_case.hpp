#pragma once
/// @file
/// @brief The LoadCase concept: what a quasi-static loading of a random periodic sample tells
/// the driver (run_quasi_static()), the cell and the rigid planes as functions of the load
/// factor, the prescribed motions, the measured loads and the affine reference of the viscous
/// regularisation.

#include <tangle/assembly/dof_map.hpp>
#include <tangle/assembly/elastic_fibres.hpp>
#include <tangle/bc/held_end_friction.hpp>
#include <tangle/beam/concepts.hpp>
#include <tangle/contact/plane_contact.hpp>
#include <tangle/core/types.hpp>
#include <tangle/experiment/results.hpp>
#include <tangle/geometry/periodic_cell.hpp>
#include <tangle/sample/random_sample.hpp>

#include <concepts>
#include <string_view>
#include <vector>

namespace tangle::experiment {

/// The state of a converged increment as a load case measures it.
struct LoadProbe {
    double lambda = 0; ///< load factor, 0 to 1
    /// Residual of every DOF at the converged state: at a prescribed DOF, the force the fibres
    /// exert on their support there.
    const Vector* full_residual = nullptr;
    /// Force of the fibres on each of the case's planes (LoadCase::planes()), in their order:
    /// their contact, and the friction of the ends held on them (bc::Hold::plane); the held
    /// ends' reactions are in full_residual.
    std::vector<Vec3<double>> plane_forces;
    /// The previous row (a default row before the first increment): the work done so far.
    const IncrementRow* before = nullptr;
    double initial_volume_fraction = 0; ///< of the generated sample
};

/// Calls f(fibre, node, face) for both ends of every fibre of @p smp (node 0 and its last),
/// with the face of the box the end lies on: what the load cases' prescribe() hold.
template<class Element, class F>
void for_each_end(
    const assembly::ElasticFibres<Element>& fibres, const sample::RandomSample& smp, F&& f) {
    for (std::size_t k = 0; k < smp.fibres.size(); ++k) {
        f(k, 0, smp.fibres[k].start_face);
        f(k, fibres.fibre(k).nodes() - 1, smp.fibres[k].end_face);
    }
}

/// A loading of a random periodic sample, driven by the load factor lambda from 0 to 1.
/// - name(): the quantity that lambda drives, as the messages call it ("compression");
/// - loaded_sample(generated): the sample the case loads, from the generated one (the same, or
///   without what the case's conditions cannot hold);
/// - target(): that quantity at lambda = 1; the stepping settings (first, largest, smallest
///   step) are in its units, and the viscous regularisation's time scale is it;
/// - cell(lambda): the periodic cell (its lengths and periodic directions);
/// - planes(): the rigid planes the fibres touch, each with its motion (point(lambda));
/// - prescribe(dofs, fibres, reference, sample): the periodic ties and the conditions on the
///   fibre ends (fixed or moving with lambda); the case keeps what measure() needs (the DOFs
///   whose reactions are loads);
/// - affine(q_previous, lambda_previous, lambda, q_reference): the previous converged state
///   carried by the case's affine motion to lambda (the reference of the viscous forces);
/// - measure(probe, row): the row's quantity (IncrementRow::compression) and volume fraction,
///   its loads (IncrementRow::load, load_bottom) and the external work since the start;
/// - friction_holds(): after prescribe(), the held fibre ends that slide on their plane with
///   the contacts' friction (bc::HeldEndFriction; none where the ends are tied or clamped).
template<class C, class Element>
concept LoadCase = beam::BeamElement<Element> && std::copy_constructible<C>
                   && requires(
                       C& c,
                       const C& cc,
                       double lambda,
                       assembly::DofMap& dofs,
                       const assembly::ElasticFibres<Element>& fibres,
                       const Vector& q,
                       Vector& out,
                       const sample::RandomSample& smp,
                       const LoadProbe& probe,
                       IncrementRow& row) {
                          { cc.name() } -> std::convertible_to<std::string_view>;
                          { cc.target() } -> std::convertible_to<double>;
                          { cc.loaded_sample(smp) } -> std::same_as<sample::RandomSample>;
                          { cc.cell(lambda) } -> std::same_as<geometry::PeriodicCell>;
                          { cc.planes() } -> std::same_as<std::vector<contact::RigidPlane>>;
                          c.prescribe(dofs, fibres, q, smp);
                          cc.affine(q, lambda, lambda, out);
                          cc.measure(probe, row);
                          { cc.friction_holds() } -> std::convertible_to<std::vector<bc::Hold>>;
                      };

/// The quantity that name() calls it at load factor @p lambda: along a path with turns (a
/// case with cycling() and compression(lambda), cycling) the compression the path reaches
/// there, otherwise target() x lambda (lambda is then proportional to the quantity).
template<class C>
double case_value(const C& c, double lambda) {
    if constexpr (requires {
                      c.cycling();
                      c.compression(lambda);
                  }) {
        if (c.cycling()) {
            return c.compression(lambda);
        }
    }
    return c.target() * lambda;
}

} // namespace tangle::experiment
