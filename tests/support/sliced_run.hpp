#pragma once
// A compression run in slices of one increment, each resumed from the checkpoint the last one
// left, checked against the uninterrupted run: the exact-resume tests of the driver's suites.

#include <tangle/experiment/compression.hpp>
#include <tangle/experiment/settings.hpp>

#include <doctest/doctest.h>

#include <fstream>
#include <support/curves.hpp>

namespace tangle::test {

// Runs @p sliced (its output folder fresh) one increment at a time, each run resumed from the
// settings and checkpoint the last one wrote, and checks it against @p whole, the same settings
// run at once into another folder, with result @p a: as many runs as increments, the same
// curves.csv but for the times, the same final configuration bit for bit.
inline void check_sliced_run(
    experiment::CompressionSettings sliced,
    const experiment::CompressionSettings& whole,
    const experiment::CompressionResult& a) {
    sliced.stop_after = 1;
    auto r = experiment::run_compression(sliced);
    int runs = 1;
    while (!r.completed && runs <= 2 * static_cast<int>(a.rows.size())) {
        std::ifstream in(sliced.output / "settings.txt");
        REQUIRE(in);
        auto back = experiment::read_settings(in);
        back.output = sliced.output;
        back.stop_after = 1;
        r = experiment::run_compression(back, nullptr, true);
        ++runs;
    }
    REQUIRE(r.completed);
    CHECK(runs == static_cast<int>(a.rows.size()));
    CHECK(
        curve_without_time(sliced.output / "curves.csv")
        == curve_without_time(whole.output / "curves.csv"));
    REQUIRE(r.configuration.size() == a.configuration.size());
    CHECK(r.configuration == a.configuration);
}

} // namespace tangle::test
