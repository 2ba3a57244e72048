// Per-element cost of the enriched beam kernels (energy, forces, forces + tangent) and of the
// one-time operator construction, for P = 1, 2, 3, on a curved, deformed element.
#include <tangle/beam/enriched_beam.hpp>
#include <tangle/beam/fibre.hpp>

#include <benchmark/benchmark.h>

#include <cmath>
#include <random>

namespace {

using namespace tangle;
using namespace tangle::beam;

template<class Element>
struct Fixture {
    Element element;
    typename Element::NodalVector q;

    static Element make() {
        const TwoLawKirchhoff<double> mat(1.0, 0.3);
        auto arc = [](double t) -> Vec3<double> {
            return {std::cos(0.1 * t), std::sin(0.1 * t), 0.02 * t};
        };
        return make_fibre<Element>(arc, 1, 0.0166, mat).element(0);
    }
    Fixture() : element(make()), q(element.reference()) {
        std::mt19937 g(7);
        std::uniform_real_distribution<double> u(-1e-3, 1e-3);
        for (int i = 0; i < Element::dofs; ++i) {
            q[i] += u(g);
        }
    }
};

template<class Element>
void BM_energy(benchmark::State& state) {
    Fixture<Element> f;
    for (auto _ : state) {
        benchmark::DoNotOptimize(f.element.energy(f.q));
    }
    state.SetItemsProcessed(state.iterations());
}

template<class Element>
void BM_forces(benchmark::State& state) {
    Fixture<Element> f;
    typename Element::NodalVector out;
    for (auto _ : state) {
        f.element.internal_forces(f.q, out);
        benchmark::DoNotOptimize(out.data());
        benchmark::ClobberMemory();
    }
    state.SetItemsProcessed(state.iterations());
}

template<class Element>
void BM_forces_and_tangent(benchmark::State& state) {
    Fixture<Element> f;
    typename Element::NodalVector out;
    typename Element::NodalMatrix k;
    for (auto _ : state) {
        f.element.tangent(f.q, out, k);
        benchmark::DoNotOptimize(k.data());
        benchmark::ClobberMemory();
    }
    state.SetItemsProcessed(state.iterations());
}

template<class Element>
void BM_setup(benchmark::State& state) {
    for (auto _ : state) {
        benchmark::DoNotOptimize(Fixture<Element>::make());
    }
    state.SetItemsProcessed(state.iterations());
}

} // namespace

BENCHMARK_TEMPLATE(BM_energy, LinearBeam)->Unit(benchmark::kNanosecond);
BENCHMARK_TEMPLATE(BM_energy, QuadraticBeam)->Unit(benchmark::kNanosecond);
BENCHMARK_TEMPLATE(BM_energy, CubicBeam)->Unit(benchmark::kNanosecond);
BENCHMARK_TEMPLATE(BM_forces, LinearBeam)->Unit(benchmark::kNanosecond);
BENCHMARK_TEMPLATE(BM_forces, QuadraticBeam)->Unit(benchmark::kNanosecond);
BENCHMARK_TEMPLATE(BM_forces, CubicBeam)->Unit(benchmark::kNanosecond);
BENCHMARK_TEMPLATE(BM_forces_and_tangent, LinearBeam)->Unit(benchmark::kNanosecond);
BENCHMARK_TEMPLATE(BM_forces_and_tangent, QuadraticBeam)->Unit(benchmark::kNanosecond);
BENCHMARK_TEMPLATE(BM_forces_and_tangent, CubicBeam)->Unit(benchmark::kNanosecond);
BENCHMARK_TEMPLATE(BM_setup, LinearBeam)->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_setup, QuadraticBeam)->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_setup, CubicBeam)->Unit(benchmark::kMicrosecond);

BENCHMARK_MAIN();
