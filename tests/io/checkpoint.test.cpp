// The checkpoint format (io/checkpoint.hpp): exact round trips of doubles, and files of another
// kind or version, with a section missing or cut short, refused with the name of what was
// expected.
#include <tangle/io/checkpoint.hpp>

#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <sstream>
#include <string>

namespace TANGLE_TEST_UNIT {

using namespace tangle;

TEST_SUITE_BEGIN("io");

namespace {
std::string sample_checkpoint(const Vector& v) {
    std::ostringstream o;
    io::write_header(o, {"quasi_static", 3000000000ULL, v.size()});
    io::write_section(o, "state");
    io::write_vector(o, v);
    io::write_end(o);
    return o.str();
}
} // namespace

TEST_CASE("Checkpoint: every double comes back to the bit, the header and sections as written") {
    Vector v(7);
    v << 0.1, -0.0, std::numeric_limits<double>::denorm_min(), std::numeric_limits<double>::max(),
        1.0 / 3.0, -2.718281828459045e-300, std::nextafter(1.0, 2.0);
    std::istringstream in(sample_checkpoint(v));
    const io::CheckpointHeader h = io::read_header(in, "quasi_static", "memory");
    CHECK(h.kind == "quasi_static");
    CHECK(h.seed == 3000000000ULL);
    CHECK(h.unknowns == 7);
    io::read_section(in, "state", "test");
    const Vector back = io::read_vector(in);
    io::read_end(in, "memory");
    REQUIRE(back.size() == v.size());
    for (Index i = 0; i < v.size(); ++i) {
        CHECK(std::memcmp(&back[i], &v[i], sizeof(double)) == 0);
    }
}

TEST_CASE(
    "Checkpoint: another kind, another version, a missing section and a cut file are refused") {
    Vector v = Vector::LinSpaced(5, 0.0, 1.0);
    const std::string good = sample_checkpoint(v);
    {
        std::istringstream in(good);
        CHECK_THROWS_WITH_AS(
            io::read_header(in, "cycles", "memory"), doctest::Contains("'cycles'"),
            InvalidArgument);
    }
    {
        std::string old = good;
        old.replace(old.find(std::to_string(io::checkpoint_version)), 2, "14");
        std::istringstream in(old);
        CHECK_THROWS_WITH_AS(
            io::read_header(in, "quasi_static", "memory"), doctest::Contains("another release"),
            InvalidArgument);
    }
    {
        std::istringstream in("tangle_compression_checkpoint 14 1 10\n");
        CHECK_THROWS_WITH_AS(
            io::read_header(in, "quasi_static", "old.txt"), doctest::Contains("old.txt"),
            InvalidArgument);
    }
    {
        std::istringstream in(good);
        io::read_header(in, "quasi_static", "memory");
        CHECK_THROWS_WITH_AS(
            io::read_section(in, "contacts", "reader"),
            doctest::Contains("reader: checkpoint section = section state: expected 'section "
                              "contacts'"),
            InvalidArgument);
    }
    {
        // Cut after the third value: the vector reads short and the end marker is missing.
        const std::string cut = good.substr(0, good.find("0x1p-1"));
        std::istringstream in(cut);
        io::read_header(in, "quasi_static", "memory");
        io::read_section(in, "state", "reader");
        (void)io::read_vector(in);
        CHECK_THROWS_WITH_AS(
            io::read_end(in, "cut.txt"), doctest::Contains("truncated"), InvalidArgument);
    }
    {
        // A malformed number sets the stream's failbit instead of reading as zero.
        std::istringstream in("3\n0x1p+0\nnot-a-number\n0x1p+1\n");
        (void)io::read_vector(in);
        CHECK(in.fail());
    }
}

TEST_SUITE_END();

} // namespace TANGLE_TEST_UNIT
