#include <tangle/contact/contact_detector.hpp>
#include <tangle/search/brute_force.hpp>
#include <tangle/search/cell_grid.hpp>
#include <tangle/search/cell_sweep.hpp>

#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <sstream>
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

Vec3<double> dir(double deg) {
    const double t = deg * std::numbers::pi / 180;
    return {std::cos(t), std::sin(t), 0};
}

template<class Detector>
Detection
run(Detector& det,
    const assembly::ElasticFibres<Beam>& fibres,
    const Vector& q,
    const geometry::PeriodicCell& cell = geometry::PeriodicCell::open(Vec3<double>::Constant(10))) {
    return det.detect(fibres, q, cell);
}

/// @p q with the centre line of fibre @p f moved by @p t (a rigid translation: its sections
/// unchanged). The tests that move fibres rigidly build them once: building the elements is
/// most of a detection's cost on two fibres.
Vector translated(
    const assembly::ElasticFibres<Beam>& fibres, Vector q, std::size_t f, const Vec3<double>& t) {
    for (int k = 0; k < fibres.fibre(f).nodes(); ++k) {
        q.segment<3>(fibres.dof(f, k, 0)) += t;
    }
    return q;
}

/// A hairpin of 80 elements: a straight leg of length 2 half along u centred on p1, a half turn,
/// and a leg back along -u through p2 (p2 - p1 across u sets the turn's diameter).
struct Hairpin {
    beam::Fibre<Beam> fibre;
    double turn = 0; ///< length of the half turn; the legs are [0, 2 half], [2 half + turn, ...]
};

Hairpin
hairpin(const Vec3<double>& p1, const Vec3<double>& p2, const Vec3<double>& u, double half) {
    const Vec3<double> delta = p2 - p1;
    Vec3<double> e = delta - delta.dot(u) * u;
    const double rho = 0.5 * e.norm();
    e.normalize();
    const double turn = std::numbers::pi * rho;
    const double total = 4 * half + turn;
    auto line = [&](double t) -> Vec3<double> {
        const double s = t * total;
        if (s <= 2 * half) {
            return p1 + (s - half) * u;
        }
        const Vec3<double> end1 = p1 + half * u;
        const Vec3<double> centre = end1 + rho * e;
        if (s <= 2 * half + turn) {
            const double phi = (s - 2 * half) / rho;
            return centre - rho * std::cos(phi) * e + rho * std::sin(phi) * u;
        }
        return end1 + 2 * rho * e - (s - 2 * half - turn) * u;
    };
    return {beam::make_fibre<Beam>(line, 80, r, mat, u.cross(e)), turn};
}

const ContactElement& deepest(const Detection& d) {
    return *std::max_element(
        d.elements.begin(), d.elements.end(),
        [](const auto& a, const auto& b) { return a.penetration < b.penetration; });
}

} // namespace

TEST_CASE_TEMPLATE(
    "ContactDetector: straight fibres crossing at 90, 30 and 5 degrees",
    Broad,
    search::BruteForce,
    search::CellGrid,
    search::CellSweep) {
    for (double angle : {90.0, 30.0, 5.0}) {
        CAPTURE(angle);
        const double d = 1.5 * r; // centre distance: overlap 2r - d
        const Vec3<double> up(0, 0, 0.5 * d);
        assembly::ElasticFibres<Beam> fibres(
            {straight(Vec3<double>(-0.5, 0, 0) + up, Vec3<double>(0.5, 0, 0) + up, 20),
             straight(-0.5 * dir(angle) - up, 0.5 * dir(angle) - up, 20)});
        ContactDetector<Broad> det;
        const Detection res = run(det, fibres, fibres.reference());
        REQUIRE(res.zones.size() == 1);
        const auto& z = res.zones[0];
        CHECK(z.a_l <= 0.5 + 1e-12);
        CHECK(z.b_l >= 0.5 - 1e-12);
        CHECK(z.a_m <= 0.5 + 1e-12);
        CHECK(z.b_m >= 0.5 - 1e-12);
        const auto& e = deepest(res);
        CHECK(e.penetration == doctest::Approx(2 * r - d).epsilon(1e-9));
        CHECK(e.rule == NormalRule::crossing);
        // Along t1 x t2, from m (below) to l (above).
        CHECK(e.normal.dot(Vec3<double>::UnitZ()) == doctest::Approx(1.0).epsilon(1e-12));
        CHECK(e.s_l == doctest::Approx(0.5).epsilon(1e-9));
        CHECK(e.s_m == doctest::Approx(0.5).epsilon(1e-9));
        // A shallow crossing gives a longer zone.
        if (angle == 5.0) {
            CHECK(z.b_l - z.a_l > 0.3);
        }
    }
}

