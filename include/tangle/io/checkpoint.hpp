#pragma once
/// @file
/// @brief The checkpoint format: a plain-text file of named sections whose doubles round-trip
/// exactly (hexadecimal floating point), read back with an error that names the section.
///
/// A checkpoint is
///
///     tangle_checkpoint <version> <kind> <seed> <unknowns>
///     section <name>
///     ... the section's records ...
///     section <name>
///     ...
///     end
///
/// Each part of a simulation that has a history writes its own section (save_state() of the
/// contact terms, save_analysis() of the factorisation, the driver's run state) and reads it
/// back with read_section(), which checks the name before anything is parsed, so a file that
/// is truncated, corrupt, of another kind or of another version is refused with the name of
/// what was expected. Only this version is read: a checkpoint is a way to continue a run of
/// the same release, not an archive format.

#include <tangle/core/error.hpp>
#include <tangle/core/types.hpp>

#include <cerrno>
#include <cstdint>
#include <cstdlib>
#include <istream>
#include <ostream>
#include <string>
#include <string_view>

namespace tangle::io {

/// The version this release writes and reads; raised whenever a section's records change
/// (20: the friction of the held ends), so that an older file is refused by its
/// version instead of being misread.
inline constexpr int checkpoint_version = 21;

/// What a checkpoint's first line says: what wrote it, for which sample and how many unknowns.
struct CheckpointHeader {
    std::string kind;       ///< the writer's name (one word), e.g. "compression"
    std::uint64_t seed = 0; ///< the sample's seed
    Index unknowns = 0;     ///< the size of the state vector
};

/// Writes the first line.
inline void write_header(std::ostream& out, const CheckpointHeader& h) {
    out << std::dec << "tangle_checkpoint " << checkpoint_version << ' ' << h.kind << ' ' << h.seed
        << ' ' << h.unknowns << '\n';
}

/// Reads the first line; throws InvalidArgument unless it is a checkpoint of this version and of
/// @p kind (@p file names the file in the message).
inline CheckpointHeader
read_header(std::istream& in, std::string_view kind, std::string_view file) {
    std::string tag;
    int version = 0;
    CheckpointHeader h;
    in >> tag >> version >> h.kind >> h.seed >> h.unknowns;
    require(
        static_cast<bool>(in) && tag == "tangle_checkpoint", "checkpoint", std::string(file),
        "a file written by tangle (its first line 'tangle_checkpoint <version> ...')");
    require(
        version == checkpoint_version, "checkpoint version", version,
        tangle::detail::concat(
            "version ", checkpoint_version,
            " (a checkpoint of another release cannot be continued; start the run afresh)"));
    require(h.kind == kind, "checkpoint kind", h.kind, tangle::detail::concat("'", kind, "'"));
    return h;
}

/// Starts a section.
inline void write_section(std::ostream& out, std::string_view name) {
    out << "section " << name << '\n';
}

/// Reads a section's opening and throws InvalidArgument unless it is @p name; @p who names the
/// reader in the message.
inline void read_section(std::istream& in, std::string_view name, std::string_view who) {
    std::string tag;
    std::string found;
    in >> tag >> found;
    require(
        static_cast<bool>(in) && tag == "section" && found == name,
        tangle::detail::concat(who, ": checkpoint section"),
        in ? tangle::detail::concat(tag, ' ', found) : std::string("the end of the file"),
        tangle::detail::concat("'section ", name, "'"));
}

/// Closes the checkpoint.
inline void write_end(std::ostream& out) { out << "end\n"; }

/// Checks that the checkpoint ends here and that everything before was read without error.
inline void read_end(std::istream& in, std::string_view file) {
    std::string tag;
    in >> tag;
    require(
        static_cast<bool>(in) && tag == "end", "checkpoint", std::string(file),
        "complete, closed by 'end' (it is truncated or corrupt)");
}

/// Reads one double written with std::hexfloat (or in decimal). The standard streams cannot
/// read hexadecimal floating point back (libstdc++), so the token goes through strtod. A
/// missing or malformed token sets the stream's failbit and returns 0.
inline double read_double(std::istream& in) {
    std::string token;
    if (!(in >> token)) {
        return 0.0;
    }
    errno = 0;
    char* end = nullptr;
    const double v = std::strtod(token.c_str(), &end);
    if (end == token.c_str() || *end != '\0' || errno == ERANGE) {
        in.setstate(std::ios::failbit);
        return 0.0;
    }
    return v;
}

/// Writes a vector as its size and one exact (hexadecimal) value per line; the stream's format
/// flags are left as they were.
inline void write_vector(std::ostream& out, const Vector& v) {
    const auto flags = out.flags();
    out << std::dec << v.size() << '\n' << std::hexfloat;
    for (Index i = 0; i < v.size(); ++i) {
        out << v[i] << '\n';
    }
    out.flags(flags);
}

/// Reads what write_vector() wrote; a missing or malformed value sets the stream's failbit.
inline Vector read_vector(std::istream& in) {
    Index n = -1;
    in >> n;
    if (!in || n < 0) {
        in.setstate(std::ios::failbit);
        return {};
    }
    Vector v(n);
    for (Index i = 0; i < n && in; ++i) {
        v[i] = read_double(in);
    }
    return v;
}

} // namespace tangle::io
