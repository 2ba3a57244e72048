// The linear solve of Newton's steps on fibre-network tangents: Eigen's SparseLU (COLAMD, row
// exchanges, pivot threshold 0.01) against SymmetricPatternLu (AMD on A + A^T, no row
// exchanges), and the compression of the small test sample (box 0.5, 10 fibres) with each.
//
//   ./build/release/bench/bench_linear_solve
//
// The paper sample's tangent at 85 % compression (16634 unknowns, 1.4e6 entries), for
// comparison: factors of 6.4e6 entries factorised in 258 ms by SparseLU, 2.7e6 entries in
// 38 ms by the supernodal SymmetricPatternLu (127 ms column by column; docs/solver.md).
#include <tangle/experiment/compression.hpp>
#include <tangle/tangle.hpp>

#ifdef TANGLE_HAVE_MUMPS
#include <tangle/solver/mumps.hpp>
#endif

#include <benchmark/benchmark.h>

#include <random>
#include <vector>

using namespace tangle;

namespace {

/// Chains of 9 x 9 node blocks (fibres; each node's unknowns coupled with each other) with
/// `couplings` contact blocks between nodes of nearby chains, a skew part of 1e-3 on the
/// contacts: the structure of a fibre network's tangent.
solver::SparseMatrix network(int chains, int nodes, int couplings) {
    std::mt19937 gen(7);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    std::vector<Eigen::Triplet<double>> t;
    auto block = [&](int a, int b, double scale, double skew) {
        for (int i = 0; i < 9; ++i) {
            for (int j = 0; j < 9; ++j) {
                const double v = scale * u(gen);
                const double w = skew * u(gen);
                t.emplace_back(9 * a + i, 9 * b + j, v + w);
                t.emplace_back(9 * b + j, 9 * a + i, v - w);
            }
        }
    };
    for (int c = 0; c < chains; ++c) {
        for (int k = 0; k + 1 < nodes; ++k) {
            block(c * nodes + k, c * nodes + k + 1, 0.1, 0.0);
        }
        block(c * nodes + nodes - 1, c * nodes, 0.1, 0.0); // periodic: a closed line
    }
    for (int k = 0; k < chains * nodes; ++k) {
        block(k, k, 0.05, 0.0);
    }
    std::uniform_int_distribution<int> node(0, nodes - 1);
    std::uniform_int_distribution<int> chain(0, chains - 1);
    for (int k = 0; k < couplings; ++k) {
        // Contacts between chains whose index differs by a few: a spatially local network.
        const int c1 = chain(gen);
        const int c2 = (c1 + 1 + static_cast<int>(gen() % 4)) % chains;
        block(c1 * nodes + node(gen), c2 * nodes + node(gen), 0.05, 5e-5);
    }
    const int n = 9 * chains * nodes;
    for (int i = 0; i < n; ++i) {
        t.emplace_back(i, i, 4.0 + u(gen));
    }
    solver::SparseMatrix a(n, n);
    a.setFromTriplets(t.begin(), t.end());
    a.makeCompressed();
    return a;
}

template<class Linear>
void BM_factorize(benchmark::State& state) {
    const auto a = network(42, static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
    solver::Factorization<Linear> lin;
    const Vector b = Vector::Ones(a.rows());
    Vector x;
    for (auto _ : state) {
        lin.factorize(a, 1); // the pattern analysed once, as in Newton
        lin.solve(b, x);
        benchmark::DoNotOptimize(x.data());
    }
    state.counters["dofs"] = static_cast<double>(a.rows());
    state.counters["entries"] = static_cast<double>(a.nonZeros());
    state.counters["residual"] = (a * x - b).norm() / b.norm();
    if constexpr (requires { lin.solver().nnzL(); }) {
        state.counters["factor_entries"] =
            static_cast<double>(lin.solver().nnzL() + lin.solver().nnzU());
    } else if constexpr (requires { lin.solver().factor_entries(); }) {
        state.counters["factor_entries"] = lin.solver().factor_entries();
    } else {
        state.counters["factor_entries"] = static_cast<double>(lin.solver().nonZeros());
        state.counters["supernodes"] = static_cast<double>(lin.solver().supernodes());
    }
}
BENCHMARK(BM_factorize<solver::Lu>)
    ->ArgsProduct({{15, 45}, {100, 400}})
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_factorize<solver::SymmetricPatternLu>)
    ->ArgsProduct({{15, 45}, {100, 400}})
    ->Unit(benchmark::kMillisecond);
#ifdef TANGLE_HAVE_MUMPS
BENCHMARK(BM_factorize<solver::Mumps>)
    ->ArgsProduct({{15, 45}, {100, 400}})
    ->Unit(benchmark::kMillisecond);
#endif

/// The symbolic analysis alone (ordering, elimination tree, supernodes, value targets), as
/// redone when the contact set leaves the analysed pattern.
void BM_analyze(benchmark::State& state) {
    const auto a = network(42, static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
    solver::SymmetricPatternLu lu;
    for (auto _ : state) {
        lu.analyzePattern(a);
        benchmark::DoNotOptimize(lu.supernodes());
    }
    state.counters["dofs"] = static_cast<double>(a.rows());
    state.counters["entries"] = static_cast<double>(a.nonZeros());
    state.counters["groups"] = static_cast<double>(lu.groups());
    state.counters["supernodes"] = static_cast<double>(lu.supernodes());
}
BENCHMARK(BM_analyze)->ArgsProduct({{15, 45}, {100, 400}})->Unit(benchmark::kMillisecond);

/// The small test sample compressed to 30 %: the whole solver with each linear solver.
template<class Linear>
void BM_compression_small(benchmark::State& state) {
    experiment::CompressionSettings s;
    s.sample.box = Vec3<double>::Constant(0.5);
    s.sample.seed = 2;
    s.element_length = 0.05;
    s.compression = 0.3;
    s.initial_step = 0.01;
    s.max_step = 0.02;
    s.output_every = 0;
    s.checkpoint_every = 0;
    experiment::CompressionResult r;
    for (auto _ : state) {
        r = experiment::run_compression<beam::QuadraticBeam, Linear>(s);
    }
    if (!r.completed) {
        state.SkipWithError(r.message.c_str());
        return;
    }
    state.counters["dofs"] = static_cast<double>(r.dofs);
    state.counters["increments"] = static_cast<double>(r.rows.size());
    state.counters["newton"] = static_cast<double>(r.iterations);
    state.counters["final_load"] = r.rows.back().load;
}
BENCHMARK(BM_compression_small<solver::Lu>)->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_compression_small<solver::SymmetricPatternLu>)
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);

} // namespace

BENCHMARK_MAIN();
