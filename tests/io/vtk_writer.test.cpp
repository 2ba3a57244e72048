#include <tangle/io/vtk_writer.hpp>

#include <doctest/doctest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <support/cantilever.hpp>

// The unity build puts several test files in one translation unit: each file's names stay in
// its own namespace.
namespace TANGLE_TEST_UNIT {

using namespace tangle;

TEST_SUITE_BEGIN("io");

TEST_CASE("VtkWriter: a series of fibres is read back by VTK's own reader") {
    namespace fs = std::filesystem;
    const fs::path dir = fs::path(TANGLE_TEST_OUTPUT_DIR) / "vtk_readback";
    fs::remove_all(dir);
    fs::create_directories(dir);
    const beam::TwoLawKirchhoff<double> mat(1.0, 0.3);
    auto model = test::make_cantilever<beam::QuadraticBeam>(1.0, 0.05, 3, mat);
    const auto& fibres = model.term<assembly::ElasticFibres<beam::QuadraticBeam>>();
    io::PvdSeries series(dir / "cantilever.pvd");
    std::ofstream expected(dir.string() + "/expected.json");
    expected.precision(17);
    expected << "{\"steps\": [";
    for (int step = 0; step < 2; ++step) {
        Vector q = model.reference();
        for (Index i = 0; i < q.size(); ++i) {
            q[i] += 0.01 * step * std::sin(double(i));
        }
        const io::PolyData data = io::fibres_polydata(fibres, q, model.reference());
        series.add(0.5 * step, data);
        expected << (step ? "," : "") << "{\"time\": " << 0.5 * step
                 << ", \"lines\": 1, \"points\": [";
        for (std::size_t p = 0; p < data.points.size(); ++p) {
            expected << (p ? "," : "") << "[" << data.points[p].x() << "," << data.points[p].y()
                     << "," << data.points[p].z() << "]";
        }
        expected << "], \"arrays\": {";
        for (std::size_t a = 0; a < data.point_data.size(); ++a) {
            expected << (a ? "," : "") << "\"" << data.point_data[a].name << "\": [";
            for (std::size_t v = 0; v < data.point_data[a].values.size(); ++v) {
                expected << (v ? "," : "") << data.point_data[a].values[v];
            }
            expected << "]";
        }
        expected << "}}";
    }
    expected << "]}\n";
    expected.close();
    CHECK(series.size() == 2);
    CHECK(fs::exists(dir / "cantilever_000001.vtp"));
    const std::string cmd = "/usr/bin/python3 " TANGLE_SOURCE_DIR "/tests/io/read_vtp.py "
                            + (dir / "cantilever.pvd").string() + " "
                            + (dir / "expected.json").string();
    CHECK(std::system(cmd.c_str()) == 0);
    // Changing the expectation must make the reader fail (the check can fail).
    {
        std::ofstream bad(dir / "bad.json");
        bad << "{\"steps\": [{\"time\": 0, \"lines\": 2, \"points\": [], \"arrays\": {}}]}\n";
    }
    const std::string bad_cmd = "/usr/bin/python3 " TANGLE_SOURCE_DIR "/tests/io/read_vtp.py "
                                + (dir / "cantilever.pvd").string() + " "
                                + (dir / "bad.json").string() + " 2>/dev/null";
    CHECK(std::system(bad_cmd.c_str()) != 0);
}

TEST_CASE("VtkWriter: an unwritable path is a clear error") {
    io::PolyData d;
    d.points = {Vec3<double>::Zero()};
    CHECK_THROWS_WITH_AS(
        io::write_vtp("/proc/version/cannot/write.vtp", d), doctest::Contains("output folder"),
        InvalidArgument);
    io::PolyData bad = d;
    bad.lines = {{0, 3}};
    CHECK_THROWS_WITH_AS(
        io::write_vtp(std::filesystem::path(TANGLE_TEST_OUTPUT_DIR) / "bad.vtp", bad),
        doctest::Contains("line point index = 3"), InvalidArgument);
}

TEST_SUITE_END();

} // namespace TANGLE_TEST_UNIT
