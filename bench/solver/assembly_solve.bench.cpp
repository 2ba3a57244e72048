// Assembly (residual + tangent into the reused pattern, on one thread and on two) and sparse
// LDLT solve per DOF, and the full roll-up of an 80-element cantilever to a closed circle
// (compare: Project Chrono's ANCF 3333 static solver, about 0.56 s for 80 elements at a tip
// error of 1e-3 L).
#include <tangle/core/parallel.hpp>
#include <tangle/solver/load_stepping.hpp>

#include <benchmark/benchmark.h>

#include <cmath>
#include <numbers>
#include <support/cantilever.hpp>

namespace {

using namespace tangle;
using Element = beam::QuadraticBeam;

test::CantileverModel<Element> make(int n_el) {
    const beam::TwoLawKirchhoff<double> mat(1.0, 0.3);
    return test::make_cantilever<Element>(1.0, 1e-3, n_el, mat, true, Vec3<double>::UnitZ(), 0.0);
}

void BM_assemble(benchmark::State& state) {
    const parallel::ScopedThreads threads(static_cast<int>(state.range(1)));
    auto model = make(static_cast<int>(state.range(0)));
    Vector q = model.initial_guess();
    q.array() += 1e-4;
    model.assemble(q, 1.0, true);
    for (auto _ : state) {
        model.assemble(q, 1.0, true);
        benchmark::DoNotOptimize(model.residual().data());
    }
    state.SetItemsProcessed(state.iterations() * model.size());
    state.counters["dofs"] = static_cast<double>(model.size());
}

void BM_factorize_solve(benchmark::State& state) {
    auto model = make(static_cast<int>(state.range(0)));
    Vector q = model.initial_guess();
    model.assemble(q, 1.0, true);
    solver::Factorization<solver::Ldlt> lin;
    Vector x;
    Vector b = Vector::Ones(model.size());
    for (auto _ : state) {
        lin.factorize(model.matrix(), model.system().pattern_version());
        lin.solve(b, x);
        benchmark::DoNotOptimize(x.data());
    }
    state.SetItemsProcessed(state.iterations() * model.size());
    state.counters["dofs"] = static_cast<double>(model.size());
}

void BM_rollup(benchmark::State& state) {
    const int n_el = static_cast<int>(state.range(0));
    double err = 0;
    int iterations = 0;
    for (auto _ : state) {
        const beam::TwoLawKirchhoff<double> mat(1.0, 0.3);
        const double r = 1e-3;
        const double ei = std::numbers::pi * std::pow(r, 4) / 4;
        auto model = test::make_cantilever<Element>(
            1.0, r, n_el, mat, true, Vec3<double>::UnitZ(), 2 * std::numbers::pi * ei);
        solver::SteppingOptions so;
        so.initial_step = 0.1;
        so.max_step = 0.1;
        solver::NewtonOptions no;
        no.line_search = false;
        solver::SteppingReport rep;
        const Vector q = test::solve_to_end(model, so, no, &rep);
        const auto& fibres = model.term<assembly::ElasticFibres<Element>>();
        err = q.segment<3>(fibres.dof(0, fibres.fibre(0).nodes() - 1, 0)).norm();
        iterations = rep.total_iterations;
    }
    state.counters["tip_error_over_L"] = err;
    state.counters["newton_iterations"] = iterations;
}

} // namespace

BENCHMARK(BM_assemble)
    ->ArgsProduct({{16, 64, 256, 1024, 4096}, {1, 2}})
    ->ArgNames({"elements", "threads"})
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_factorize_solve)->RangeMultiplier(4)->Range(16, 4096)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_rollup)->Arg(10)->Arg(20)->Arg(40)->Arg(80)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
