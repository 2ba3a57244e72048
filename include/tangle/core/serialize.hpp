#pragma once
/// @file
/// @brief Exact text round trips of doubles for checkpoints (hexadecimal floating point).

#include <tangle/core/error.hpp>

#include <cerrno>
#include <cstdlib>
#include <istream>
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

} // namespace tangle
