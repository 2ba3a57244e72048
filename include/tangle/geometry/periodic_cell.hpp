#pragma once
/// @file
/// @brief A box [origin, origin + lengths) periodic along any subset of its axes.

#include <tangle/core/error.hpp>
#include <tangle/core/types.hpp>

#include <array>
#include <cmath>

namespace tangle::geometry {

/// Integer image shift: a point p of the image is p + shift (componentwise) * lengths.
using Shift = std::array<int, 3>;

/// The simulation box: periodic axes wrap, the others are open (no images). Lengths may change
/// between calls (loading); each stored pair carries its integer image shift, not a vector.
class PeriodicCell {
  public:
    PeriodicCell() = default;
    PeriodicCell(
        const Vec3<double>& lengths,
        std::array<bool, 3> periodic = {true, true, true},
        const Vec3<double>& origin = Vec3<double>::Zero())
        : m_lengths(lengths), m_origin(origin), m_periodic(periodic) {
        for (int a = 0; a < 3; ++a) {
            if (!(std::isfinite(lengths[a]) && lengths[a] > 0)) {
                throw InvalidArgument(tangle::detail::concat(
                    "PeriodicCell: length along axis ", a, " = ", lengths[a], ": expected > 0"));
            }
        }
        require_all_finite("PeriodicCell: origin", origin);
    }

    /// A cell with no periodic axis (images never considered).
    static PeriodicCell open(const Vec3<double>& lengths = Vec3<double>::Ones()) {
        return PeriodicCell(lengths, {false, false, false});
    }

    const Vec3<double>& lengths() const noexcept { return m_lengths; }
    const Vec3<double>& origin() const noexcept { return m_origin; }
    bool periodic(int axis) const noexcept { return m_periodic[static_cast<std::size_t>(axis)]; }
    bool any_periodic() const noexcept { return m_periodic[0] || m_periodic[1] || m_periodic[2]; }

    /// Translation of an image shift.
    Vec3<double> translation(const Shift& s) const noexcept {
        return {s[0] * m_lengths.x(), s[1] * m_lengths.y(), s[2] * m_lengths.z()};
    }

    /// Shortest image of a vector d along the periodic axes.
    Vec3<double> minimum_image(Vec3<double> d) const noexcept {
        for (int a = 0; a < 3; ++a) {
            if (m_periodic[static_cast<std::size_t>(a)]) {
                d[a] -= m_lengths[a] * std::round(d[a] / m_lengths[a]);
            }
        }
        return d;
    }

  private:
    Vec3<double> m_lengths = Vec3<double>::Ones();
    Vec3<double> m_origin = Vec3<double>::Zero();
    std::array<bool, 3> m_periodic{false, false, false};
};

} // namespace tangle::geometry
