#pragma once
/// @file
/// @brief Exact text round trips of doubles for checkpoints (hexadecimal floating point).

#include <tangle/core/error.hpp>
#include <tangle/core/types.hpp>

#include <cerrno>
#include <cstdlib>
#include <istream>
#include <ostream>
#include <string>

namespace tangle {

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

} // namespace tangle
