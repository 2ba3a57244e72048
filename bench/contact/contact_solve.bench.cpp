// Contact-friction solve benchmarks: the contact term's assembly per contact element (its hot
// loop), and the two-ply rope (tests/support/rope.hpp) solved with the two-level contact loop
// as its mesh grows: Newton iterations and wall time per increment.
//
//   ./build/release/bench/bench_contact_solve

#include "support/rope.hpp"

#include <tangle/tangle.hpp>

#include <benchmark/benchmark.h>

using namespace tangle;
using Beam = beam::QuadraticBeam;

namespace {

/// Residual and tangent of the contact term alone, per contact element, on a converged rope.
void BM_contact_assembly(benchmark::State& state) {
    const double r = 0.02;
    const beam::TwoLawKirchhoff<double> mat(1.0, 0.3);
    // Two parallel fibres overlapping by 0.1 r over their whole length: one long zone.
    const int n_el = static_cast<int>(state.range(0));
    assembly::ElasticFibres<Beam> fibres(
        {beam::make_straight_fibre<Beam>({0, 0, 0}, {1, 0, 0}, n_el, r, mat),
         beam::make_straight_fibre<Beam>({0, 0, 1.9 * r}, {1, 0, 1.9 * r}, n_el, r, mat)});
    using Term =
        contact::FibreContact<Beam, contact::RegularizedPenalty, contact::RegularizedCoulomb>;
    Term term(
        fibres, geometry::PeriodicCell::open(Vec3<double>::Constant(4)),
        contact::RegularizedPenalty(0.01 * r), contact::RegularizedCoulomb(0.2, 0.01 * r),
        contact::ContactSettings{.penalty = 1.0});
    Vector q = fibres.reference();
    term.refresh_elements(q, 0.0);
    q.array() += 1e-5 * r; // some slip
    assembly::DofMap dofs(fibres.dofs());
    assembly::SparseSystem sys;
    sys.reset(dofs);
    term.declare(sys);
    sys.finalize_pattern();
    const bool matrix = state.range(1) != 0;
    for (auto _ : state) {
        // What the model does per assembly: the elements' state at q, then their contributions.
        term.prepare(q, 0.0);
        sys.set_zero(matrix);
        term.add_to(q, 0.0, sys);
        benchmark::DoNotOptimize(sys.residual().data());
    }
    state.counters["elements"] = static_cast<double>(term.elements().size());
    state.counters["ns_per_element"] = benchmark::Counter(
        static_cast<double>(term.elements().size()),
        benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_contact_assembly)->ArgsProduct({{64, 256}, {0, 1}})->Unit(benchmark::kMicrosecond);

/// The two-ply rope twisted by one full turn in 20 increments, per mesh and friction law.
void BM_rope(benchmark::State& state) {
    const int n_el = static_cast<int>(state.range(0));
    const bool friction = state.range(1) != 0;
    test::RopeRun run;
    for (auto _ : state) {
        run = friction
                  ? test::twist_rope<Beam>(n_el, 1.0, contact::RegularizedCoulomb(0.2, 2e-4), 0.05)
                  : test::twist_rope<Beam>(n_el, 1.0, contact::Frictionless{}, 0.05);
    }
    if (!run.completed) {
        state.SkipWithError(run.message.c_str());
        return;
    }
    int newton = 0;
    int solves = 0;
    int sets = 0;
    for (const auto& rec : run.records) {
        newton += rec.iterations;
        solves += rec.newton_solves;
        sets += rec.contact_sets;
    }
    const auto inc = static_cast<double>(run.records.size());
    state.counters["dofs"] = static_cast<double>(run.dofs);
    state.counters["increments"] = inc;
    state.counters["newton_per_inc"] = newton / inc;
    state.counters["solves_per_inc"] = solves / inc;
    state.counters["sets_per_inc"] = sets / inc;
    state.counters["ms_per_inc"] = 1e3 * run.seconds / inc;
    state.counters["min_dist_over_r"] = run.min_distance / 0.02;
    state.counters["pen_over_target"] = run.penetration_ratio;
}
BENCHMARK(BM_rope)
    ->ArgsProduct({{8, 16, 32, 64}, {0, 1}})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);

} // namespace

BENCHMARK_MAIN();
