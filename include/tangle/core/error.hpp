#pragma once
/// @file
/// @brief Exceptions that name the offending value and what was expected.

#include <tangle/core/eigen.hpp>

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>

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

template<class... Parts>
std::string concat(const Parts&... parts) {
    std::ostringstream os;
    os.precision(17);
    (os << ... << parts);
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
