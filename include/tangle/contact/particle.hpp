#pragma once
/// @file
/// @brief A material particle of a beam element, x = sum_a N_a(zeta) (x0_a + xi1 g1_a +
/// xi2 g2_a), as fixed coefficients on the element's DOFs.

#include <tangle/beam/concepts.hpp>
#include <tangle/core/types.hpp>

#include <Eigen/Core>

namespace tangle::contact {

/// Coefficients of the particle (zeta, xi) of an element: c[3a + k] = N_a(zeta) (1, xi1,
/// xi2)[k], so that x = sum_j c[j] q.segment<3>(3 j) over the element's nodal vector q (node a's
/// DOFs 9a + 3k + (0, 1, 2) hold x0, g1, g2 for k = 0, 1, 2). The particle is linear in the DOFs:
/// its variation includes that of the deformed section vectors.
template<beam::BeamElement Element>
struct Particle {
    static constexpr int nodes = Element::order + 1;
    static constexpr int n3 = 3 * nodes;
    using Coefficients = Vec<double, n3>;

    static Coefficients coefficients(double zeta, const Eigen::Vector2d& xi) {
        const auto n = Element::ShapeType::values(zeta);
        Coefficients c;
        for (int a = 0; a < nodes; ++a) {
            c[3 * a] = n[a];
            c[3 * a + 1] = n[a] * xi[0];
            c[3 * a + 2] = n[a] * xi[1];
        }
        return c;
    }

    template<class V>
    static Vec3<double> position(const V& qe, const Coefficients& c) {
        Vec3<double> x = Vec3<double>::Zero();
        for (int j = 0; j < n3; ++j) {
            x += c[j] * qe.template segment<3>(3 * j);
        }
        return x;
    }
};

} // namespace tangle::contact
