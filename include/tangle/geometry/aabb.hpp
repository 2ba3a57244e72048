#pragma once
/// @file
/// @brief Axis-aligned bounding boxes.

#include <tangle/core/types.hpp>

#include <limits>

namespace tangle::geometry {

/// Closed box [lo, hi]; empty when lo > hi in any axis (the default).
struct Aabb {
    Vec3<double> lo = Vec3<double>::Constant(std::numeric_limits<double>::infinity());
    Vec3<double> hi = Vec3<double>::Constant(-std::numeric_limits<double>::infinity());

    static Aabb of_point(const Vec3<double>& p) { return {p, p}; }

    void expand(const Vec3<double>& p) noexcept {
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
    }
    void expand(const Aabb& b) noexcept {
        lo = lo.cwiseMin(b.lo);
        hi = hi.cwiseMax(b.hi);
    }
    /// Grows the box by d on every side.
    void inflate(double d) noexcept {
        lo.array() -= d;
        hi.array() += d;
    }
    bool empty() const noexcept { return (lo.array() > hi.array()).any(); }
    Vec3<double> extent() const noexcept { return hi - lo; }
    Vec3<double> centre() const noexcept { return 0.5 * (lo + hi); }

    /// Closed-box overlap of a and b translated by t.
    static bool
    overlap(const Aabb& a, const Aabb& b, const Vec3<double>& t = Vec3<double>::Zero()) noexcept {
        return a.lo.x() <= b.hi.x() + t.x() && b.lo.x() + t.x() <= a.hi.x()
               && a.lo.y() <= b.hi.y() + t.y() && b.lo.y() + t.y() <= a.hi.y()
               && a.lo.z() <= b.hi.z() + t.z() && b.lo.z() + t.z() <= a.hi.z();
    }
};

} // namespace tangle::geometry
