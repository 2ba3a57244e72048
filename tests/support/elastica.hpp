#pragma once
// Independent reference: the inextensible Euler elastica of a cantilever under a dead tip
// force normal to its initial axis, by shooting with RK4 (Mattiasson 1981, IJNME 17).

#include <cmath>
#include <stdexcept>

namespace tangle::test {

struct ElasticaTip {
    double v;     ///< tip deflection along the force / L
    double u;     ///< tip shortening along the initial axis / L
    double theta; ///< tip rotation (rad)
};

/// theta'' = -lambda cos(theta), theta(0) = 0, theta'(1) = 0, lambda = P L^2 / (E I);
/// x' = cos(theta), y' = sin(theta). Shooting on theta'(0) in [0, lambda] by bisection.
inline ElasticaTip elastica_tip(double lambda, int steps = 4000) {
    struct State {
        double th, k, x, y;
    };
    auto rhs = [lambda](const State& s) {
        return State{s.k, -lambda * std::cos(s.th), std::cos(s.th), std::sin(s.th)};
    };
    auto shoot = [&](double k0) {
        State s{0, k0, 0, 0};
        const double h = 1.0 / steps;
        for (int i = 0; i < steps; ++i) {
            const State a = rhs(s);
            const State b = rhs({s.th + h / 2 * a.th, s.k + h / 2 * a.k, 0, 0});
            const State c = rhs({s.th + h / 2 * b.th, s.k + h / 2 * b.k, 0, 0});
            const State d = rhs({s.th + h * c.th, s.k + h * c.k, 0, 0});
            s.th += h / 6 * (a.th + 2 * b.th + 2 * c.th + d.th);
            s.k += h / 6 * (a.k + 2 * b.k + 2 * c.k + d.k);
            s.x += h / 6 * (a.x + 2 * b.x + 2 * c.x + d.x);
            s.y += h / 6 * (a.y + 2 * b.y + 2 * c.y + d.y);
        }
        return s;
    };
    double lo = 0.0;
    double hi = lambda;
    if (shoot(lo).k * shoot(hi).k > 0) {
        throw std::runtime_error("elastica_tip: no bracket");
    }
    for (int it = 0; it < 100; ++it) {
        const double mid = 0.5 * (lo + hi);
        if (shoot(mid).k * shoot(lo).k > 0) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    const State s = shoot(0.5 * (lo + hi));
    return {s.y, 1.0 - s.x, s.th};
}

} // namespace tangle::test
