// The whole contact detection per piece: element boxes, broad phase, proximity zones,
// intermediate geometries and contact elements, on periodic soups of quadratic fibres
// (persistent random walks, mean radius of curvature 0.27, r = 0.0166, elements of 1.5 r,
// 50 elements per fibre) at 2, 10 and 30 % volume fraction.
// Names: BM_detect<Broad>/<elements>/<percent>.
#include <tangle/contact/contact_detector.hpp>
#include <tangle/search/cell_sweep.hpp>

#include <benchmark/benchmark.h>

#include <cmath>
#include <map>
#include <memory>
#include <numbers>
#include <random>
#include <vector>

namespace {

using namespace tangle;
using Beam = beam::QuadraticBeam;

struct Sample {
    std::unique_ptr<assembly::ElasticFibres<Beam>> fibres;
    Vector q;
    geometry::PeriodicCell cell;
};

const Sample& sample(std::int64_t n_elements, std::int64_t percent) {
    static std::map<std::pair<std::int64_t, std::int64_t>, std::unique_ptr<Sample>> cache;
    auto& slot = cache[{n_elements, percent}];
    if (slot) {
        return *slot;
    }
    slot = std::make_unique<Sample>();
    const double r = 0.0166;
    const double ds = 1.5 * r;
    const double side = std::cbrt(
        static_cast<double>(n_elements) * std::numbers::pi * r * r * ds / (percent / 100.0));
    slot->cell = geometry::PeriodicCell(Vec3<double>::Constant(side));
    const beam::TwoLawKirchhoff<double> mat(1.0, 0.3);
    std::mt19937_64 g(2004);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::normal_distribution<double> gauss(0.0, 1.0);
    const double half = 0.5 * ds; // quadratic elements: nodes every half element
    const double sigma = half / (0.27 * std::sqrt(std::numbers::pi / 2));
    std::vector<beam::Fibre<Beam>> fibres;
    std::int64_t made = 0;
    while (made < n_elements) {
        const int n_el = static_cast<int>(std::min<std::int64_t>(50, n_elements - made));
        std::vector<Vec3<double>> pts;
        Vec3<double> x(u(g) * side, u(g) * side, u(g) * side);
        Vec3<double> t(gauss(g), gauss(g), gauss(g));
        t.normalize();
        pts.push_back(x);
        for (int k = 0; k < 2 * n_el; ++k) {
            Vec3<double> kick(gauss(g), gauss(g), gauss(g));
            kick -= kick.dot(t) * t;
            t = (t + sigma * kick).normalized();
            x += half * t;
            pts.push_back(x);
        }
        fibres.push_back(
            beam::make_fibre_from_nodes<Beam>(std::span<const Vec3<double>>(pts), r, mat));
        made += n_el;
    }
    slot->fibres = std::make_unique<assembly::ElasticFibres<Beam>>(std::move(fibres));
    slot->q = slot->fibres->reference();
    return *slot;
}

template<class Broad>
void BM_detect(benchmark::State& state) {
    const Sample& s = sample(state.range(0), state.range(1));
    contact::ContactDetector<Broad> det;
    contact::Detection d;
    for (auto _ : state) {
        d = det.detect(*s.fibres, s.q, s.cell);
        benchmark::DoNotOptimize(d.elements.data());
    }
    state.SetItemsProcessed(state.iterations() * state.range(0));
    state.counters["candidate_pairs"] = static_cast<double>(d.candidate_pairs);
    state.counters["zones"] = static_cast<double>(d.zones.size());
    state.counters["contact_elements"] = static_cast<double>(d.elements.size());
    state.counters["active"] = static_cast<double>(d.active());
}

} // namespace

BENCHMARK_TEMPLATE(BM_detect, search::CellSweep)
    ->Args({10000, 2})
    ->Args({10000, 10})
    ->Args({10000, 30})
    ->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
