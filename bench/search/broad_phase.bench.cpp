// The contact-search hot loop: broad phases on periodic fibre soups (persistent random walks,
// mean radius of curvature 0.27, radius 0.0166, pieces of 1.5 r, boxes inflated by 1.1 r)
// from 10^4 to 10^6 pieces at 2, 10 and 30 % volume fraction, side by side with CGAL's
// box_self_intersection_d at its best cutoff on the same boxes (with the ghost copies it needs
// for periodicity). Names: BM_<what><Model>/<pieces>/<percent>. Every model's sorted pair set
// is checked against the CellGrid's (and the CellGrid's against BruteForce at 10^4) before
// timing; a mismatch aborts the benchmark with an error.
#include <tangle/search.hpp>

#include <benchmark/benchmark.h>

#include <support/fibre_soup.hpp>

#ifdef TANGLE_HAVE_CGAL
#include <CGAL/Bbox_3.h>
#include <CGAL/box_intersection_d.h>
#endif

#include <algorithm>
#include <chrono>
#include <map>
#include <memory>
#include <random>
#include <utility>
#include <vector>

namespace {

using namespace tangle;
using namespace tangle::search;

struct Case {
    test::Soup soup;
    SearchSettings settings;
    std::vector<CandidatePair> reference; // sorted, from CellGrid
};

const Case& soup_case(std::int64_t n, std::int64_t percent) {
    static std::map<std::pair<std::int64_t, std::int64_t>, std::unique_ptr<Case>> cache;
    auto& slot = cache[{n, percent}];
    if (!slot) {
        slot = std::make_unique<Case>();
        slot->soup = test::make_soup(static_cast<std::size_t>(n), percent / 100.0, true, 2004);
        slot->settings.exclusion_length = 3 * slot->soup.radius;
        CellGrid grid;
        grid.build(slot->soup.pieces, slot->soup.cell, slot->settings);
        grid.find_pairs(slot->reference);
        std::sort(slot->reference.begin(), slot->reference.end());
        if (n <= 10000) {
            BruteForce bf;
            bf.build(slot->soup.pieces, slot->soup.cell, slot->settings);
            std::vector<CandidatePair> all;
            bf.find_pairs(all);
            std::sort(all.begin(), all.end());
            if (all != slot->reference) {
                slot->reference.clear(); // makes every benchmark of this case fail loudly
            }
        }
    }
    return *slot;
}

template<class B>
bool agrees(B& bp, const Case& c) {
    bp.build(c.soup.pieces, c.soup.cell, c.settings);
    std::vector<CandidatePair> out;
    bp.find_pairs(out);
    std::sort(out.begin(), out.end());
    return !c.reference.empty() && out == c.reference;
}

void set_counters(benchmark::State& state, std::size_t pieces, std::size_t pairs) {
    state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * pieces));
    state.counters["pairs"] = static_cast<double>(pairs);
    state.counters["ns_per_piece"] = benchmark::Counter(
        static_cast<double>(pieces) * 1e-9,
        benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

/// Full rebuild: build + find_pairs, buffers kept across calls.
template<class B>
void BM_rebuild(benchmark::State& state) {
    const Case& c = soup_case(state.range(0), state.range(1));
    B bp;
    if (!agrees(bp, c)) {
        state.SkipWithError("pair set differs from the reference");
        return;
    }
    std::vector<CandidatePair> out;
    out.reserve(c.reference.size());
    bp.find_pairs(out); // touches the output's pages once, outside the timing
    for (auto _ : state) {
        out.clear();
        bp.build(c.soup.pieces, c.soup.cell, c.settings);
        bp.find_pairs(out);
        benchmark::DoNotOptimize(out.data());
    }
    set_counters(state, c.soup.pieces.size(), out.size());
    state.counters["bytes_per_piece"] =
        static_cast<double>(bp.memory_bytes()) / static_cast<double>(c.soup.pieces.size());
}

/// Query only, on a built structure.
template<class B>
void BM_find(benchmark::State& state) {
    const Case& c = soup_case(state.range(0), state.range(1));
    B bp;
    if (!agrees(bp, c)) {
        state.SkipWithError("pair set differs from the reference");
        return;
    }
    std::vector<CandidatePair> out;
    out.reserve(c.reference.size());
    bp.find_pairs(out); // touches the output's pages once, outside the timing
    for (auto _ : state) {
        out.clear();
        bp.find_pairs(out);
        benchmark::DoNotOptimize(out.data());
    }
    set_counters(state, c.soup.pieces.size(), out.size());
}

/// Amortised per-step cost with a Verlet skin of half a radius: every step moves each piece by
/// a fixed drift of |d|_inf = margin / 20 (a Newton iteration or a small increment), the list is
/// rebuilt when a piece has moved more than margin / 2, i.e. every 10 steps.
template<class B>
void BM_verlet_step(benchmark::State& state) {
    const Case& c = soup_case(state.range(0), state.range(1));
    std::vector<Piece> pieces = c.soup.pieces;
    const double margin = 0.5 * c.soup.radius;
    std::vector<Vec3<double>> drift(pieces.size());
    std::mt19937_64 g(5);
    std::uniform_real_distribution<double> u(-1, 1);
    for (auto& d : drift) {
        d = Vec3<double>(u(g), u(g), u(g)) * (margin / 20);
    }
    VerletList<B> verlet(margin);
    verlet.update(pieces, c.soup.cell, c.settings);
    for (auto _ : state) {
        for (std::size_t i = 0; i < pieces.size(); ++i) {
            pieces[i].box.lo += drift[i];
            pieces[i].box.hi += drift[i];
        }
        verlet.update(pieces, c.soup.cell, c.settings);
        benchmark::DoNotOptimize(verlet.pairs().data());
    }
    set_counters(state, pieces.size(), verlet.pairs().size());
    state.counters["rebuilds"] = static_cast<double>(verlet.rebuilds());
}

#ifdef TANGLE_HAVE_CGAL
using CgalBox = CGAL::Box_intersection_d::
    Box_with_info_d<double, 3, std::int32_t, CGAL::Box_intersection_d::ID_EXPLICIT>;

/// One CGAL run: ghost copies, boxes, box_self_intersection_d, then the same canonical,
/// exclusion and exact tests as our models on each reported box pair.
std::size_t cgal_pairs(
    const Case& c,
    std::ptrdiff_t cutoff,
    std::vector<search::detail::ImageCopy>& copies,
    std::vector<CgalBox>& boxes,
    std::vector<CandidatePair>& out) {
    search::detail::make_image_copies(c.soup.pieces, c.soup.cell, copies);
    boxes.clear();
    for (std::size_t i = 0; i < copies.size(); ++i) {
        const auto& b = copies[i].box;
        boxes.emplace_back(
            CGAL::Bbox_3(b.lo.x(), b.lo.y(), b.lo.z(), b.hi.x(), b.hi.y(), b.hi.z()),
            static_cast<std::int32_t>(i));
    }
    out.clear();
    auto callback = [&](const CgalBox& x, const CgalBox& y) {
        search::detail::test_copy_pair(
            copies[static_cast<std::size_t>(x.info())], copies[static_cast<std::size_t>(y.info())],
            c.soup.pieces, c.soup.cell, c.settings, out);
    };
    CGAL::box_self_intersection_d(boxes.begin(), boxes.end(), callback, cutoff);
    return out.size();
}

void BM_rebuild_Cgal(benchmark::State& state) {
    const Case& c = soup_case(state.range(0), state.range(1));
    std::vector<search::detail::ImageCopy> copies;
    std::vector<CgalBox> boxes;
    std::vector<CandidatePair> out;
    // Best cutoff for this size and density (swept once, outside the timing).
    std::ptrdiff_t best = 10;
    double best_t = 1e300;
    for (std::ptrdiff_t cutoff : {10, 100, 300, 1000, 3000, 10000, 30000}) {
        const auto t0 = std::chrono::steady_clock::now();
        cgal_pairs(c, cutoff, copies, boxes, out);
        const double t =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        if (t < best_t) {
            best_t = t;
            best = cutoff;
        }
    }
    cgal_pairs(c, best, copies, boxes, out);
    std::sort(out.begin(), out.end());
    if (c.reference.empty() || out != c.reference) {
        state.SkipWithError("CGAL pair set differs from the reference");
        return;
    }
    for (auto _ : state) {
        cgal_pairs(c, best, copies, boxes, out);
        benchmark::DoNotOptimize(out.data());
    }
    set_counters(state, c.soup.pieces.size(), out.size());
    state.counters["cutoff"] = static_cast<double>(best);
    state.counters["bytes_per_piece"] = static_cast<double>(
                                            boxes.capacity() * sizeof(CgalBox) * 2
                                            + copies.capacity() * sizeof(search::detail::ImageCopy))
                                        / static_cast<double>(c.soup.pieces.size());
    state.counters["ghosts_percent"] =
        100.0
        * (static_cast<double>(copies.size()) / static_cast<double>(c.soup.pieces.size()) - 1);
}
#endif

void sizes(benchmark::internal::Benchmark* b, std::int64_t max_n) {
    for (std::int64_t n : {10000, 100000, 1000000}) {
        if (n > max_n) {
            continue;
        }
        for (std::int64_t pct : {2, 10, 30}) {
            b->Args({n, pct});
        }
    }
    b->Unit(benchmark::kMillisecond)->MinTime(0.5);
}

} // namespace

