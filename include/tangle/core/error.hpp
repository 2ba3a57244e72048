#pragma once
/// @file
/// @brief Exceptions that name the offending value and what was expected.

#include <tangle/core/eigen.hpp>

#include <array>
#include <charconv>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <system_error>
#include <type_traits>

namespace tangle {

/// Bad input: a parameter, a geometry or a file that cannot be used.
/// The message names the quantity, its value and what was expected.
class InvalidArgument : public std::invalid_argument {
  public:
    using std::invalid_argument::invalid_argument;
};

/// The assembled linear system cannot be solved (e.g. missing supports).
class SingularSystem : public std::runtime_error {
  public:
    using std::runtime_error::runtime_error;
};

namespace detail {

/// Writes one part of a message: a floating-point number as typed when it reads back from a few
/// digits (0.0025, not 0.0025000000000000001; 1e-05), a computed one to 6 significant digits
/// (0.861402, 1.3616e-05); anything else as its operator<< writes it (Eigen objects with 6
/// digits).
template<class Part>
void write_part(std::ostringstream& os, const Part& part) {
    if constexpr (std::is_floating_point_v<Part>) {
        std::array<char, 64> buffer{};
        char* const begin = buffer.data();
        char* const end = begin + buffer.size();
        std::to_chars_result r = std::to_chars(begin, end, part);
        if (r.ec == std::errc{} && r.ptr - begin > 9) {
            r = std::to_chars(begin, end, part, std::chars_format::general, 6);
        }
        if (r.ec == std::errc{}) {
            os.write(begin, r.ptr - begin);
        } else {
            os << part;
        }
    } else {
        os << part;
    }
}

template<class... Parts>
std::string concat(const Parts&... parts) {
    std::ostringstream os;
    os.precision(6);
    (write_part(os, parts), ...);
    return os.str();
}

} // namespace detail

/// Throws InvalidArgument "<what> = <value>: expected <expectation>" unless @p ok.
template<class T>
void require(bool ok, std::string_view what, const T& value, std::string_view expectation) {
    if (!ok) {
        throw InvalidArgument(detail::concat(what, " = ", value, ": expected ", expectation));
    }
}

/// Throws InvalidArgument unless @p value is finite.
template<class T>
void require_finite(std::string_view what, const T& value) {
    require(std::isfinite(value), what, value, "a finite number");
}

/// Throws InvalidArgument unless every coefficient of an Eigen object is finite.
template<class Derived>
void require_all_finite(std::string_view what, const Derived& m) {
    for (Eigen::Index j = 0; j < m.cols(); ++j) {
        for (Eigen::Index i = 0; i < m.rows(); ++i) {
            if (!std::isfinite(m(i, j))) {
                throw InvalidArgument(detail::concat(
                    what, "(", i, ",", j, ") = ", m(i, j), ": expected a finite number"));
            }
        }
    }
}

} // namespace tangle
