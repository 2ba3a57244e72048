#pragma once
// Fibre-network-like sparse matrices for the linear solvers' suites: chains of 9 x 9 node
// blocks (nodes numbered chain by chain, as a fibre's unknowns are), random couplings between
// nodes with an unsymmetric part, a diagonally dominant diagonal.

#include <tangle/solver/concepts.hpp>

#include <random>
#include <vector>

namespace tangle::test {

struct ChainNetwork {
    int chains = 8;
    int nodes = 40;
    int coupling_divisor = 3;    ///< chains x nodes / divisor random couplings
    bool between_chains = false; ///< couplings only between nodes of different chains
    int negative = 0;            ///< diagonal entries lowered by 8 (an indefinite symmetric part)
};

inline solver::SparseMatrix chain_network(const ChainNetwork& p, unsigned seed) {
    std::mt19937 gen(seed);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    std::vector<Eigen::Triplet<double>> t;
    auto block = [&](int a, int b, double scale, double skew) {
        for (int i = 0; i < 9; ++i) {
            for (int j = 0; j < 9; ++j) {
                const double v = scale * u(gen);
                const double w = skew * u(gen);
                t.emplace_back(9 * a + i, 9 * b + j, v + w);
                t.emplace_back(9 * b + j, 9 * a + i, v - w);
            }
        }
    };
    const int count = p.chains * p.nodes;
    for (int c = 0; c < p.chains; ++c) {
        for (int k = 0; k + 1 < p.nodes; ++k) {
            block(c * p.nodes + k, c * p.nodes + k + 1, 0.1, 0.0);
        }
    }
    for (int k = 0; k < count / p.coupling_divisor; ++k) {
        const auto a = static_cast<int>(gen() % static_cast<unsigned>(count));
        const auto b = static_cast<int>(gen() % static_cast<unsigned>(count));
        if (p.between_chains ? a / p.nodes != b / p.nodes : a != b) {
            block(a, b, 0.05, 0.005);
        }
    }
    const int n = 9 * count;
    for (int i = 0; i < n; ++i) {
        t.emplace_back(i, i, 4.0 + u(gen));
    }
    for (int k = 0; k < p.negative; ++k) {
        const auto i = static_cast<int>(gen() % static_cast<unsigned>(n));
        t.emplace_back(i, i, -8.0);
    }
    solver::SparseMatrix a(n, n);
    a.setFromTriplets(t.begin(), t.end());
    a.makeCompressed();
    return a;
}

} // namespace tangle::test