TEST_CASE_TEMPLATE(
    "ContactDetector: parallel fibres give a line contact over the overlap",
    Broad,
    search::BruteForce,
    search::CellGrid,
    search::CellSweep) {
    const double d = 1.8 * r;
    assembly::ElasticFibres<Beam> fibres(
        {straight({0, 0, 0}, {1, 0, 0}, 20), straight({0.5, d, 0}, {1.5, d, 0}, 20)});
    ContactDetector<Broad> det;
    const Detection res = run(det, fibres, fibres.reference());
    REQUIRE(res.zones.size() == 1);
    const auto& z = res.zones[0];
    // The zone is cut at the projections of the fibre ends: exactly the overlap.
    CHECK(z.a_l == doctest::Approx(0.5).epsilon(1e-9));
    CHECK(z.b_l == doctest::Approx(1.0));
    CHECK(z.a_m == doctest::Approx(0.0));
    CHECK(z.b_m == doctest::Approx(0.5).epsilon(1e-9));
    CHECK_FALSE(z.reversed);
    // Elements every h <= half the element length, uniform penetration 2r - d on the overlap.
    const double h = 0.5 * (1.0 / 20);
    int interior = 0;
    for (int i = z.first_element; i < z.first_element + z.n_elements; ++i) {
        const auto& e = res.elements[static_cast<std::size_t>(i)];
        CHECK(e.rule == NormalRule::centres);
        if (i > z.first_element) {
            CHECK(e.s_l - res.elements[static_cast<std::size_t>(i) - 1].s_l <= h * (1 + 1e-9));
        }
        {
            ++interior;
            CHECK(e.penetration == doctest::Approx(2 * r - d).epsilon(1e-9));
            CHECK(std::abs(e.normal.dot(Vec3<double>::UnitY())) == doctest::Approx(1.0));
        }
    }
    CHECK(interior >= 8);
}

TEST_CASE("ContactDetector: swapping the two fibres gives the same contact elements") {
    const Vec3<double> up(0, 0, 0.7 * r);
    auto a = straight(Vec3<double>(-0.4, 0.01, 0) + up, Vec3<double>(0.6, 0.02, 0) + up, 16);
    auto b = straight(-0.5 * dir(30) - up, 0.45 * dir(30) - up, 14);
    assembly::ElasticFibres<Beam> ab({a, b});
    assembly::ElasticFibres<Beam> ba({b, a});
    ContactDetector<search::CellGrid> det;
    const Detection x = run(det, ab, ab.reference());
    const Detection y = run(det, ba, ba.reference());
    REQUIRE(x.elements.size() == y.elements.size());
    REQUIRE(!x.elements.empty());
    auto key = [](const ContactElement& e) { return (e.x_l + e.x_m).x(); };
    std::vector<ContactElement> ex = x.elements;
    std::vector<ContactElement> ey = y.elements;
    std::sort(ex.begin(), ex.end(), [&](const auto& p, const auto& q) { return key(p) < key(q); });
    std::sort(ey.begin(), ey.end(), [&](const auto& p, const auto& q) { return key(p) < key(q); });
    for (std::size_t i = 0; i < ex.size(); ++i) {
        CHECK((ex[i].x_l - ey[i].x_m).norm() < 1e-10);
        CHECK((ex[i].x_m - ey[i].x_l).norm() < 1e-10);
        CHECK(ex[i].gap == doctest::Approx(ey[i].gap).epsilon(1e-10));
        CHECK((ex[i].normal + ey[i].normal).norm() < 1e-10); // from m to l: opposite
    }
}

TEST_CASE("ContactDetector: a helix wound round a straight fibre") {
    const double rh = 1.9 * r; // helix axis distance: overlap 0.1 r
    const double pitch = 0.1;
    const double turns = 2;
    auto helix = [&](double t) -> Vec3<double> {
        const double phi = 2 * std::numbers::pi * turns * t;
        return {rh * std::cos(phi), rh * std::sin(phi), pitch * turns * t};
    };
    auto h = beam::make_fibre<Beam>(helix, 48, r, mat, Vec3<double>::UnitZ());
    auto axis = straight({0, 0, -0.05}, {0, 0, pitch * turns + 0.05}, 20);
    assembly::ElasticFibres<Beam> fibres({axis, h});
    ContactDetector<search::CellGrid> det;
    const Detection res = run(det, fibres, fibres.reference());
    REQUIRE(!res.zones.empty());
    double covered = 0;
    for (const auto& z : res.zones) {
        CHECK(z.fibre_l != z.fibre_m); // turns 0.1 apart: no self-contact of the helix
        covered += z.b_m - z.a_m;
    }
    CHECK(covered > 0.9 * fibres.fibre(1).length());
    int interior = 0;
    for (const auto& e : res.elements) {
        if (e.s_m > 0.1 * fibres.fibre(1).length() && e.s_m < 0.9 * fibres.fibre(1).length()) {
            ++interior;
            CHECK(e.penetration == doctest::Approx(2 * r - rh).epsilon(0.01));
            CHECK(std::abs(e.normal.z()) < 0.2); // radial
        }
    }
    CHECK(interior > 20);
}

TEST_CASE("ContactDetector: contact across a periodic face") {
    const geometry::PeriodicCell cell(Vec3<double>(1, 1, 1));
    const double d = 1.6 * r;
    // Fibre l crosses x = 0.02; fibre m lies near x = 1.02, i.e. its image at x = 0.02 crosses l.
    assembly::ElasticFibres<Beam> fibres(
        {straight({0.02, 0.3, 0.5}, {0.02, 0.7, 0.5}, 8),
         straight({0.8, 0.5, 0.5 - d}, {1.24, 0.5, 0.5 - d}, 8)});
    ContactDetector<search::CellGrid> det;
    const Detection res = det.detect(fibres, fibres.reference(), cell);
    REQUIRE(res.zones.size() == 1);
    CHECK(res.zones[0].shift == geometry::Shift{-1, 0, 0});
    CHECK(deepest(res).penetration == doctest::Approx(2 * r - d).epsilon(1e-6));
    // Without periodicity there is nothing.
    const Detection open = det.detect(fibres, fibres.reference(), geometry::PeriodicCell::open());
    CHECK(open.zones.empty());
}

