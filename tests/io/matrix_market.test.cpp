// Matrix Market files (io/matrix_market.hpp): a sparse matrix written and read back to the bit,
// malformed files refused with the file, the line and what was expected.
#include <tangle/core/error.hpp>
#include <tangle/io/matrix_market.hpp>

#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

namespace TANGLE_TEST_UNIT {

using namespace tangle;

TEST_SUITE_BEGIN("io");

namespace {
using Matrix = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;

std::filesystem::path output(const std::string& name) {
    const std::filesystem::path dir =
        std::filesystem::path(TANGLE_TEST_OUTPUT_DIR) / "matrix_market";
    std::filesystem::create_directories(dir);
    return dir / name;
}

void write_text(const std::filesystem::path& p, const std::string& text) {
    std::ofstream(p) << text;
}
} // namespace

TEST_CASE("Matrix Market: a sparse matrix comes back to the bit, explicit zeros included") {
    const std::vector<double> values = {
        0.1,
        -0.0,
        std::numeric_limits<double>::denorm_min(),
        std::numeric_limits<double>::max(),
        1.0 / 3.0,
        -2.718281828459045e-300,
        std::nextafter(1.0, 2.0),
        0.0};
    std::vector<Eigen::Triplet<double>> t;
    for (std::size_t k = 0; k < values.size(); ++k) {
        const auto i = static_cast<int>(k);
        t.emplace_back((3 * i) % 5, (2 * i + 1) % 7, values[k]);
    }
    Matrix a(5, 7);
    a.setFromTriplets(t.begin(), t.end());
    a.makeCompressed();
    REQUIRE(a.nonZeros() == static_cast<Index>(values.size()));
    const auto file = output("round_trip.mtx");
    io::write_matrix_market(file, a, "a test matrix\nof two comment lines");
    const Matrix b = io::read_matrix_market(file);
    CHECK(b.rows() == 5);
    CHECK(b.cols() == 7);
    REQUIRE(b.nonZeros() == a.nonZeros());
    for (Index k = 0; k < a.nonZeros(); ++k) {
        CHECK(b.innerIndexPtr()[k] == a.innerIndexPtr()[k]);
        CHECK(std::signbit(b.valuePtr()[k]) == std::signbit(a.valuePtr()[k]));
        CHECK(b.valuePtr()[k] == a.valuePtr()[k]);
    }
    for (Index c = 0; c <= a.cols(); ++c) {
        CHECK(b.outerIndexPtr()[c] == a.outerIndexPtr()[c]);
    }
}

TEST_CASE("Matrix Market: another header, an index out of range, a bad number or a cut file "
          "are refused with the file and the line") {
    const auto file = output("bad.mtx");
    write_text(file, "%%MatrixMarket matrix array real general\n2 2\n1\n2\n3\n4\n");
    CHECK_THROWS_WITH_AS(
        io::read_matrix_market(file), doctest::Contains("coordinate real general"),
        InvalidArgument);
    write_text(file, "%%MatrixMarket matrix coordinate real general\n% c\n2 2 2\n1 1 1.0\n3 1 2\n");
    CHECK_THROWS_WITH_AS(
        io::read_matrix_market(file), doctest::Contains("entry on line 5"), InvalidArgument);
    write_text(file, "%%MatrixMarket matrix coordinate real general\n2 2 1\n1 1 x1\n");
    CHECK_THROWS_WITH_AS(
        io::read_matrix_market(file), doctest::Contains("1 1 x1"), InvalidArgument);
    write_text(file, "%%MatrixMarket matrix coordinate real general\n2 2 3\n1 1 1\n2 2 1\n");
    CHECK_THROWS_AS(io::read_matrix_market(file), InvalidArgument);
    write_text(file, "%%MatrixMarket matrix coordinate real general\n2 -2 3\n");
    CHECK_THROWS_WITH_AS(
        io::read_matrix_market(file), doctest::Contains("size line"), InvalidArgument);
    CHECK_THROWS_WITH_AS(
        io::read_matrix_market(output("missing.mtx")), doctest::Contains("missing.mtx"),
        InvalidArgument);
}

TEST_SUITE_END();

} // namespace TANGLE_TEST_UNIT
