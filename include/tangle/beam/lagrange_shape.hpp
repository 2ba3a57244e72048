#pragma once
/// @file
/// @brief Lagrange shape functions of order P on [-1, 1] with equally spaced nodes.

#include <tangle/beam/concepts.hpp>
#include <tangle/core/types.hpp>

#include <concepts>

namespace tangle::beam {

/// Lagrange polynomials of order P (P + 1 nodes at zeta_k = -1 + 2k/P).
/// N_k(z) = prod_{j != k} (z - z_j) / (z_k - z_j).
template<int P, std::floating_point S = double>
struct LagrangeShape {
    static_assert(P >= 1 && P <= 3, "LagrangeShape: order 1, 2 or 3");
    using Scalar = S;
    static constexpr int order = P;
    static constexpr int nodes = P + 1;

    static constexpr S node_coordinate(int k) noexcept { return S(-1) + S(2 * k) / S(P); }

    static Vec<S, nodes> values(S z) noexcept {
        Vec<S, nodes> n;
        for (int k = 0; k < nodes; ++k) {
            S v = 1;
            for (int j = 0; j < nodes; ++j) {
                if (j != k) {
                    v *= (z - node_coordinate(j)) / (node_coordinate(k) - node_coordinate(j));
                }
            }
            n[k] = v;
        }
        return n;
    }

    /// dN_k/dz by the product rule.
    static Vec<S, nodes> derivatives(S z) noexcept {
        Vec<S, nodes> d;
        for (int k = 0; k < nodes; ++k) {
            S sum = 0;
            for (int m = 0; m < nodes; ++m) {
                if (m == k) {
                    continue;
                }
                S v = S(1) / (node_coordinate(k) - node_coordinate(m));
                for (int j = 0; j < nodes; ++j) {
                    if (j != k && j != m) {
                        v *= (z - node_coordinate(j)) / (node_coordinate(k) - node_coordinate(j));
                    }
                }
                sum += v;
            }
            d[k] = sum;
        }
        return d;
    }

    /// d2N_k/dz2: the sum over ordered pairs (m, n) of distinct indices other than k of the
    /// product of the remaining factors.
    static Vec<S, nodes> second_derivatives(S z) noexcept {
        Vec<S, nodes> d;
        for (int k = 0; k < nodes; ++k) {
            S sum = 0;
            for (int m = 0; m < nodes; ++m) {
                for (int n = 0; n < nodes; ++n) {
                    if (m == k || n == k || m == n) {
                        continue;
                    }
                    S v = S(1)
                          / ((node_coordinate(k) - node_coordinate(m))
                             * (node_coordinate(k) - node_coordinate(n)));
                    for (int j = 0; j < nodes; ++j) {
                        if (j != k && j != m && j != n) {
                            v *= (z - node_coordinate(j))
                                 / (node_coordinate(k) - node_coordinate(j));
                        }
                    }
                    sum += v;
                }
            }
            d[k] = sum;
        }
        return d;
    }
};

static_assert(ShapeFunctions<LagrangeShape<1>>);
static_assert(ShapeFunctions<LagrangeShape<2>>);
static_assert(ShapeFunctions<LagrangeShape<3>>);

} // namespace tangle::beam