TEST_CASE("ContactDetector: stretched sections have elliptical outlines") {
    const double d = 2.2 * r; // apart for round sections
    assembly::ElasticFibres<Beam> fibres(
        {straight({-0.5, 0, 0}, {0.5, 0, 0}, 10), straight({0, -0.5, -d}, {0, 0.5, -d}, 10)});
    Vector q = fibres.reference();
    ContactDetector<search::CellGrid> det;
    CHECK(det.detect(fibres, q, geometry::PeriodicCell::open()).active() == 0);
    // Stretch the section of fibre l along z (normal to both lines) by 1.5.
    const int c = std::abs(q[fibres.dof(0, 0, 3 + 2)]) > 0.5 ? 3 : 6; // g1 or g2 along z
    for (int n = 0; n < fibres.fibre(0).nodes(); ++n) {
        const Index i = fibres.dof(0, n, c);
        q.segment<3>(i) *= 1.5;
        CHECK(std::abs(q.segment<3>(i).normalized().z()) == doctest::Approx(1.0));
    }
    const Detection res = det.detect(fibres, q, geometry::PeriodicCell::open());
    REQUIRE(res.active() > 0);
    CHECK(deepest(res).penetration == doctest::Approx(1.5 * r + r - d).epsilon(1e-9));
}

TEST_CASE("ContactDetector: far-apart fibres give no zone") {
    assembly::ElasticFibres<Beam> fibres(
        {straight({0, 0, 0}, {1, 0, 0}, 10), straight({0, 0, 5 * r}, {0, 1, 5 * r}, 10)});
    ContactDetector<search::BruteForce> det;
    const Detection res = run(det, fibres, fibres.reference());
    CHECK(res.zones.empty());
    CHECK(res.elements.empty());
    CHECK_THROWS_AS(ContactDetector<search::BruteForce>(DetectionSettings{-1.0}), InvalidArgument);
}

TEST_SUITE_END();

TEST_SUITE_BEGIN("contact");

TEST_CASE("ContactDetector: normals keep their orientation between iterations") {
    // Fibre l starts above m, then is pushed through it: the centres pass each other.
    auto make = [](double dz) {
        return assembly::ElasticFibres<Beam>(
            {straight({-0.5, 0, dz}, {0.5, 0, dz}, 20),
             straight(-0.5 * dir(30), 0.5 * dir(30), 20)});
    };
    auto before = make(0.6 * r);
    auto after = make(-0.5 * r);
    ContactDetector<search::CellGrid> det;
    const Detection d0 = det.detect(before, before.reference(), geometry::PeriodicCell::open());
    CHECK(deepest(d0).normal.z() > 0.99);
    const Detection d1 = det.detect(after, after.reference(), geometry::PeriodicCell::open());
    // Same orientation (from m up to l): l is now 0.5 r below, the penetration is 2r + 0.5r.
    CHECK(deepest(d1).normal.z() > 0.99);
    CHECK(deepest(d1).penetration == doctest::Approx(2.5 * r).epsilon(1e-9));
    // A fresh detector, with no history, sees l below m and orients the normal downwards.
    ContactDetector<search::CellGrid> fresh;
    const Detection d2 = fresh.detect(after, after.reference(), geometry::PeriodicCell::open());
    CHECK(deepest(d2).normal.z() < -0.99);
    CHECK(deepest(d2).penetration == doctest::Approx(1.5 * r).epsilon(1e-9));
}

TEST_CASE("ContactDetector: the Verlet skin reuses the broad phase for small motions") {
    auto fibres = assembly::ElasticFibres<Beam>(
        {straight({-0.5, 0, 0.7 * r}, {0.5, 0, 0.7 * r}, 20),
         straight(-0.5 * dir(60), 0.5 * dir(60), 20)});
    ContactDetector<search::CellGrid> det;
    Vector q = fibres.reference();
    det.detect(fibres, q, geometry::PeriodicCell::open());
    CHECK(det.broad_phase_rebuilds() == 1);
    for (int step = 1; step <= 4; ++step) {
        // Lower fibre l by 0.05 r per step (within the skin of 0.5 r: half is 0.25 r).
        for (int n = 0; n < fibres.fibre(0).nodes(); ++n) {
            q[fibres.dof(0, n, 2)] -= 0.05 * r;
        }
        const Detection d = det.detect(fibres, q, geometry::PeriodicCell::open());
        ContactDetector<search::CellGrid> fresh;
        const Detection e = fresh.detect(fibres, q, geometry::PeriodicCell::open());
        REQUIRE(d.elements.size() == e.elements.size());
        CHECK(deepest(d).penetration == doctest::Approx(deepest(e).penetration));
    }
    CHECK(det.broad_phase_rebuilds() == 1);
    for (int n = 0; n < fibres.fibre(0).nodes(); ++n) {
        q[fibres.dof(0, n, 2)] -= 0.2 * r; // beyond the skin: rebuild
    }
    det.detect(fibres, q, geometry::PeriodicCell::open());
    CHECK(det.broad_phase_rebuilds() == 2);
}

TEST_SUITE_END();

TEST_SUITE_BEGIN("contact");

