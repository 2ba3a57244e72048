// The threading helpers: every item once, the parts of a region, and an exception thrown on a
// thread rethrown on the caller; without OpenMP or inside a parallel region, the calling
// thread alone.
#include <tangle/core/parallel.hpp>

#include <doctest/doctest.h>

#include <algorithm>
#include <atomic>
#include <stdexcept>
#include <vector>

// The unity build puts several test files in one translation unit: each file's names stay in
// its own namespace.
namespace TANGLE_TEST_UNIT {

using namespace tangle;

TEST_SUITE_BEGIN("core");

TEST_CASE("parallel::for_each: every item once for chunks of 1 and 4, on one thread and on two, "
          "and the first exception rethrown on the caller") {
    for (const int threads : {1, 2}) {
        for (const int chunk : {1, 4}) {
            CAPTURE(threads);
            CAPTURE(chunk);
            const parallel::ScopedThreads scope(threads);
            std::vector<int> seen(101, 0);
            parallel::for_each(
                static_cast<Index>(seen.size()),
                [&](Index i) { ++seen[static_cast<std::size_t>(i)]; }, 2, chunk);
            CHECK(std::count(seen.begin(), seen.end(), 1) == static_cast<long>(seen.size()));
            std::atomic<int> calls{0};
            CHECK_THROWS_WITH_AS(
                parallel::for_each(
                    40,
                    [&](Index i) {
                        ++calls;
                        if (i == 17) {
                            throw std::runtime_error("item 17");
                        }
                    },
                    2, chunk),
                "item 17", std::runtime_error);
            CHECK(calls.load() >= 18); // the items up to it ran (on threads, the others too)
        }
    }
}

TEST_CASE("parallel::for_each_part: each part of the region once, the threads' count of them, "
          "one part inside a parallel region, an exception rethrown on the caller") {
    for (const int threads : {1, 2}) {
        CAPTURE(threads);
        const parallel::ScopedThreads scope(threads);
        std::vector<int> seen(8, 0);
        std::atomic<Index> parts{0};
        parallel::for_each_part([&](Index part, Index count) {
            parts = count;
            ++seen[static_cast<std::size_t>(part)];
        });
        const Index n = parts.load();
        CHECK(n == (parallel::available ? threads : 1));
        for (Index p = 0; p < 8; ++p) {
            CHECK(seen[static_cast<std::size_t>(p)] == (p < n ? 1 : 0));
        }
        // Nested in a loop already on the threads: one part, on the item's thread.
        std::vector<Index> nested(6, -1);
        parallel::for_each(
            6,
            [&](Index i) {
                parallel::for_each_part(
                    [&](Index, Index count) { nested[static_cast<std::size_t>(i)] = count; });
            },
            2, 1);
        for (const Index c : nested) {
            CHECK(c == 1);
        }
        CHECK_THROWS_WITH_AS(
            parallel::for_each_part([&](Index part, Index) {
                if (part == 0) {
                    throw std::runtime_error("part 0");
                }
            }),
            "part 0", std::runtime_error);
    }
}

TEST_SUITE_END();

} // namespace TANGLE_TEST_UNIT
