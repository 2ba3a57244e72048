#pragma once
// Seeded random helpers shared by the test suites.

#include <tangle/core/types.hpp>

#include <Eigen/Geometry>

#include <random>

namespace tangle::test {

inline std::mt19937_64& rng() {
    static std::mt19937_64 g(20041); // fixed seed: the suites are reproducible
    return g;
}

inline double uniform(double a, double b) {
    return std::uniform_real_distribution<double>(a, b)(rng());
}

inline Vec3<double> random_vector(double scale = 1.0) {
    return {uniform(-scale, scale), uniform(-scale, scale), uniform(-scale, scale)};
}

/// A random rotation (uniform quaternion).
inline Mat3<double> random_rotation() {
    Eigen::Quaterniond q(uniform(-1, 1), uniform(-1, 1), uniform(-1, 1), uniform(-1, 1));
    q.normalize();
    return q.toRotationMatrix();
}

/// Rigid motion of a nodal vector laid out as (x0, g1, g2) per node.
template<class V>
V rigid_motion(const V& q, const Mat3<double>& r, const Vec3<double>& t) {
    V out = q;
    for (Eigen::Index k = 0; k < q.size() / 9; ++k) {
        out.template segment<3>(9 * k) = r * q.template segment<3>(9 * k) + t;
        out.template segment<3>(9 * k + 3) = r * q.template segment<3>(9 * k + 3);
        out.template segment<3>(9 * k + 6) = r * q.template segment<3>(9 * k + 6);
    }
    return out;
}

} // namespace tangle::test