BENCHMARK_TEMPLATE(BM_rebuild, CellSweep)->Apply([](auto* b) { sizes(b, 1000000); });
BENCHMARK_TEMPLATE(BM_rebuild, CellGrid)->Apply([](auto* b) { sizes(b, 1000000); });
BENCHMARK_TEMPLATE(BM_rebuild, Bvh)->Apply([](auto* b) { sizes(b, 1000000); });
BENCHMARK_TEMPLATE(BM_rebuild, SweepAndPrune)->Apply([](auto* b) { sizes(b, 100000); });
BENCHMARK_TEMPLATE(BM_find, CellSweep)->Apply([](auto* b) { sizes(b, 1000000); });
BENCHMARK_TEMPLATE(BM_find, CellGrid)->Apply([](auto* b) { sizes(b, 1000000); });
BENCHMARK_TEMPLATE(BM_verlet_step, CellSweep)->Apply([](auto* b) { sizes(b, 1000000); });
BENCHMARK_TEMPLATE(BM_verlet_step, CellGrid)->Apply([](auto* b) { sizes(b, 1000000); });
#ifdef TANGLE_HAVE_CGAL
BENCHMARK(BM_rebuild_Cgal)->Apply([](auto* b) { sizes(b, 1000000); });
#endif

BENCHMARK_MAIN();