TEST_CASE("ContactDetector: zones and contact elements move continuously with the fibres") {
    // A fibre at 40 degrees over another, moved in 100 steps of r / 25 along the lower one
    // (and slightly down):
    // zone ends cross sample positions many times. The zone ends (at the threshold crossing of
    // the distance), the load-bearing elements' abscissae and the total of w * penetration must
    // change in proportion to the motion, with no jump of a sample spacing (the ends used to be
    // the samples +- half a spacing) or of a reweighting (the step used to be len / k).
    const double dz = 1.9 * r;
    const double step = 0.04 * r;
    double previous_a = 0;
    double previous_b = 0;
    double previous_load = 0;
    double worst_end = 0;
    double worst_load = 0;
    ContactDetector<search::BruteForce> det;
    const assembly::ElasticFibres<Beam> fibres(
        {straight({-0.5, 0, 0}, {0.5, 0, 0}, 20),
         straight(Vec3<double>(-0.3 * dir(40)), Vec3<double>(0.3 * dir(40)), 12)});
    for (int i = 0; i <= 100; ++i) {
        // Along the lower fibre, and down by an eightieth of that: the penetration grows from
        // 0.1 r to 0.15 r.
        const Vec3<double> shift(i * step, 0, dz - 0.0125 * i * step);
        const Detection d = run(det, fibres, translated(fibres, fibres.reference(), 1, shift));
        REQUIRE(d.zones.size() == 1);
        const auto& z = d.zones[0];
        double load = 0;
        for (const auto& e : d.elements) {
            load += e.weight * e.penetration;
        }
        if (i > 0) {
            // The ends move with the crossing, the load changes smoothly.
            worst_end = std::max(
                {worst_end, std::abs(z.a_l - previous_a - step) / step,
                 std::abs(z.b_l - previous_b - step) / step});
            worst_load = std::max(worst_load, std::abs(load - previous_load) / previous_load);
        }
        previous_a = z.a_l;
        previous_b = z.b_l;
        previous_load = load;
    }
    // A sample spacing is half an element (0.025, 31 steps): a jump would give 31 here.
    CHECK(worst_end < 0.5);
    // The load grows by about a half over the 100 steps, under a percent per step; the old
    // grid's reweightings changed it by tens of percent at once.
    CHECK(worst_load < 0.01);
    MESSAGE(
        "continuity: largest |d(zone end) / d(motion) - 1| = ", worst_end,
        ", largest relative change of sum w p per step = ", worst_load);
}

TEST_CASE("ContactDetector: two fibre tips that do not face each other across the crossing "
          "report no penetration") {
    // Fibre l starts at the origin and runs up z; fibre m starts 0.5 r aside and 2.5 r below l's
    // tip and runs away at 45 degrees: the tips are 2.55 r apart, inside the zone threshold
    // (3 r) but not touching. The cross product of the tangents is y, along which the tips are
    // only 0.5 r apart: a gap measured along it would report a penetration of 1.5 r.
    assembly::ElasticFibres<Beam> fibres(
        {straight({0, 0, 0}, {0, 0, 0.4}, 16),
         straight({0, 0.5 * r, -2.5 * r}, Vec3<double>(0.3, 0.5 * r, -2.5 * r - 0.3), 16)});
    ContactDetector<search::BruteForce> det;
    const Detection d = run(det, fibres, fibres.reference());
    REQUIRE_FALSE(d.zones.empty());
    for (const auto& e : d.elements) {
        CHECK(e.penetration == 0);
        CHECK(e.gap > 0.5 * r);
        CHECK(e.rule == NormalRule::centres);
    }
}

TEST_SUITE_END();

TEST_SUITE_BEGIN("contact");

TEST_CASE("ContactDetector: a crossing that moves through a periodic junction keeps its load, "
          "counted once") {
    // Two periodic lines, each cut at the face x = 1 (= 0) into two fibres: A along x at
    // z = 0.5, B at 40 degrees over it, 1.9 r higher (penetration 0.1 r). The crossing is moved
    // from x = 0.97 through the face to x = 1.03 (= 0.03): near the face the contact is shared by
    // the zones on both sides of the junction, and the fibre ends there touch the other line's
    // continuation through the image. Steps of r / 16. The total of w * penetration over all
    // elements must stay that of the crossing away from the face (a zone cut at a junction given
    // two contact steps of weight, as at a real tip, counted the contact twice) and move
    // continuously.
    const geometry::PeriodicCell cell(Vec3<double>(1, 1, 1));
    const double dz = 1.9 * r;
    const Vec3<double> u = dir(40);
    auto fibre = [](const Vec3<double>& a, const Vec3<double>& b) {
        return straight(a, b, std::max(2, static_cast<int>(std::round((b - a).norm() / 0.025))));
    };
    double reference = 0;
    double worst = 0;
    double worst_step = 0;
    double previous = 0;
    int junction_zones = 0;
    // The reference away from the face (x = 0.9), then 1.5 r either side of it.
    const int n = 48;
    for (int i = 0; i <= n + 1; ++i) {
        const double xc = i == 0 ? 0.9 : 0.97 + 0.06 * (i - 1) / n;
        const Vec3<double> c(xc, 0.5, 0.5 + dz);
        const double s1 = (1 - xc) / u.x(); // where B crosses x = 1
        const Vec3<double> back(1, 0, 0);
        std::vector<beam::Fibre<Beam>> fs{
            fibre({0.6, 0.5, 0.5}, {1.0, 0.5, 0.5}), fibre({0.0, 0.5, 0.5}, {0.4, 0.5, 0.5}),
            fibre(Vec3<double>(c - 0.3 * u), Vec3<double>(c + s1 * u)),
            fibre(Vec3<double>(c + s1 * u - back), Vec3<double>(c + 0.3 * u - back))};
        assembly::ElasticFibres<Beam> fibres(std::move(fs));
        DetectionSettings ds;
        ds.anchor_crossings = true; // as the compression driver
        ContactDetector<search::BruteForce> det(ds);
        det.set_chains({{0, 0.0}, {0, 0.4}, {1, 0.0}, {1, 0.3 + s1}});
        const Detection d = run(det, fibres, fibres.reference(), cell);
        double load = 0;
        for (const auto& e : d.elements) {
            load += e.weight * e.penetration;
        }
        int zones_in_contact = 0;
        for (const auto& z : d.zones) {
            bool loaded = false;
            for (int k = z.first_element; k < z.first_element + z.n_elements; ++k) {
                loaded = loaded || d.elements[static_cast<std::size_t>(k)].penetration > 0;
            }
            zones_in_contact += loaded ? 1 : 0;
        }
        junction_zones = std::max(junction_zones, zones_in_contact);
        if (i == 0) {
            reference = load;
            REQUIRE(reference > 0);
        } else if (i > 1) {
            worst_step = std::max(worst_step, std::abs(load - previous) / reference);
        }
        worst = std::max(worst, std::abs(load / reference - 1));
        previous = load;
    }
    // Near the face the contact is shared by several zones.
    CHECK(junction_zones >= 2);
    // Measured 7 % and 2.7 % (before: 2.5 times the load and jumps of 95 % of it). The rest of
    // the variation is the crossing's sampling as its closest approach reaches a zone's end.
    CHECK(worst < 0.15);
    CHECK(worst_step < 0.05);
    MESSAGE(
        "crossing through a junction: largest |sum w p / away from the face - 1| = ", worst,
        ", largest change per step of r / 16 = ", worst_step, ", zones in contact at most ",
        junction_zones);
}

