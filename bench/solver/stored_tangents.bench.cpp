// The linear solvers on stored tangents of a real run (bench/solver/record_tangents.cpp writes
// them; scripts/bench does both): each LinearSolver model side by side on the same matrices,
// the symbolic analysis redone (analyse + factorise + solve, as at a new contact pattern) and
// reused (factorise + solve, as between two contact changes), on one and two threads.
//
//   ./build/release/bench/record_tangents results/bench/tangents
//   TANGLE_TANGENTS=results/bench/tangents ./build/release/bench/bench_stored_tangents
#include <tangle/core/parallel.hpp>
#include <tangle/io/matrix_market.hpp>
#include <tangle/solver/block_jacobi.hpp>
#include <tangle/solver/linear_solvers.hpp>
#include <tangle/solver/symmetric_pattern_lu.hpp>
#ifdef TANGLE_HAVE_MUMPS
#include <tangle/solver/mumps.hpp>
#endif

#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

using namespace tangle;

namespace {

/// BiCGSTAB with blocks of 32 and of 256 nodes' unknowns (pieces of fibres).
struct BlockJacobi32 : solver::BlockJacobiBicgstab {
    BlockJacobi32() : solver::BlockJacobiBicgstab(9 * 32) {}
};
struct BlockJacobi256 : solver::BlockJacobiBicgstab {
    BlockJacobi256() : solver::BlockJacobiBicgstab(9 * 256) {}
};
/// The same blocks of 32 nodes with the coarse space of the slowest errors (18 modes per
/// block, 20 relaxation sweeps).
struct TwoLevel32 : solver::TwoLevelBicgstab {
    TwoLevel32() : solver::TwoLevelBicgstab(9 * 32) {}
};

template<class Linear>
void iteration_counters(benchmark::State& state, const Linear& s) {
    if constexpr (requires { s.iterations(); }) {
        state.counters["iterations"] = static_cast<double>(s.iterations());
    }
}

struct Tangent {
    std::string name;
    solver::SparseMatrix a;
    Vector b;
};

template<class Linear>
void configure(Linear& s) {
    if constexpr (requires { s.setPivotThreshold(0.01); }) {
        s.setPivotThreshold(0.01); // as solver::Factorization sets SparseLU's
    }
}

template<class Linear>
void BM_analyse_factorise_solve(benchmark::State& state, const Tangent* t, int threads) {
    const parallel::ScopedThreads scope(threads);
    Linear s; // one solver, as Newton keeps it: its buffers persist across analyses
    configure(s);
    Vector x;
    for (auto _ : state) {
        s.analyzePattern(t->a);
        s.factorize(t->a);
        x = s.solve(t->b);
        benchmark::DoNotOptimize(x.data());
    }
    state.counters["unknowns"] = static_cast<double>(t->a.rows());
    state.counters["entries"] = static_cast<double>(t->a.nonZeros());
    state.counters["residual"] = (t->a * x - t->b).norm() / t->b.norm();
    iteration_counters(state, s);
}

template<class Linear>
void BM_factorise_solve(benchmark::State& state, const Tangent* t, int threads) {
    const parallel::ScopedThreads scope(threads);
    Linear s;
    configure(s);
    s.analyzePattern(t->a);
    Vector x;
    for (auto _ : state) {
        s.factorize(t->a);
        x = s.solve(t->b);
        benchmark::DoNotOptimize(x.data());
    }
    state.counters["residual"] = (t->a * x - t->b).norm() / t->b.norm();
    iteration_counters(state, s);
}

template<class Linear>
void register_solver(const std::string& solver, const Tangent* t) {
    for (const int threads : {1, 2}) {
        const std::string tail =
            "/" + solver + "/" + t->name + "/threads:" + std::to_string(threads);
        benchmark::RegisterBenchmark(
            ("analyse+factorise+solve" + tail).c_str(), BM_analyse_factorise_solve<Linear>, t,
            threads)
            ->Unit(benchmark::kMillisecond)
            ->UseRealTime();
        benchmark::RegisterBenchmark(
            ("factorise+solve" + tail).c_str(), BM_factorise_solve<Linear>, t, threads)
            ->Unit(benchmark::kMillisecond)
            ->UseRealTime();
    }
}

} // namespace

int main(int argc, char** argv) {
    benchmark::Initialize(&argc, argv);
    const char* env = std::getenv("TANGLE_TANGENTS");
    const std::filesystem::path dir = env != nullptr ? env : "results/bench/tangents";
    std::vector<std::filesystem::path> files;
    if (std::filesystem::is_directory(dir)) {
        for (const auto& e : std::filesystem::directory_iterator(dir)) {
            if (e.path().extension() == ".mtx") {
                files.push_back(e.path());
            }
        }
    }
    std::sort(files.begin(), files.end());
    if (files.empty()) {
        std::cerr << "bench_stored_tangents: no .mtx files in " << dir
                  << " (write them with record_tangents, or set TANGLE_TANGENTS)\n";
        return 2;
    }
    std::vector<std::unique_ptr<Tangent>> tangents;
    for (const auto& f : files) {
        auto t = std::make_unique<Tangent>();
        t->name = f.stem().string();
        t->a = io::read_matrix_market(f);
        t->b = Vector::Ones(t->a.rows());
        tangents.push_back(std::move(t));
    }
    for (const auto& t : tangents) {
        register_solver<solver::SymmetricPatternLu>("SymmetricPatternLu", t.get());
        register_solver<solver::Lu>("SparseLU", t.get());
        register_solver<BlockJacobi32>("BlockJacobi32-BiCGSTAB", t.get());
        register_solver<BlockJacobi256>("BlockJacobi256-BiCGSTAB", t.get());
        register_solver<TwoLevel32>("TwoLevel32-BiCGSTAB", t.get());
#ifdef TANGLE_HAVE_MUMPS
        register_solver<solver::Mumps>("MUMPS", t.get());
#endif
    }
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
}
