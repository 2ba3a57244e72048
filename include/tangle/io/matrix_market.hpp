#pragma once
/// @file
/// @brief Sparse matrices in the Matrix Market exchange format (coordinate, real, general):
/// tangents written for other solvers and benchmarks, read back exactly.
///
/// The format is NIST's (R. F. Boisvert, R. Pozo and K. Remington, The Matrix Market Exchange
/// Formats: Initial Design, NISTIR 5935, 1996): a header line, comment lines starting with %,
/// a size line "rows columns entries", then one "row column value" line per entry, indices
/// from 1. Values are written with 17 significant digits, so that they read back to the same
/// double.

#include <tangle/core/error.hpp>
#include <tangle/core/types.hpp>

#include <Eigen/SparseCore>

#include <charconv>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace tangle::io {

/// Writes @p a to @p path (coordinate real general, entries column by column). Throws
/// InvalidArgument when the file cannot be written.
template<class Sparse>
void write_matrix_market(
    const std::filesystem::path& path, const Sparse& a, const std::string& comment = {}) {
    std::ofstream out(path, std::ios::out | std::ios::trunc);
    require(static_cast<bool>(out), "write_matrix_market: file", path.string(), "writable");
    out << "%%MatrixMarket matrix coordinate real general\n";
    std::istringstream lines(comment);
    for (std::string line; std::getline(lines, line);) {
        out << "% " << line << '\n';
    }
    out << a.rows() << ' ' << a.cols() << ' ' << a.nonZeros() << '\n';
    char buffer[64];
    for (Index c = 0; c < a.outerSize(); ++c) {
        for (typename Sparse::InnerIterator it(a, c); it; ++it) {
            const int n = std::snprintf(
                buffer, sizeof buffer, "%ld %ld %.17g\n", static_cast<long>(it.row() + 1),
                static_cast<long>(it.col() + 1), it.value());
            out.write(buffer, n);
        }
    }
    require(static_cast<bool>(out), "write_matrix_market: file", path.string(), "written whole");
}

/// Reads a coordinate real general Matrix Market file. Throws InvalidArgument naming the file
/// and the line when the header, the size line or an entry is malformed or out of range, or
/// the file holds fewer entries than its size line says; duplicate entries are summed.
template<class Sparse = Eigen::SparseMatrix<double, Eigen::ColMajor, int>>
Sparse read_matrix_market(const std::filesystem::path& path) {
    std::ifstream in(path);
    require(static_cast<bool>(in), "read_matrix_market: file", path.string(), "readable");
    std::string line;
    std::getline(in, line);
    require(
        line.rfind("%%MatrixMarket matrix coordinate real general", 0) == 0,
        "read_matrix_market: header of " + path.string(), line,
        "%%MatrixMarket matrix coordinate real general");
    long line_number = 1;
    do {
        std::getline(in, line);
        ++line_number;
    } while (in && !line.empty() && line[0] == '%');
    long rows = -1;
    long cols = -1;
    long entries = -1;
    {
        std::istringstream size(line);
        size >> rows >> cols >> entries;
        require(
            static_cast<bool>(size) && rows >= 0 && cols >= 0 && entries >= 0,
            "read_matrix_market: size line of " + path.string(), line,
            "rows columns entries, none negative");
    }
    std::vector<Eigen::Triplet<double, typename Sparse::StorageIndex>> t;
    t.reserve(static_cast<std::size_t>(entries));
    for (long k = 0; k < entries; ++k) {
        ++line_number;
        long i = 0;
        long j = 0;
        std::string value;
        in >> i >> j >> value;
        double v = 0;
        const char* first = value.data();
        const char* last = value.data() + value.size();
        const auto [end, error] = std::from_chars(first, last, v);
        require(
            static_cast<bool>(in) && error == std::errc() && end == last && i >= 1 && i <= rows
                && j >= 1 && j <= cols,
            "read_matrix_market: entry on line " + std::to_string(line_number) + " of "
                + path.string(),
            std::to_string(i) + " " + std::to_string(j) + " " + value,
            "row and column from 1 to the size, a number");
        t.emplace_back(
            static_cast<typename Sparse::StorageIndex>(i - 1),
            static_cast<typename Sparse::StorageIndex>(j - 1), v);
    }
    Sparse a(rows, cols);
    a.setFromTriplets(t.begin(), t.end());
    a.makeCompressed();
    return a;
}

} // namespace tangle::io