TEST_SUITE_END();

TEST_SUITE_BEGIN("contact");

TEST_CASE("Normal direction: continuous through the switches between the crossing and centre "
          "rules") {
    // Fibres at 40 degrees in the xy plane; the centre direction turned from the cross product
    // (z) to the in-plane direction y in steps of 0.1 degree, then the fibres' angle taken from
    // 40 degrees down to 0 with the centre direction 20 degrees off z. The normal must be the
    // cross product and the centre direction at the ends of the first sweep, and turn in
    // proportion to the step everywhere (a hard switch turned it by 60 degrees at once).
    const double sin_switch = std::sin(3.0 * std::numbers::pi / 180);
    const Vec3<double> tl(1, 0, 0);
    const Vec3<double> tm = dir(40);
    const double step = 0.1 * std::numbers::pi / 180;
    double worst = 0;
    Vec3<double> previous = Vec3<double>::Zero();
    for (int i = 0; i <= 900; ++i) {
        const double a = i * step;
        const Vec3<double> d(0, std::sin(a), std::cos(a));
        const auto [n, rule] = normal_direction(d, tl, Vec3<double>::Zero(), tm, sin_switch);
        if (i == 0) {
            CHECK(n.isApprox(Vec3<double>::UnitZ(), 1e-12));
            CHECK(rule == NormalRule::crossing);
        } else {
            worst = std::max(worst, std::acos(std::clamp(n.dot(previous), -1.0, 1.0)) / step);
        }
        if (i == 900) {
            CHECK(n.isApprox(Vec3<double>::UnitY(), 1e-12));
            CHECK(rule == NormalRule::centres);
        }
        previous = n;
    }
    CHECK(worst < 5);
    double worst_angle = 0;
    const double off = 20 * std::numbers::pi / 180;
    const Vec3<double> d(0, std::sin(off), std::cos(off));
    for (int i = 0; i <= 400; ++i) {
        const Vec3<double> t = dir(40 - 0.1 * i);
        const auto [n, rule] = normal_direction(d, tl, Vec3<double>::Zero(), t, sin_switch);
        if (i > 0) {
            worst_angle =
                std::max(worst_angle, std::acos(std::clamp(n.dot(previous), -1.0, 1.0)) / step);
        }
        if (i == 400) {
            CHECK(n.isApprox(d, 1e-12)); // parallel fibres: the centre direction
        }
        previous = n;
    }
    // The 20 degrees between the rules are turned over the 3-degree blend window (sin 3 to
    // 2 sin 3 degrees), at most 1.5 times the mean rate with the smoothstep: about 10.
    CHECK(worst_angle < 15);
    MESSAGE(
        "normal turn per degree of centre direction at most ", worst,
        " degrees; per degree of fibre angle at most ", worst_angle, " degrees");
}

TEST_SUITE_END();

