#include <tangle/contact/closest_approach.hpp>

#include <doctest/doctest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <utility>
#include <vector>

// The unity build puts several test files in one translation unit: each file's names stay in
// its own namespace.
namespace TANGLE_TEST_UNIT {

using namespace tangle;
using namespace tangle::contact;
using Beam = beam::QuadraticBeam;

TEST_SUITE_BEGIN("contact");

namespace {

const beam::TwoLawKirchhoff<double> mat(1.0, 0.3);
constexpr double r = 0.02;

beam::Fibre<Beam> straight(const Vec3<double>& a, const Vec3<double>& b, int n_el) {
    return beam::make_straight_fibre<Beam>(a, b, n_el, r, mat);
}

} // namespace

TEST_CASE("closest_approach: two straight fibres crossing 1.6 r apart, on a node of each") {
    // l along x over [-0.2, 0.2], m along y over [-0.2, 0.2] at z = 1.6 r: both have a node
    // at the crossing (even element counts), so the samples hit the closest points.
    assembly::ElasticFibres<Beam> fibres(
        {straight({-0.2, 0, 0}, {0.2, 0, 0}, 8),
         straight({0, -0.2, 1.6 * r}, {0, 0.2, 1.6 * r}, 8)});
    const auto open = geometry::PeriodicCell::open(Vec3<double>::Constant(10));
    const Approach a = closest_approach(fibres, fibres.reference(), open, {}, 10 * r);
    CHECK(a.ratio == doctest::Approx(0.8).epsilon(1e-12));
    CHECK(a.fibre_a == 0);
    CHECK(a.fibre_b == 1);
    CHECK(a.s_a == doctest::Approx(0.2));
    CHECK(a.s_b == doctest::Approx(0.2));
    CHECK(a.overlapping_pairs > 0);
    // Apart by more than 2 r: no overlap, ratio 1.
    assembly::ElasticFibres<Beam> apart(
        {straight({-0.2, 0, 0}, {0.2, 0, 0}, 8),
         straight({0, -0.2, 2.1 * r}, {0, 0.2, 2.1 * r}, 8)});
    const Approach b = closest_approach(apart, apart.reference(), open, {}, 10 * r);
    CHECK(b.ratio == 1.0);
    CHECK(b.overlapping_pairs == 0);
}

TEST_CASE("closest_approach: an overlap beside a loaded contact element is not a missed one") {
    // The crossing of the first case (elements of 0.05, the overlap within 1.2 r = 0.024 of the
    // crossing on both fibres): a carrier at the crossing stands beside every overlapping pair;
    // one two elements away on m, or on another pair of fibres, beside none.
    assembly::ElasticFibres<Beam> fibres(
        {straight({-0.2, 0, 0}, {0.2, 0, 0}, 8),
         straight({0, -0.2, 1.6 * r}, {0, 0.2, 1.6 * r}, 8)});
    const auto open = geometry::PeriodicCell::open(Vec3<double>::Constant(10));
    auto audit = [&](std::vector<Carrier> carriers) {
        return closest_approach(
            fibres, fibres.reference(), open, {}, 10 * r, 8, std::move(carriers));
    };
    const Approach none = audit({});
    CHECK(none.ratio == doctest::Approx(0.8).epsilon(1e-12));
    CHECK(none.missed == none.ratio);
    CHECK(none.missed_fibre_a == none.fibre_a);
    CHECK(none.missed_s_b == none.s_b);
    const Approach carried = audit({{0, 1, 0.2, 0.2}});
    CHECK(carried.ratio == none.ratio);
    CHECK(carried.missed == 1.0);
    // The same element seen from the other fibre, and a little off the crossing.
    CHECK(audit({{1, 0, 0.21, 0.19}}).missed == 1.0);
    const Approach away = audit({{0, 1, 0.2, 0.3}});
    CHECK(away.missed == none.ratio);
    CHECK(away.missed_s_a == doctest::Approx(0.2));
    CHECK(audit({{1, 1, 0.2, 0.2}}).missed == none.ratio);
    // A carrier beside only part of the overlap: what it does not stand beside is missed, less
    // deep than at the crossing (an element of 0.05 from s_m = 0.245: m's samples from 0.195).
    const Approach part = audit({{0, 1, 0.2, 0.245}});
    CHECK(part.missed > none.ratio);
    CHECK(part.missed < 1.0);
    CHECK(part.missed_s_b < 0.195);
}

TEST_CASE("closest_approach: deformed sections touch by their deformed outlines") {
    // The crossing of the first case, 1.7 r apart, with the directors of m's sections scaled
    // by (c1, c2): the contact distance along the normal z is r plus the extent of that ellipse
    // along z, r sqrt((c1 g1.z)^2 + (c2 g2.z)^2) (g1, g2 the reference directors).
    assembly::ElasticFibres<Beam> fibres(
        {straight({-0.2, 0, 0}, {0.2, 0, 0}, 8),
         straight({0, -0.2, 1.7 * r}, {0, 0.2, 1.7 * r}, 8)});
    const auto open = geometry::PeriodicCell::open(Vec3<double>::Constant(10));
    auto scaled = [&](double c1, double c2) {
        Vector q = fibres.reference();
        for (int n = 0; n < fibres.fibre(1).nodes(); ++n) {
            for (int k = 0; k < 3; ++k) {
                q[fibres.dof(1, n, 3 + k)] *= c1;
                q[fibres.dof(1, n, 6 + k)] *= c2;
            }
        }
        return closest_approach(fibres, q, open, {}, 10 * r);
    };
    const Vector q = fibres.reference();
    const Vec3<double> g1(q[fibres.dof(1, 4, 3)], q[fibres.dof(1, 4, 4)], q[fibres.dof(1, 4, 5)]);
    const Vec3<double> g2(q[fibres.dof(1, 4, 6)], q[fibres.dof(1, 4, 7)], q[fibres.dof(1, 4, 8)]);
    const double z1 = g1.dot(Vec3<double>::UnitZ());
    const double z2 = g2.dot(Vec3<double>::UnitZ());
    CAPTURE(z1);
    CAPTURE(z2);
    for (const auto& [c1, c2] : std::vector<std::pair<double, double>>{
             {1.0, 1.0}, {0.9, 0.9}, {1.1, 1.1}, {0.8, 1.0}, {1.0, 0.8}, {0.8, 0.5}}) {
        CAPTURE(c1);
        CAPTURE(c2);
        const Approach a = scaled(c1, c2);
        const double contact = 1 + std::sqrt(c1 * c1 * z1 * z1 + c2 * c2 * z2 * z2);
        CHECK(a.ratio == doctest::Approx(1.7 / contact).epsilon(1e-12));
        CHECK(a.nominal == doctest::Approx(0.85).epsilon(1e-12));
        CHECK(a.overlapping_pairs > 0);
    }
    // Flattened to 0.6: the outlines are apart although the centre lines are 1.7 r apart.
    const Approach apart = scaled(0.6, 0.6);
    CHECK(apart.ratio == 1.0);
    CHECK(apart.overlapping_pairs == 0);
    CHECK(apart.nominal == doctest::Approx(0.85).epsilon(1e-12));
}

TEST_CASE("closest_approach: through a periodic face, and the exclusion along one line") {
    const geometry::PeriodicCell cell(Vec3<double>(1, 1, 1), {true, true, false});
    // Fibre 0 along y at x = 0.99, fibre 1 along y at x = 0.01 + 0.2 r, z the same: 1.2 r apart
    // through the face x = 0 (0.98 directly).
    assembly::ElasticFibres<Beam> fibres(
        {straight({0.99, 0.2, 0.5}, {0.99, 0.6, 0.5}, 8),
         straight({0.01 + 0.2 * r, 0.2, 0.5}, {0.01 + 0.2 * r, 0.6, 0.5}, 8)});
    const Approach a = closest_approach(fibres, fibres.reference(), cell, {}, 10 * r);
    CHECK(a.ratio == doctest::Approx((0.02 + 0.2 * r) / (2 * r)).epsilon(1e-9));
    // The same two fibres as consecutive parts of one line, close along it: excluded when
    // the exclusion covers the whole overlap, seen when it does not.
    const std::vector<std::pair<int, double>> one_line{{0, 0.0}, {0, 0.4}};
    CHECK(closest_approach(fibres, fibres.reference(), cell, one_line, 1.0).ratio == 1.0);
    CHECK(closest_approach(fibres, fibres.reference(), cell, one_line, 0.1).ratio < 1.0);
    // One fibre, a helix of radius 0.05 whose turns lie 1.5 r apart: a turn is 0.31 along the
    // fibre, beyond the exclusion of 10 r, so consecutive turns overlap (closest approach
    // 0.7466 of 2 r, slightly off the same phase); an exclusion longer than the fibre leaves
    // nothing.
    const double pitch = 1.5 * r;
    const int turns = 3;
    auto helix = [&](double t) -> Vec3<double> {
        const double phi = 2 * std::numbers::pi * turns * t;
        return {0.5 + 0.05 * std::cos(phi), 0.5 + 0.05 * std::sin(phi), 0.3 + pitch * turns * t};
    };
    assembly::ElasticFibres<Beam> single(
        {beam::make_fibre<Beam>(helix, 24 * turns, r, mat, Vec3<double>::UnitZ())});
    const Approach c = closest_approach(single, single.reference(), cell, {}, 10 * r);
    CHECK(c.ratio == doctest::Approx(0.7466).epsilon(0.005));
    CHECK(c.fibre_a == 0);
    CHECK(c.fibre_b == 0);
    CHECK(std::abs(std::abs(c.s_a - c.s_b) - 0.314) < 0.01);
    CHECK(closest_approach(single, single.reference(), cell, {}, 2.0).ratio == 1.0);
    CHECK_THROWS_AS(closest_approach(single, single.reference(), cell, {}, -1.0), InvalidArgument);
}

TEST_CASE("closest_approach: the grid finds what all pairs of samples find") {
    // Random straight fibres in a periodic unit cell (x, y periodic): the result equals the
    // brute-force minimum over every pair of the same samples, exclusion and flat ends
    // included.
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(0, 1);
    std::vector<beam::Fibre<Beam>> list;
    for (int f = 0; f < 40; ++f) {
        const Vec3<double> a(u(rng), u(rng), 0.2 + 0.6 * u(rng));
        Vec3<double> d(u(rng) - 0.5, u(rng) - 0.5, 0.3 * (u(rng) - 0.5));
        d = 0.3 * d.normalized();
        list.push_back(straight(a, a + d, 6));
    }
    assembly::ElasticFibres<Beam> fibres(list);
    const geometry::PeriodicCell cell(Vec3<double>(1, 1, 1), {true, true, false});
    const Vector q = fibres.reference();
    const int per = 4;
    const Approach a = closest_approach(fibres, q, cell, {}, 10 * r, per);
    struct P {
        Vec3<double> x;
        double s;
        std::size_t f;
        Vec3<double> tip_point = Vec3<double>::Zero();
        Vec3<double> tip_out = Vec3<double>::Zero();
    };
    std::vector<P> pts;
    for (std::size_t f = 0; f < fibres.fibres(); ++f) {
        const CentrelineView<Beam> v(fibres, f, q);
        for (int e = 0; e < v.elements(); ++e) {
            for (int k = e == 0 ? 0 : 1; k <= per; ++k) {
                const double s = v.element_start(e) + v.element_length(e) * k / per;
                P p{v.position(s), s, f};
                // Within r of an end (every end is free here): not paired beyond its plane.
                const Vec3<double> t = (v.position(v.length()) - v.position(0.0)).normalized();
                if (s <= r) {
                    p.tip_point = v.position(0.0);
                    p.tip_out = -t;
                } else if (s >= v.length() - r) {
                    p.tip_point = v.position(v.length());
                    p.tip_out = t;
                }
                pts.push_back(p);
            }
        }
    }
    double best = 1;
    std::size_t overlapping = 0;
    for (std::size_t i = 0; i < pts.size(); ++i) {
        for (std::size_t j = i + 1; j < pts.size(); ++j) {
            if (pts[i].f == pts[j].f && std::abs(pts[i].s - pts[j].s) < 10 * r) {
                continue;
            }
            const Vec3<double> ij = cell.minimum_image(pts[i].x - pts[j].x);
            const Vec3<double> xi = pts[j].x + ij; // the image of i nearest j
            const Vec3<double> xj = pts[i].x - ij;
            if (pts[j].tip_out.dot(xi - pts[j].tip_point) > 0
                || pts[i].tip_out.dot(xj - pts[i].tip_point) > 0) {
                continue;
            }
            const double d = ij.norm();
            if (d < 2 * r) {
                ++overlapping;
                best = std::min(best, d / (2 * r));
            }
        }
    }
    MESSAGE("closest approach ", best, ", overlapping sample pairs ", overlapping);
    REQUIRE(overlapping > 0); // the case tests something
    // Undeformed sections: the extents are the radii (to round-off), the nominal ratio the
    // same number.
    CHECK(a.nominal == best);
    CHECK(a.ratio == doctest::Approx(best).epsilon(1e-12));
    CHECK(a.overlapping_pairs == overlapping);
}

TEST_CASE("closest_approach: a free fibre end is a flat section, a continued one is not") {
    // Fibre 0 along x ends at the origin; fibre 1 along y passes 1.2 r beyond that end's
    // plane: the centre lines come 1.2 r close, but the flat end section and fibre 1 do not
    // overlap (fibre 1 reaches 0.2 r beyond the plane).
    const auto open = geometry::PeriodicCell::open(Vec3<double>::Constant(10));
    assembly::ElasticFibres<Beam> fibres(
        {straight({-0.4, 0, 0}, {0, 0, 0}, 8), straight({1.2 * r, -0.2, 0}, {1.2 * r, 0.2, 0}, 8)});
    const Approach a = closest_approach(fibres, fibres.reference(), open, {}, 10 * r);
    CHECK(a.ratio == 1.0);
    // Fibre 0 continued, at its end, by a fibre 2 of the same line (there, the line goes on):
    // the end is no tip, and the centre lines count.
    assembly::ElasticFibres<Beam> line(
        {straight({-0.4, 0, 0}, {0, 0, 0}, 8), straight({1.2 * r, -0.2, 0}, {1.2 * r, 0.2, 0}, 8),
         straight({0, 0, 0}, {0, 0, 0.4}, 8)});
    const std::vector<std::pair<int, double>> chains{{0, 0.0}, {1, 0.0}, {0, 0.4}};
    const Approach b = closest_approach(line, line.reference(), open, chains, 10 * r);
    CHECK(b.ratio == doctest::Approx(0.6).epsilon(1e-9));
    CHECK(b.fibre_a == 0);
    CHECK(b.fibre_b == 1);
    // Beside the end (fibre 1 over the last 0.5 r of fibre 0), the overlap counts.
    assembly::ElasticFibres<Beam> side(
        {straight({-0.4, 0, 0}, {0, 0, 0}, 8),
         straight({-0.5 * r, -0.2, 1.5 * r}, {-0.5 * r, 0.2, 1.5 * r}, 8)});
    const Approach c = closest_approach(side, side.reference(), open, {}, 10 * r);
    CHECK(c.ratio < 0.77);
    CHECK(c.ratio >= 0.75 - 1e-9);
}

} // namespace TANGLE_TEST_UNIT
