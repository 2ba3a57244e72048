#pragma once
// A run's curves.csv as text, shared by the driver's test suites.

#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace tangle::test {

// The CSV without its wall-time column, the last one (the only one that may differ between
// two runs of the same settings).
inline std::string curve_without_time(const std::filesystem::path& csv) {
    std::ifstream in(csv);
    REQUIRE(in);
    std::ostringstream out;
    std::string line;
    while (std::getline(in, line)) {
        out << line.substr(0, line.rfind(',')) << '\n';
    }
    return out.str();
}

} // namespace tangle::test