TEST_CASE("ContactDetector: with anchored grids, the inner contact elements of a zone of "
          "parallel fibres stay on a lattice of the step when the zone's ends move") {
    // Fibre l along x over [0, 1]; fibre m parallel, 1.5 r away, over [x0, x0 + 0.6]: the zone
    // is the overlap, its ends follow x0. Elements of 0.05 on both: contact step h = 0.025.
    const double h = 0.025;
    // The detection of a pair of fibres that must make one zone of more than 10 elements.
    auto one_zone = [](const assembly::ElasticFibres<Beam>& fibres, bool anchored) {
        DetectionSettings ds;
        ds.anchor_crossings = anchored;
        ContactDetector<search::BruteForce> det(ds);
        Detection d = run(det, fibres, fibres.reference());
        REQUIRE(d.zones.size() == 1);
        REQUIRE(d.zones[0].n_elements > 10);
        return d;
    };
    for (const bool anchored : {true, false}) {
        CAPTURE(anchored);
        double off_lattice = 0;
        for (const double shift : {0.0, 0.3, 0.55, 0.8}) {
            const double x0 = 0.2 + shift * h;
            assembly::ElasticFibres<Beam> fibres(
                {straight({0, 0, 0}, {1, 0, 0}, 20),
                 straight({x0, 0, 1.5 * r}, {x0 + 0.6, 0, 1.5 * r}, 12)});
            const Detection d = one_zone(fibres, anchored);
            const auto& z = d.zones[0];
            // Inner elements: all but the zone's two ends.
            for (int k = z.first_element + 1; k < z.first_element + z.n_elements - 1; ++k) {
                const double s = d.elements[static_cast<std::size_t>(k)].s_l;
                off_lattice = std::max(off_lattice, std::abs(s - h * std::round(s / h)));
            }
        }
        MESSAGE("largest distance of an inner element from the lattice: ", off_lattice / h, " h");
        if (anchored) {
            CHECK(off_lattice <= 1e-9 * h);
        } else {
            // Centred on the zone's middle, they move with it (by half the ends' motion).
            CHECK(off_lattice >= 0.1 * h);
        }
    }
    // Concentric arcs (radii R and R - 1.5 r): the intermediate geometry is shorter than the
    // zone's span on l, so points spaced by h along it drift off l's lattice away from the
    // anchor (0.6 h at the ends of a 16-step zone in the paper sample, where loop A then
    // alternated between two grids); every inner point of the grid is a lattice point of l.
    // (The element's particles are then where the plane normal to the intermediate geometry
    // there cuts the fibres, which depends on the zone's pairing of abscissae: 0.39 h off the
    // lattice here.)
    const double big = 0.2;
    auto arc = [&](double radius, double from, double length, int n_el) {
        return beam::make_fibre<Beam>(
            [=](double t) -> Vec3<double> {
                const double phi = (from + t * length) / radius;
                return {radius * std::sin(phi), radius * (1 - std::cos(phi)), 0};
            },
            n_el, r, mat, Vec3<double>::UnitZ());
    };
    double off_arc = 0;
    for (const double shift : {0.0, 0.3, 0.55, 0.8}) {
        const double rm = big - 1.5 * r;
        // Fibre m inside l's arc, its ends at fractions of a step along it.
        assembly::ElasticFibres<Beam> fibres(
            {arc(big, 0.0, 1.0, 20), arc(rm, (0.2 + shift * h) * rm / big, 0.6, 12)});
        const Detection d = one_zone(fibres, true);
        const auto& z = d.zones[0];
        for (int k = z.first_element + 1; k < z.first_element + z.n_elements - 1; ++k) {
            // The step of the zone: half the smaller element length, measured on the
            // quadratic elements of the arcs (within 1e-5 of 0.025).
            const auto& e = d.elements[static_cast<std::size_t>(k)];
            CHECK(e.step == doctest::Approx(h).epsilon(1e-4));
            const double s = z.s_l(e.t);
            off_arc = std::max(off_arc, std::abs(s - e.step * std::round(s / e.step)));
        }
    }
    MESSAGE("arcs: largest distance of an inner element from the lattice: ", off_arc / h, " h");
    CHECK(off_arc <= 1e-9 * h);
}

TEST_CASE("ContactDetector: a fibre that comes back crosses a straight fibre twice, the two "
          "crossings close along it, and gets a zone on each leg") {
    // Fibre l along x. Fibre m a hairpin: a leg along u (60 degrees in the xy plane) passing
    // 1.8 r above l at x = 0, a half turn, a leg back along -u passing 1.8 r below l at
    // x = 1.5 r. Both legs are within the closeness threshold of l over a common stretch, and
    // the closest point of m from a point of l jumps from one leg to the other (at x = 0.75 r),
    // the turn in between far from l. (The paper sample, seed 2 at 77.5 %: one zone then
    // covered both legs, its intermediate geometry paired sections 30 radii apart, and the
    // crossings, left without elements, let one fibre pass through the other.)
    const double d = 1.8 * r;
    const Vec3<double> u = dir(60);
    const Vec3<double> p1(0, 0, d);
    const Vec3<double> p2(1.5 * r, 0, -d);
    const double half = 0.2; // half length of the first leg
    const Hairpin pin = hairpin(p1, p2, u, half);
    const double turn = pin.turn;
    const auto& m = pin.fibre;
    auto l = straight({-0.3, 0, 0}, {0.3, 0, 0}, 24);
    assembly::ElasticFibres<Beam> fibres({l, m});
    DetectionSettings ds;
    ds.anchor_crossings = true;
    ContactDetector<search::BruteForce> det(ds);
    const Detection res = run(det, fibres, fibres.reference());
    // The crossings: the midpoints of the particles that touch, on the outlines of l at x = 0
    // and of m at p1 (first leg); at x = 1.5 r and p2 (second leg).
    const std::array<Vec3<double>, 2> at{
        Vec3<double>(0, 0, 0.5 * d), Vec3<double>(1.5 * r, 0, -0.5 * d)};
    std::array<double, 2> deepest_pen{0, 0};
    std::array<Vec3<double>, 2> deepest_at{
        Vec3<double>::Constant(1e9), Vec3<double>::Constant(1e9)};
    int pair_zones = 0;
    for (const auto& z : res.zones) {
        if (z.fibre_l == z.fibre_m) {
            continue; // the hairpin's turn is not part of the question
        }
        ++pair_zones;
        // A zone lies on one leg: its interval on m holds at most one crossing and none of
        // the turn.
        const bool on_first = z.b_m < 2 * half;
        const bool on_second = z.a_m > 2 * half + turn;
        CHECK((on_first || on_second));
        for (int k = z.first_element; k < z.first_element + z.n_elements; ++k) {
            const auto& el = res.elements[static_cast<std::size_t>(k)];
            // Every element pairs sections that face each other (particles on the outlines,
            // centre lines at most the threshold apart).
            CHECK((el.x_l - el.x_m).norm() < 2 * r);
            const int leg = on_first ? 0 : 1;
            if (el.penetration > deepest_pen[static_cast<std::size_t>(leg)]) {
                deepest_pen[static_cast<std::size_t>(leg)] = el.penetration;
                deepest_at[static_cast<std::size_t>(leg)] = 0.5 * (el.x_l + el.x_m);
            }
        }
    }
    CHECK(pair_zones >= 2);
    for (std::size_t leg = 0; leg < 2; ++leg) {
        CAPTURE(leg);
        // Each crossing has an element at its closest approach (to 0.1 r: the anchor is the
        // closest approach of the zone's paired sections), with the penetration of two straight
        // centre lines 1.8 r apart.
        CHECK(deepest_pen[leg] == doctest::Approx(2 * r - d).epsilon(1e-3));
        CHECK((deepest_at[leg] - at[leg]).norm() < 0.15 * r);
    }
}

