#pragma once
// Seeded periodic fibre soups for the broad-phase tests and benchmarks: persistent random
// walks of the tangent (mean radius of curvature R), cut into pieces of length ds, each bounded
// by its segment's box inflated by radius + margin. The box side is chosen so that the pieces
// fill the requested volume fraction.

#include <tangle/search/piece.hpp>

#include <Eigen/Geometry>

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

namespace tangle::test {

struct Soup {
    std::vector<search::Piece> pieces;
    std::vector<Vec3<double>> a; ///< segment ends
    std::vector<Vec3<double>> b;
    geometry::PeriodicCell cell;
    double radius = 0;
};

/// @param n number of pieces; @param phi volume fraction; @param chain_length pieces per walk.
inline Soup make_soup(
    std::size_t n,
    double phi,
    bool periodic = true,
    unsigned seed = 1,
    double radius = 0.0166,
    double curvature_radius = 0.27,
    double margin_factor = 0.1,
    std::size_t chain_length = 200) {
    Soup s;
    s.radius = radius;
    const double ds = 1.5 * radius;
    const double side =
        std::cbrt(static_cast<double>(n) * std::numbers::pi * radius * radius * ds / phi);
    s.cell = periodic ? geometry::PeriodicCell(Vec3<double>::Constant(side))
                      : geometry::PeriodicCell::open(Vec3<double>::Constant(side));
    std::mt19937_64 g(seed);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::normal_distribution<double> gauss(0.0, 1.0);
    // Per-step tangent kick so that the mean turning angle per step is ds / R.
    const double sigma = ds / (curvature_radius * std::sqrt(std::numbers::pi / 2));
    const double inflate = radius * (1 + margin_factor);
    std::int32_t chain = 0;
    while (s.pieces.size() < n) {
        Vec3<double> x(u(g) * side, u(g) * side, u(g) * side);
        Vec3<double> t(gauss(g), gauss(g), gauss(g));
        t.normalize();
        double arc = 0;
        for (std::size_t k = 0; k < chain_length && s.pieces.size() < n; ++k) {
            Vec3<double> kick(gauss(g), gauss(g), gauss(g));
            kick -= kick.dot(t) * t;
            t = (t + sigma * kick).normalized();
            const Vec3<double> y = x + ds * t;
            search::Piece p;
            p.box = geometry::Aabb::of_point(x);
            p.box.expand(y);
            p.box.inflate(inflate);
            p.chain = chain;
            p.s0 = arc;
            p.s1 = arc + ds;
            s.pieces.push_back(p);
            s.a.push_back(x);
            s.b.push_back(y);
            arc += ds;
            x = y;
            if (!periodic) {
                // Keep open soups inside the box by reflecting the walk.
                for (int ax = 0; ax < 3; ++ax) {
                    if (x[ax] < 0 || x[ax] > side) {
                        t[ax] = -t[ax];
                    }
                }
            }
        }
        ++chain;
    }
    return s;
}

/// A 300-piece soup scaled into a small cell of the given sides and origin (one or two columns
/// or cells per axis), plus 20 copies of its first boxes moved by their own x extent so that
/// they touch exactly (the pairs decided by the exact test). For the corner cases of the broad
/// phases.
inline std::vector<search::Piece>
small_cell_pieces(const Vec3<double>& side, const Vec3<double>& origin) {
    const auto soup = make_soup(300, 0.1, true, 21);
    const double k = 1.0 / soup.cell.lengths().x();
    std::vector<search::Piece> p;
    for (auto q : soup.pieces) {
        q.box.lo = origin + q.box.lo.cwiseProduct(side) * k;
        q.box.hi = origin + q.box.hi.cwiseProduct(side) * k;
        p.push_back(q);
    }
    for (std::size_t i = 0; i < 20; ++i) {
        search::Piece q = p[i];
        const double e = q.box.hi.x() - q.box.lo.x();
        q.box.lo.x() += e;
        q.box.hi.x() += e;
        q.chain = 1000 + static_cast<std::int32_t>(i);
        p.push_back(q);
    }
    return p;
}

} // namespace tangle::test
