// Records tangents of a real run for the stored-tangent solver benchmark
// (bench_stored_tangents): the paper's sample (seed 1, default parameters) compressed, and the
// tangent of the first increment past each of the given compressions written as a Matrix
// Market file, tangent-<compression>.mtx, in the output folder.
//
//   ./build/release/bench/record_tangents OUT [compression ...]   (default 0 0.5 0.7 0.83)
//
// About a minute on one core to 83 %; the files are 20 to 45 MB each (not committed).
#include <tangle/experiment/compression.hpp>
#include <tangle/io/matrix_market.hpp>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

int main(int argc, char** argv) {
    using namespace tangle;
    if (argc < 2) {
        std::cerr << "usage: record_tangents OUT [compression ...]\n";
        return 2;
    }
    const std::filesystem::path out = argv[1];
    std::vector<double> targets;
    for (int k = 2; k < argc; ++k) {
        char* end = nullptr;
        const double c = std::strtod(argv[k], &end);
        if (end == argv[k] || *end != '\0' || !(c >= 0 && c < 1)) {
            std::cerr << "record_tangents: compression " << argv[k]
                      << ": expected a number in [0, 1)\n";
            return 2;
        }
        targets.push_back(c);
    }
    if (targets.empty()) {
        targets = {0.0, 0.5, 0.7, 0.83};
    }
    std::filesystem::create_directories(out);
    experiment::CompressionSettings s;
    s.sample.seed = 1;
    double last = 0;
    for (const double c : targets) {
        last = std::max(last, c);
    }
    s.compression = std::min(0.9, last + 0.02);
    s.output =
        std::filesystem::path{}; // no results folder: the run writes nothing but the tangents
    s.output_every = 0;
    s.checkpoint_every = 0;
    std::vector<bool> done(targets.size(), false);
    experiment::RunHooks hooks;
    hooks.increment = [&](const experiment::IncrementRow& row, const solver::SparseMatrix& k) {
        for (std::size_t i = 0; i < targets.size(); ++i) {
            if (!done[i] && row.compression >= targets[i]) {
                done[i] = true;
                char name[64];
                std::snprintf(name, sizeof name, "tangent-%.2f.mtx", targets[i]);
                io::write_matrix_market(
                    out / name, k,
                    "tangle: the paper's sample, seed 1, increment " + std::to_string(row.increment)
                        + ", compression " + std::to_string(row.compression));
                std::cout << out / name << ": " << k.rows() << " unknowns, " << k.nonZeros()
                          << " entries, compression " << row.compression << std::endl;
            }
        }
    };
    const auto r = experiment::run_compression(s, nullptr, false, hooks);
    for (std::size_t i = 0; i < targets.size(); ++i) {
        if (!done[i]) {
            std::cerr << "record_tangents: the run stopped before compression " << targets[i]
                      << " (" << r.message << ")\n";
            return 3;
        }
    }
    return 0;
}