TEST_CASE("ContactDetector: a zone's end stays on its own part of a fibre that comes back, "
          "where the other part is close only between two samples") {
    // Fibre l along x, sampled every 1.25 r. Fibre m a hairpin: a leg along u (60 degrees in the
    // xy plane) 1.8 r above l at x = 0, close to l for |x| < 2.8 r; the leg back 2.97 r below l
    // at x = x2, just beyond, close to l over about 1 r only (the threshold is 3 r), which can
    // fall between two samples of l. The end of the first leg's zone is found by bisection
    // between its last close sample and the next one: the closest point of m from a bisection
    // point must stay on the first leg. (The paper sample, seed 5 at 88.4 %: the bisection
    // took the other leg's closest point, the zone's interval on m grew to both legs, 1.4 long
    // against 0.11 on l, its elements paired sections that do not face each other, and a
    // crossing went without elements: an overlap of 0.7 r.)
    const double d1 = 1.8 * r;
    const double d2 = 2.97 * r;
    const Vec3<double> u = dir(60);
    auto l = straight({-0.3, 0, 0}, {0.3, 0, 0}, 12);
    int pair_zones = 0;
    for (int k = 0; k <= 14; ++k) {
        const double x2 = (2.8 + 0.1 * k) * r;
        CAPTURE(x2 / r);
        const Vec3<double> p1(0, 0, d1);
        const Vec3<double> p2(x2, 0, -d2);
        const double half = 0.2;
        const Hairpin pin = hairpin(p1, p2, u, half);
        const double turn = pin.turn;
        assembly::ElasticFibres<Beam> fibres({l, pin.fibre});
        DetectionSettings ds;
        ds.anchor_crossings = true;
        ContactDetector<search::BruteForce> det(ds);
        const Detection res = run(det, fibres, fibres.reference());
        for (const auto& z : res.zones) {
            if (z.fibre_l == z.fibre_m) {
                continue; // the hairpin's turn
            }
            ++pair_zones;
            // On m, the zone's interval holds one leg and none of the turn.
            const double a_m = z.fibre_m == 1 ? std::min(z.a_m, z.b_m) : z.a_l;
            const double b_m = z.fibre_m == 1 ? std::max(z.a_m, z.b_m) : z.b_l;
            CHECK((b_m < 2 * half || a_m > 2 * half + turn));
            for (int i = z.first_element; i < z.first_element + z.n_elements; ++i) {
                const auto& el = res.elements[static_cast<std::size_t>(i)];
                // Particles that face each other (the hairpin's first leg is 1.8 r from l,
                // its second 2.97 r; a zone over both legs paired sections 5 to 12 r apart).
                CHECK((el.x_l - el.x_m).norm() < 2 * r);
            }
        }
    }
    CHECK(pair_zones >= 15);
}

TEST_CASE("ContactDetector: the end of a fibre against the side of another (a T): the contact "
          "elements stand on the zone's intervals") {
    // Fibre m starts 1.8 r above the axis of fibre l and leaves it at angle theta from the
    // normal of l: the zone shrinks on l towards the projection of m's end (the trim at m's
    // fibre end), and the plane normal to its intermediate geometry cut l off the zone (the
    // paper sample at 82 %: up to a step on either side of a zone of 4e-5, and loop A cycled
    // between the two).
    for (const double theta : {0.0, 0.2, 0.5, 1.0}) {
        CAPTURE(theta);
        const Vec3<double> start(0.3, 0, 1.8 * r);
        const Vec3<double> away(std::sin(theta), 0.3 * std::sin(theta), std::cos(theta));
        assembly::ElasticFibres<Beam> fibres(
            {straight({0, 0, 0}, {0.6, 0, 0}, 24), straight(start, start + 0.3 * away, 12)});
        DetectionSettings ds;
        ds.anchor_crossings = true;
        ContactDetector<search::BruteForce> det(ds);
        const Detection d = run(det, fibres, fibres.reference());
        REQUIRE(!d.zones.empty());
        for (const auto& z : d.zones) {
            for (int k = z.first_element; k < z.first_element + z.n_elements; ++k) {
                const auto& e = d.elements[static_cast<std::size_t>(k)];
                const double tol = 1e-12;
                CHECK(e.s_l >= std::min(z.a_l, z.b_l) - tol);
                CHECK(e.s_l <= std::max(z.a_l, z.b_l) + tol);
                CHECK(e.s_m >= std::min(z.a_m, z.b_m) - tol);
                CHECK(e.s_m <= std::max(z.a_m, z.b_m) + tol);
            }
        }
    }
}

TEST_CASE("ContactDetector: a zone near the switch between a crossing grid and a lattice keeps "
          "its grid from one detection to the next (hysteresis)") {
    // Fibres crossing at 25 degrees, centre lines d apart: the zone's length falls through
    // 8 contact steps (h = 0.025) as d grows through about 2.1 r. Fibre m crosses l at
    // s_l = 0.5 + 0.3 h, off l's lattice, so that the two grids are told apart: a crossing grid
    // has an element at the crossing, a lattice has its inner points at multiples of h.
    const double h = 0.025;
    const double crossing = 0.5 + 0.3 * h;
    const Vec3<double> c(crossing - 0.5, 0, 0);
    const assembly::ElasticFibres<Beam> fibres(
        {straight(Vec3<double>(-0.5, 0, 0), Vec3<double>(0.5, 0, 0), 20),
         straight(c - 0.5 * dir(25), c + 0.5 * dir(25), 20)});
    // The configuration with the centre lines d apart.
    auto at = [&](double d) {
        const Vec3<double> up(0, 0, 0.5 * d);
        return translated(fibres, translated(fibres, fibres.reference(), 0, up), 1, -up);
    };
    DetectionSettings ds;
    ds.anchor_crossings = true;
    auto zone_of = [](const Detection& det) -> const ProximityZone& {
        REQUIRE(det.zones.size() == 1);
        return det.zones[0];
    };
    auto along_fresh = [&](double d) {
        ContactDetector<search::BruteForce> det(ds);
        return zone_of(run(det, fibres, at(d))).along;
    };
    // Inner elements on the lattice of l (zone parameter mapped to l), and the element nearest
    // the crossing.
    auto lattice_error = [&](const Detection& det) {
        const auto& z = zone_of(det);
        double off = 0;
        for (int k = z.first_element + 1; k < z.first_element + z.n_elements - 1; ++k) {
            const double s = z.s_l(det.elements[static_cast<std::size_t>(k)].t);
            off = std::max(off, std::abs(s - h * std::round(s / h)));
        }
        return off;
    };
    auto crossing_error = [&](const Detection& det) {
        double best = 1;
        for (const auto& e : det.elements) {
            best = std::min(best, std::abs(e.s_l - crossing));
        }
        return best;
    };
    REQUIRE(along_fresh(0.5 * r));
    REQUIRE_FALSE(along_fresh(2.6 * r));
    double lo = 0.5 * r;
    double hi = 2.6 * r;
    // 26 halvings bracket the switch to 2.1 r / 2^26 = 3e-8 r, within the 1e-6 r used below.
    for (int i = 0; i < 26; ++i) {
        const double mid = 0.5 * (lo + hi);
        (along_fresh(mid) ? lo : hi) = mid;
    }
    const double d_long = lo - 1e-6 * r;  // just over 8 steps: a lattice
    const double d_short = hi + 1e-6 * r; // just under: a crossing grid
    MESSAGE("switch at d = ", 0.5 * (lo + hi) / r, " r");
    const Vector q_long = at(d_long);
    const Vector q_short = at(d_short);
    {
        // Without history each side gets its own grid.
        ContactDetector<search::BruteForce> a(ds);
        const Detection dl = run(a, fibres, q_long);
        CHECK(zone_of(dl).along);
        CHECK(lattice_error(dl) <= 1e-9 * h);
        ContactDetector<search::BruteForce> b(ds);
        const Detection dsh = run(b, fibres, q_short);
        CHECK_FALSE(zone_of(dsh).along);
        CHECK(crossing_error(dsh) <= 1e-6 * h);
        CHECK(lattice_error(dsh) >= 0.2 * h);
    }
    // Each grid stays through the switch: a lattice until the zone is shorter than 7 steps
    // (d = 2.6 r), a crossing grid until it is longer than 9 (d = 0.5 r).
    for (const bool lattice : {true, false}) {
        CAPTURE(lattice);
        ContactDetector<search::BruteForce> det(ds);
        run(det, fibres, lattice ? q_long : q_short);
        const Detection d2 = run(det, fibres, lattice ? q_short : q_long);
        CHECK(zone_of(d2).along == lattice);
        CHECK((lattice ? lattice_error(d2) : crossing_error(d2)) <= 1e-6 * h);
        const Detection d3 = run(det, fibres, at(lattice ? 2.6 * r : 0.5 * r));
        CHECK((lattice ? zone_of(d3).length < 7 * h : zone_of(d3).length > 9 * h));
        CHECK(zone_of(d3).along != lattice);
    }
    {
        // The memory goes through a checkpoint: a detector restored from save_history() detects
        // as the one that wrote it (grid and normals), not as a fresh one.
        ContactDetector<search::BruteForce> det(ds);
        run(det, fibres, q_long);
        std::stringstream saved;
        det.save_history(saved);
        ContactDetector<search::BruteForce> restored(ds);
        restored.load_history(saved);
        const Detection a = run(det, fibres, q_short);
        const Detection b = run(restored, fibres, q_short);
        CHECK(zone_of(b).along);
        REQUIRE(a.elements.size() == b.elements.size());
        for (std::size_t i = 0; i < a.elements.size(); ++i) {
            CHECK(a.elements[i].s_l == b.elements[i].s_l);
            CHECK(a.elements[i].s_m == b.elements[i].s_m);
            CHECK((a.elements[i].normal - b.elements[i].normal).norm() == 0.0);
        }
        std::stringstream bad(
            "section detection_history\n1 0\n0 1 0 0 0 0x0p+0 0x1p-3 0x0p+0 0x1p-3 1 0 4\n");
        ContactDetector<search::BruteForce> other(ds);
        CHECK_THROWS_WITH_AS(
            other.load_history(bad), doctest::Contains("a range of the saved elements"),
            InvalidArgument);
    }
}

} // namespace TANGLE_TEST_UNIT
