// Contact points that follow the configuration inside Newton (ContactSettings::moving_points):
// the consistent tangent while a crossing slides, and a crossing dragged along a fibre.
#include "support/random.hpp"
#include "support/term_only.hpp"

#include <tangle/assembly/model.hpp>
#include <tangle/bc/loads.hpp>
#include <tangle/bc/supports.hpp>
#include <tangle/beam/fibre.hpp>
#include <tangle/contact/closest_approach.hpp>
#include <tangle/contact/fibre_contact.hpp>
#include <tangle/solver/contact_loop.hpp>

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <numbers>
#include <span>
#include <string>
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

beam::Fibre<Beam> straight(const Vec3<double>& a, const Vec3<double>& b, int n_el, double r) {
    return beam::make_straight_fibre<Beam>(a, b, n_el, r, mat);
}

DetectionSettings anchored() {
    DetectionSettings d;
    d.anchor_crossings = true;
    return d;
}

using test::tangent_error;
using test::TermOnly;

/// Every DOF perturbed by up to 1e-4 r, then fibre 1 moved by `drag` along x (its slip since
/// the commit).
void perturb_and_drag(
    const assembly::ElasticFibres<Beam>& fibres, Vector& q, double r, double drag) {
    for (Index i = 0; i < q.size(); ++i) {
        q[i] += test::uniform(-1e-4, 1e-4) * r;
    }
    for (int n = 0; n < fibres.fibre(1).nodes(); ++n) {
        q[fibres.dof(1, n, 0)] += drag;
    }
}

} // namespace

TEST_CASE("Moving contact points: the tangent equals central differences of the residual while "
          "a crossing slides (90, 30 and 5 degrees, stick and slip, periodic image)") {
    struct Case {
        const char* name;
        double degrees;
        double drag; // motion of fibre m along l's axis since the commit
        bool periodic;
        PointMotion motion;
    };
    constexpr double r = 0.02;
    for (const Case& cs : {
             Case{"90, stick", 90, 2e-5, false, PointMotion::crossing},
             Case{"90, slip", 90, 3e-3, false, PointMotion::crossing},
             Case{"30, slip", 30, 3e-3, false, PointMotion::crossing},
             Case{"30, stick", 30, 2e-5, false, PointMotion::crossing},
             Case{"5, slip (a contact along a length)", 5, 3e-3, false, PointMotion::projection},
             Case{"5, stick", 5, 2e-5, false, PointMotion::projection},
             Case{"90, slip through a periodic face", 90, 3e-3, true, PointMotion::crossing},
         }) {
        CAPTURE(cs.name);
        // Fibre l along x; fibre m at the angle, 0.3 r into l, its closest approach off the
        // element grid of both fibres; seen through the image (0, 0, -1) when periodic.
        const double lz = 1.0;
        const double zm = cs.periodic ? lz + 1.7 * r : 1.7 * r;
        const double a = cs.degrees * std::numbers::pi / 180;
        const Vec3<double> t(std::cos(a), std::sin(a), 0);
        const Vec3<double> c(0.037, 0, zm);
        assembly::ElasticFibres<Beam> fibres(
            {straight({-0.6, 0, 0}, {0.6, 0, 0}, 8, r),
             straight(c - 0.6 * t + Vec3<double>(0.011, 0, 0), c + 0.6 * t, 8, r)});
        const geometry::PeriodicCell cell(
            Vec3<double>(3, 3, lz), {false, false, cs.periodic}, Vec3<double>(-1.5, -1.5, -0.5));
        FibreContact<Beam> term(
            fibres, cell, RegularizedPenalty(0.05 * r), RegularizedCoulomb(0.3, 1e-3),
            ContactSettings{.penalty = 1.0, .moving_points = true}, anchored());
        Vector q = fibres.reference();
        term.refresh_elements(q, 0.0); // commits the reference
        perturb_and_drag(fibres, q, r, cs.drag);
        term.refresh_elements(q, 0.0);
        REQUIRE(!term.elements().empty());
        for (const auto& e : term.elements()) {
            CHECK(e.motion == cs.motion);
        }
        TermOnly<FibreContact<Beam>> sys(q.size(), term);
        sys.residual(term, q, 0.0);
        REQUIRE(term.active_elements() >= 1);
        const bool any_sliding =
            std::any_of(term.elements().begin(), term.elements().end(), [](const auto& e) {
                return e.sliding;
            });
        CHECK(any_sliding == (cs.drag > 1e-3));
        if (cs.motion == PointMotion::crossing) {
            // One element at the closest approach of the centre lines.
            REQUIRE(term.elements().size() == 1);
            const auto& e = term.elements().front();
            CHECK(!e.pinned_l);
            CHECK(!e.pinned_m);
        }
        const double err = tangent_error(term, q, 0.0, 1e-6 * r);
        CHECK(err < 1e-6);
        MESSAGE(std::string(cs.name), ": tangent error ", err);
    }
}

TEST_CASE("Moving contact points: a fibre wrapped around another is a contact along a length "
          "projected onto the fibre it wraps (not onto the arc, where no point is closest), "
          "tangent equal to central differences (stick, slip)") {
    // Fibre l: a thick straight fibre along x (radius 0.1). Fibre m (radius r) wraps half way
    // around it in the plane x = 0.013, 0.3 r into it; then dragged along x.
    constexpr double r = 0.02;
    const double big = 0.1;
    const double rc = big + r - 0.3 * r;
    for (const double drag : {2e-5, 3e-3}) {
        CAPTURE(drag);
        std::vector<Vec3<double>> nodes;
        const int n_el = 12;
        for (int k = 0; k <= 2 * n_el; ++k) {
            const double phi = std::numbers::pi * (0.1 + 0.8 * k / (2.0 * n_el));
            nodes.emplace_back(0.013, rc * std::cos(phi), rc * std::sin(phi));
        }
        auto arc = beam::make_fibre_from_nodes<Beam>(
            std::span<const Vec3<double>>(nodes), r, mat, Vec3<double>::UnitX());
        assembly::ElasticFibres<Beam> fibres({straight({-0.6, 0, 0}, {0.6, 0, 0}, 8, big), arc});
        const geometry::PeriodicCell cell = geometry::PeriodicCell::open(Vec3<double>::Constant(3));
        FibreContact<Beam> term(
            fibres, cell, RegularizedPenalty(0.05 * r), RegularizedCoulomb(0.3, 1e-3),
            ContactSettings{.penalty = 1.0, .moving_points = true}, anchored());
        Vector q = fibres.reference();
        term.refresh_elements(q, 0.0);
        perturb_and_drag(fibres, q, r, drag);
        term.refresh_elements(q, 0.0);
        REQUIRE(term.elements().size() >= 8);
        for (const auto& e : term.elements()) {
            CHECK(e.fibre_l == 0);
            CHECK(e.motion == PointMotion::projection_on_l);
        }
        TermOnly<FibreContact<Beam>> sys(q.size(), term);
        sys.residual(term, q, 0.0);
        REQUIRE(term.active_elements() >= 8);
        const bool any_sliding =
            std::any_of(term.elements().begin(), term.elements().end(), [](const auto& e) {
                return e.sliding;
            });
        CHECK(any_sliding == (drag > 1e-3));
        const double err = tangent_error(term, q, 0.0, 1e-6 * r);
        CHECK(err < 1e-6);
        MESSAGE(
            "wrap, drag ", drag, ": ", term.elements().size(), " elements, tangent error ", err);
    }
}

TEST_CASE("Moving contact points: the end of a fibre nearly along the normal pressed on another's "
          "side (a T contact, its support point softened towards the centre): tangent equal to "
          "central differences (stick, slip)") {
    constexpr double r = 0.02;
    for (const double drag : {2e-5, 3e-3}) {
        CAPTURE(drag);
        // Fibre l leaves m's side 3 degrees off the normal, its end centre 0.9 r from m's
        // centre line; fibre m along x.
        const double tilt = 3 * std::numbers::pi / 180;
        const Vec3<double> axis(std::sin(tilt), 0, std::cos(tilt));
        const Vec3<double> end(0.011, 0, 0.9 * r);
        assembly::ElasticFibres<Beam> fibres(
            {straight(end, end + 0.4 * axis, 8, r), straight({-0.6, 0, 0}, {0.6, 0, 0}, 8, r)});
        const geometry::PeriodicCell cell = geometry::PeriodicCell::open(Vec3<double>::Constant(3));
        const ContactSettings cs{.penalty = 1.0, .moving_points = true};
        FibreContact<Beam> term(
            fibres, cell, RegularizedPenalty(0.05 * r), RegularizedCoulomb(0.3, 1e-3), cs,
            anchored());
        Vector q = fibres.reference();
        term.refresh_elements(q, 0.0);
        perturb_and_drag(fibres, q, r, drag);
        term.refresh_elements(q, 0.0);
        TermOnly<FibreContact<Beam>> sys(q.size(), term);
        sys.residual(term, q, 0.0);
        REQUIRE(term.active_elements() >= 1);
        bool softened = false;
        for (const auto& e : term.elements()) {
            if (e.normal_force > 0) {
                // |G^T N| about sin 3 deg on the tilted fibre: its particle inside the outline.
                const auto& xi = e.fibre_l == 0 ? e.xi_l : e.xi_m;
                softened = softened || xi.norm() < 0.99 * r;
            }
        }
        CHECK(softened);
        const double err = tangent_error(term, q, 0.0, 1e-6 * r);
        CHECK(err < 1e-6);
        MESSAGE("T contact, drag ", drag, ": tangent error ", err);
    }
}

TEST_CASE("Moving contact points: the support points and the closest approach are exact") {
    // Two straight fibres crossing at 60 degrees, centre lines d0 apart at the closest
    // approach: the gap is d0 - 2r whatever the element grid, and the element sits at the
    // closest approach on both fibres.
    constexpr double r = 0.02;
    const double d0 = 1.9 * r;
    const double a = std::numbers::pi / 3;
    const Vec3<double> t(std::cos(a), std::sin(a), 0);
    const Vec3<double> c(0.0123, 0, d0);
    assembly::ElasticFibres<Beam> fibres(
        {straight({-0.5, 0, 0}, {0.5, 0, 0}, 7, r), straight(c - 0.4 * t, c + 0.5 * t, 9, r)});
    FibreContact<Beam, RegularizedPenalty, Frictionless> term(
        fibres, geometry::PeriodicCell::open(Vec3<double>::Constant(10)),
        RegularizedPenalty(0.05 * r), Frictionless{},
        ContactSettings{.penalty = 1.0, .moving_points = true}, anchored());
    const Vector q = fibres.reference();
    term.refresh_elements(q, 0.0);
    REQUIRE(term.elements().size() == 1);
    const auto& e = term.elements().front();
    CHECK(e.s_l == doctest::Approx(0.5 + 0.0123).epsilon(1e-12));
    CHECK(e.s_m == doctest::Approx(0.4).epsilon(1e-12));
    CHECK(e.penetration == doctest::Approx(2 * r - d0).epsilon(1e-10));
    const auto [xl, xm] = term.particles(e, q, 0.0);
    CHECK((xl - Vec3<double>(0.0123, 0, r)).norm() < 1e-14);
    CHECK((xm - Vec3<double>(0.0123, 0, d0 - r)).norm() < 1e-14);
}

TEST_CASE("Moving contact points: a crossing that passes a periodic junction of a line is "
          "carried by one element, with the same force on both sides") {
    // One straight line through the periodic face x = 1: fibre 0 on [0.3, 1], fibre 1 on [0, 0.3]
    // (its continuation through the face). A straight fibre 2 across it, 0.2 r into it, at
    // positions x that pass the junction. The zone of fibre 0 sees the crossing beyond its end
    // once it has passed, and its point is held at the end; that of fibre 1 likewise before.
    constexpr double r = 0.02;
    const geometry::PeriodicCell cell(Vec3<double>(1, 4, 4), {true, false, false}, {0, -2, -2});
    double reference = -1;
    double worst = 0;
    for (const double x : {0.95, 0.99, 0.999, 0.9999, 1.0001, 1.001, 1.01, 1.05}) {
        CAPTURE(x);
        assembly::ElasticFibres<Beam> fibres(
            {straight({0.3, 0, 0}, {1, 0, 0}, 7, r), straight({0, 0, 0}, {0.3, 0, 0}, 3, r),
             straight({x, -0.3, 1.8 * r}, {x, 0.3, 1.8 * r}, 6, r)});
        FibreContact<Beam, RegularizedPenalty, Frictionless> term(
            fibres, cell, RegularizedPenalty(0.05 * r), Frictionless{},
            ContactSettings{.penalty = 1.0, .moving_points = true}, anchored());
        term.set_chains({{0, 0.0}, {0, 0.7}, {1, 0.0}});
        const Vector q = fibres.reference();
        term.refresh_elements(q, 0.0);
        TermOnly<decltype(term)> sys(q.size(), term);
        sys.residual(term, q, 0.0);
        double total = 0;
        int loaded = 0;
        for (const auto& e : term.elements()) {
            total += e.weight * e.normal_force;
            loaded += e.normal_force > 0 ? 1 : 0;
        }
        CHECK(loaded == 1);
        if (reference < 0) {
            reference = total;
        }
        worst = std::max(worst, std::abs(total / reference - 1));
    }
    CHECK(reference > 0);
    CHECK(worst < 1e-9);
    MESSAGE("crossing through a periodic junction: total normal force constant to ", worst);
}

namespace {

using CrossingContact = FibreContact<Beam, RegularizedPenalty, RegularizedCoulomb>;

/// The directors of fibre 0's two end sections held, its y held at the first end (the other
/// end free along the fibre: no membrane force), z at both ends prescribed by @p z(lambda),
/// an offset from the reference.
void hold_ends(
    assembly::DofMap& dofs,
    const assembly::ElasticFibres<Beam>& fibres,
    const Vector& ref,
    const std::function<double(double)>& z) {
    const int last = fibres.fibre(0).nodes() - 1;
    for (const int n : {0, last}) {
        bc::fix_components(dofs, fibres, ref, 0, n, {3, 4, 5, 6, 7, 8});
        if (n == 0) {
            bc::fix_components(dofs, fibres, ref, 0, n, {bc::y});
        }
        const Index iz = fibres.dof(0, n, bc::z);
        const double zr = ref[iz];
        dofs.fix_motion(iz, [zr, z](double l) { return zr + z(l); });
    }
}

/// Total normal force (sum of weight x R_N) and deepest penetration of the contact elements.
std::pair<double, double> contact_load(const CrossingContact& t) {
    double rn = 0;
    double p = 0;
    for (const auto& c : t.elements()) {
        rn += c.weight * c.normal_force;
        p = std::max(p, c.penetration);
    }
    return {rn, p};
}

struct SlideRun {
    bool completed = false;
    std::string message;
    std::vector<double> u, normal, drag, penetration;
    std::vector<int> iterations, contact_sets;
    std::vector<double> s_m;
    double analytic = 0; ///< 192 E I (delta - p) / L^3 at the last increment
};

/// Fibre l (length L along y, 16 elements, both ends clamped, one free axially) pressed by
/// delta onto a rigid fibre m along x over lambda in [0, 1], then dragged along m by `travel`
/// over lambda in [1, 2] in `steps` increments (every node of l moves with the drag, so that the
/// sum of their reactions along x is the friction force).
SlideRun slide_crossing(double mu, double travel, int steps) {
    constexpr double r = 0.01;
    constexpr double len = 0.8;
    const double delta = 0.2 * r;
    const double x0 = 0.013;
    assembly::ElasticFibres<Beam> fibres(
        {straight({x0, -0.5 * len, 2 * r}, {x0, 0.5 * len, 2 * r}, 16, r),
         straight({-0.5, 0, 0}, {0.5, 0, 0}, 20, r)});
    const Vector ref = fibres.reference();
    assembly::DofMap dofs(fibres.dofs());
    for (int n = 0; n < fibres.fibre(1).nodes(); ++n) {
        bc::clamp(dofs, fibres, ref, 1, n);
    }
    auto press = [delta](double l) { return -delta * std::min(l, 1.0); };
    auto drag = [travel](double l) { return l <= 1 ? 0.0 : travel * (l - 1); };
    const int last = fibres.fibre(0).nodes() - 1;
    for (int n = 0; n <= last; ++n) {
        const Index ix = fibres.dof(0, n, bc::x);
        const double xr = ref[ix];
        dofs.fix_motion(ix, [xr, drag](double l) { return xr + drag(l); });
    }
    hold_ends(dofs, fibres, ref, press);
    using Term = CrossingContact;
    Term contact(
        fibres, geometry::PeriodicCell::open(Vec3<double>::Constant(10)),
        RegularizedPenalty(0.01 * r), RegularizedCoulomb(mu, 1e-3 * r),
        ContactSettings{.penalty = 1.0, .moving_points = true}, anchored());
    assembly::Model<assembly::ElasticFibres<Beam>, Term> model(
        std::move(dofs), ref, fibres, contact);
    Vector q = model.initial_guess();
    solver::Factorization<solver::Lu> lin;
    solver::SteppingOptions so;
    so.initial_step = 1.0 / steps;
    so.max_step = 1.0 / steps;
    so.lambda_end = 2.0;
    SlideRun out;
    const auto rep = solver::solve_contact_incremental(
        model, q, 0.0, lin, so, solver::NewtonOptions{},
        solver::ContactLoopOptions{.tolerance = 1e-8},
        [&](const solver::IncrementRecord& rec, const Vector& qr) {
            const Vector& rf = model.full_residual(qr, rec.lambda);
            const auto& t = model.template term<Term>();
            const auto [rn, p] = contact_load(t);
            out.u.push_back(drag(rec.lambda));
            out.normal.push_back(rn);
            double fx = 0;
            for (int n = 0; n <= last; ++n) {
                fx += rf[fibres.dof(0, n, bc::x)];
            }
            out.drag.push_back(fx);
            out.penetration.push_back(p);
            out.iterations.push_back(rec.iterations);
            out.contact_sets.push_back(rec.contact_sets);
            out.s_m.push_back(t.elements().empty() ? -1 : t.elements().front().s_m);
            const double ei = std::numbers::pi * std::pow(r, 4) / 4;
            out.analytic = 192 * ei * (delta * std::min(rec.lambda, 1.0) - p) / std::pow(len, 3);
        });
    out.completed = rep.completed;
    out.message = rep.message;
    return out;
}

} // namespace

TEST_CASE("Moving contact points: a crossing dragged along a rigid fibre over five element "
          "lengths keeps its normal force, Newton converges in a few iterations and loop A "
          "never changes the contact set, with friction the drag force is mu N") {
    const double travel = 0.25; // five elements of the rigid fibre
    for (const double mu : {0.0, 0.2}) {
        CAPTURE(mu);
        const SlideRun run = slide_crossing(mu, travel, 20);
        INFO(run.message);
        REQUIRE(run.completed);
        // 20 increments of each phase, and those the stepper inserts (it shortens the step
        // after the contact opens: SteppingOptions::max_contact_change).
        REQUIRE(run.u.size() >= 40);
        REQUIRE(run.u.size() <= 44);
        // The first increment of the drag ends past lambda = 1: the press is complete.
        std::size_t press_end = 0;
        while (press_end < run.u.size() && run.u[press_end] == 0) {
            ++press_end;
        }
        REQUIRE(press_end >= 19);
        REQUIRE(press_end + 1 < run.u.size());
        const double n0 = run.normal[press_end];
        CHECK(n0 > 0);
        // Beam theory for the clamped-clamped fibre l (shear and the penetration aside).
        CHECK(n0 == doctest::Approx(run.analytic).epsilon(0.02));
        double worst_normal = 0;
        double worst_drag = 0;
        int worst_its = 0;
        int worst_sets = 0;
        for (std::size_t i = press_end + 1; i < run.u.size(); ++i) {
            worst_normal = std::max(worst_normal, std::abs(run.normal[i] / n0 - 1));
            worst_its = std::max(worst_its, run.iterations[i]);
            worst_sets = std::max(worst_sets, run.contact_sets[i]);
            if (i >= press_end + 3 && mu > 0) {
                worst_drag = std::max(
                    worst_drag,
                    std::abs(std::abs(run.drag[i]) / (mu * run.normal[i] + 1e-300) - 1));
            }
        }
        // The contact point crossed five elements of m.
        CHECK(
            run.s_m.back() - run.s_m[press_end]
            == doctest::Approx(run.u.back() - run.u[press_end]).epsilon(1e-9));
        CHECK(worst_normal < 0.01);
        CHECK(worst_its <= 6);
        CHECK(worst_sets == 1);
        if (mu > 0) {
            CHECK(worst_drag < 0.01);
        }
        MESSAGE(
            "sliding crossing, mu = ", mu, ": N / N(start) - 1 up to ", worst_normal,
            ", N / beam theory = ", n0 / run.analytic,
            ", Newton iterations per increment <= ", worst_its,
            ", contact sets per increment <= ", worst_sets, ", |T / (mu N) - 1| <= ", worst_drag);
    }
}

namespace {

struct PressRun {
    bool completed = false;
    std::string message;
    double z_mid = 0;        ///< height of fibre l's middle node over fibre m's centre line
    double normal_force = 0; ///< sum of weight x normal force of the contact elements
    int travel_updates = 0;
    double bending = 0; ///< 192 E I delta / L^3 for the end drop delta below the contact
};

/// Fibre l (along y, ends clamped, one free axially) 5 r above a clamped fibre m (along x), out of
/// the detection's reach (the centre lines 3 r apart at most count as close), its ends moved down
/// by 7 r in one increment: without contact its middle would end 2 r below m's centre line.
PressRun press_from_afar(double max_travel) {
    constexpr double r = 0.01;
    constexpr double len = 0.8;
    const double x0 = 0.013;
    const double drop = 7 * r;
    assembly::ElasticFibres<Beam> fibres(
        {straight({x0, -0.5 * len, 5 * r}, {x0, 0.5 * len, 5 * r}, 16, r),
         straight({-0.5, 0, 0}, {0.5, 0, 0}, 20, r)});
    const Vector ref = fibres.reference();
    assembly::DofMap dofs(fibres.dofs());
    for (int n = 0; n < fibres.fibre(1).nodes(); ++n) {
        bc::clamp(dofs, fibres, ref, 1, n);
    }
    const int last = fibres.fibre(0).nodes() - 1;
    hold_ends(dofs, fibres, ref, [drop](double l) { return -drop * l; });
    for (const int n : {0, last}) {
        bc::fix_components(dofs, fibres, ref, 0, n, {bc::x});
    }
    using Term = CrossingContact;
    Term contact(
        fibres, geometry::PeriodicCell::open(Vec3<double>::Constant(10)),
        RegularizedPenalty(0.01 * r), RegularizedCoulomb(0.0, 1e-3 * r),
        ContactSettings{.penalty = 1.0, .moving_points = true}, anchored());
    assembly::Model<assembly::ElasticFibres<Beam>, Term> model(
        std::move(dofs), ref, fibres, contact);
    Vector q = model.initial_guess();
    solver::Factorization<solver::Lu> lin;
    solver::SteppingOptions so;
    so.initial_step = 1.0;
    so.max_step = 1.0;
    so.lambda_end = 1.0;
    solver::NewtonOptions no;
    no.damping = 1e-3;
    no.max_travel = max_travel;
    no.travel = solver::MaxAbsOver{fibres.reduced_position_dofs(model.dofs()), {}};
    PressRun out;
    const auto rep = solver::solve_contact_incremental(
        model, q, 0.0, lin, so, no, solver::ContactLoopOptions{.tolerance = 1e-8},
        [&](const solver::IncrementRecord& rec, const Vector& qr) {
            Vector qf;
            model.expand(qr, rec.lambda, qf);
            out.z_mid = qf[fibres.dof(0, last / 2, bc::z)];
            const auto [rn, p] = contact_load(model.template term<Term>());
            out.normal_force = rn;
            out.travel_updates = rec.travel_updates;
            const double ei = std::numbers::pi * std::pow(r, 4) / 4;
            // The ends end at 5 r - 7 r = -2 r, the contact at 2 r - p: a drop of 4 r - p.
            out.bending = 192 * ei * (4 * r - p) / std::pow(len, 3);
        });
    out.completed = rep.completed;
    out.message = rep.message;
    return out;
}

} // namespace

TEST_CASE("Contact loop with max_travel: a fibre pressed from out of the detection's reach onto "
          "another in one increment stays on its side and bears on it, Newton's unbounded step "
          "passes it through") {
    constexpr double r = 0.01;
    const PressRun bounded = press_from_afar(0.5 * r);
    INFO(bounded.message);
    REQUIRE(bounded.completed);
    CHECK(bounded.travel_updates >= 2);
    CHECK(bounded.z_mid > 1.5 * r);
    CHECK(bounded.z_mid < 2 * r);
    // Beam theory of the clamped-clamped fibre under its middle load (deflection 4 r = L / 20).
    CHECK(bounded.normal_force == doctest::Approx(bounded.bending).epsilon(0.03));
    const PressRun unbounded = press_from_afar(0.0);
    MESSAGE(
        "pressed from 5 r: with max_travel 0.5 r the middle ends at ", bounded.z_mid / r,
        " r after ", bounded.travel_updates, " new contact sets, force / beam theory ",
        bounded.normal_force / bounded.bending, "; without, at ", unbounded.z_mid / r, " r (",
        unbounded.completed ? "completed" : unbounded.message, ")");
    CHECK((!unbounded.completed || unbounded.z_mid < 0));
}

namespace {

/// How the contact of two straight fibres crossing at an angle is carried.
struct Treatment {
    double share = -1;  ///< the zone's point share (every element agrees)
    int points = 0;     ///< crossing elements
    int lines = 0;      ///< projected (line) elements
    double point_w = 0; ///< their weights, summed
    double line_w = 0;
    double step = 0;
    double extent = 0; ///< the zone's extent on fibre l
};

/// The treatments of the contact elements of two straight fibres crossing at each angle in
/// turn (degrees), 2.02 r apart, each detection refreshed from the last; with commit_between,
/// the configuration is committed before each refresh (a new increment), otherwise only before
/// the first (the refreshes of loop A within one attempt).
std::vector<Treatment> treatments(const std::vector<double>& angles, bool commit_between) {
    constexpr double r = 0.01;
    assembly::ElasticFibres<Beam> fibres(
        {straight({-0.25, 0, 0}, {0.25, 0, 0}, 10, r),
         straight({-0.25, 0, 2.02 * r}, {0.25, 0, 2.02 * r}, 10, r)});
    const Vector ref = fibres.reference();
    CrossingContact t(
        fibres, geometry::PeriodicCell::open(Vec3<double>::Constant(10)),
        RegularizedPenalty(0.01 * r), RegularizedCoulomb(0.0, 1e-3 * r),
        ContactSettings{.penalty = 1.0, .moving_points = true}, anchored());
    std::vector<Treatment> out;
    for (const double deg : angles) {
        // Fibre 1 turned about the vertical through the middle (positions and section vectors).
        const double a = deg * std::numbers::pi / 180;
        Eigen::Matrix3d rot;
        rot << std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1;
        Vector q = ref;
        for (int n = 0; n < fibres.fibre(1).nodes(); ++n) {
            for (int c = 0; c < 3; ++c) {
                const Index i = fibres.dof(1, n, 3 * c);
                const Vec3<double> v = ref.segment<3>(i);
                q.segment<3>(i) = c == 0 ? Vec3<double>(rot * (v - Vec3<double>(0, 0, v.z())))
                                               + Vec3<double>(0, 0, v.z())
                                         : Vec3<double>(rot * v);
            }
        }
        if (commit_between || out.empty()) {
            t.commit(q, 0.0);
        }
        t.refresh_elements(q, 0.0);
        REQUIRE(!t.elements().empty());
        REQUIRE(t.zones().size() == 1);
        Treatment tr;
        tr.share = t.elements().front().point_share;
        tr.step = t.elements().front().step;
        tr.extent = t.zones().front().b_l - t.zones().front().a_l;
        for (const auto& c : t.elements()) {
            CHECK(c.point_share == tr.share); // one share per zone
            if (c.patch) {
                continue; // beside the crossing's point (ContactSettings::crossing_patch)
            }
            if (c.motion == PointMotion::crossing) {
                ++tr.points;
                tr.point_w += c.weight;
            } else {
                ++tr.lines;
                tr.line_w += c.weight;
            }
        }
        out.push_back(tr);
    }
    return out;
}

} // namespace

TEST_CASE("Moving contact points: between 15 and 25 degrees a crossing is both a point and a "
          "line contact, the point's share a smoothstep of the angle") {
    const std::vector<double> angles{10, 14.9, 15.1, 17.5, 20, 22.5, 24.9, 25.1, 35};
    const auto tr = treatments(angles, true);
    for (std::size_t i = 0; i < angles.size(); ++i) {
        CAPTURE(angles[i]);
        const double u = std::clamp((angles[i] - 15) / 10, 0.0, 1.0);
        CHECK(tr[i].share == doctest::Approx(u * u * (3 - 2 * u)).epsilon(1e-6));
        // The point elements carry the share of a contact step, the line elements the rest of
        // the zone's extent.
        CHECK(tr[i].point_w == doctest::Approx(tr[i].share * tr[i].step).epsilon(1e-12));
        CHECK(tr[i].line_w == doctest::Approx((1 - tr[i].share) * tr[i].extent).epsilon(1e-9));
        CHECK((tr[i].points > 0) == (angles[i] > 15));
        CHECK((tr[i].lines > 0) == (angles[i] < 25));
    }
    // Continuous: no step between neighbouring angles larger than the smoothstep's slope
    // allows (1.5 / 10 per degree).
    for (std::size_t i = 1; i < angles.size(); ++i) {
        CHECK(
            std::abs(tr[i].share - tr[i - 1].share) <= 0.15 * (angles[i] - angles[i - 1]) + 1e-12);
    }
}

TEST_CASE("Moving contact points: within an attempt a zone keeps the point share its first "
          "refresh gave it through the refreshes of loop A, it changes at the next increment") {
    const auto within = treatments({35, 14, 20}, false);
    CHECK(within[0].share == 1);
    CHECK(within[1].share == 1);
    CHECK(within[2].share == 1);
    CHECK(within[1].lines == 0);
    const auto line = treatments({13, 35, 20}, false);
    CHECK(line[0].share == 0);
    CHECK(line[1].share == 0);
    CHECK(line[2].share == 0);
    CHECK(line[1].points == 0);
    const auto across = treatments({35, 14, 20}, true);
    CHECK(across[0].share == 1);
    CHECK(across[1].share == 0);
    CHECK(across[2].share == doctest::Approx(0.5).epsilon(1e-6));
}

TEST_CASE("Moving contact points: a crossing keeps its own point share within an attempt "
          "beside a line contact of the same fibres that overlaps it on l") {
    // Fibre m lies along the top of fibre l up to x = -0.025, rises, and comes back under l
    // across it at x = 0.015: two zones of one pair whose intervals on l overlap, one along
    // (share 0) and one a crossing at 90 degrees (share 1). Its centre line is a polyline with
    // its corners rounded by arcs of radius 2.5 r, sampled densely.
    constexpr double r = 0.01;
    const double d = 2.02 * r;
    const std::vector<Vec3<double>> corners{{-0.15, 0, d},     {0, 0, d},        {0, 0, 0.1},
                                            {0.015, 0.1, 0.1}, {0.015, 0.1, -d}, {0.015, -0.1, -d}};
    const double fillet = 2.5 * r;
    std::vector<Vec3<double>> dense{corners.front()};
    for (std::size_t i = 1; i + 1 < corners.size(); ++i) {
        const Vec3<double> u = (corners[i] - corners[i - 1]).normalized();
        const Vec3<double> v = (corners[i + 1] - corners[i]).normalized();
        const double turn = std::acos(std::clamp(u.dot(v), -1.0, 1.0));
        const Vec3<double> n = (v - v.dot(u) * u).normalized();
        const Vec3<double> start = corners[i] - fillet * std::tan(turn / 2) * u;
        const Vec3<double> centre = start + fillet * n;
        for (int k = 0; k <= 200; ++k) {
            const double phi = turn * k / 200;
            dense.emplace_back(centre + fillet * (-std::cos(phi) * n + std::sin(phi) * u));
        }
    }
    dense.push_back(corners.back());
    auto curve = [&](double t) {
        const double x = t * static_cast<double>(dense.size() - 1);
        const auto i = std::min(static_cast<std::size_t>(x), dense.size() - 2);
        const double a = x - static_cast<double>(i);
        return Vec3<double>((1 - a) * dense[i] + a * dense[i + 1]);
    };
    assembly::ElasticFibres<Beam> fibres(
        {straight({-0.25, 0, 0}, {0.25, 0, 0}, 10, r), beam::make_fibre<Beam>(curve, 50, r, mat)});
    const Vector q = fibres.reference();
    CrossingContact t(
        fibres, geometry::PeriodicCell::open(Vec3<double>::Constant(10)),
        RegularizedPenalty(0.01 * r), RegularizedCoulomb(0.0, 1e-3 * r),
        ContactSettings{.penalty = 1.0, .moving_points = true}, anchored());
    // The crossing's elements are those on the branch of m under l (beyond an arc length of
    // 0.4; the branch along l ends before 0.2).
    struct Shares {
        double along = -1;
        double crossing = -1;
        int points = 0;
    };
    auto shares = [&] {
        Shares out;
        for (const auto& c : t.elements()) {
            (c.s_m > 0.4 ? out.crossing : out.along) = c.point_share;
            out.points += c.motion == PointMotion::crossing ? 1 : 0;
        }
        return out;
    };
    t.commit(q, 0.0);
    t.refresh_elements(q, 0.0);
    const Shares first = shares();
    REQUIRE(first.along == 0);
    REQUIRE(first.crossing == 1);
    REQUIRE(first.points == 1);
    // The two zones overlap on l within a contact step: the case the lookup must tell apart.
    REQUIRE(t.zones().size() == 2);
    const auto& za = t.zones()[0];
    const auto& zb = t.zones()[1];
    const double step = t.elements().front().step;
    REQUIRE(std::max(za.a_l, zb.a_l) <= std::min(za.b_l, zb.b_l) + step);
    // A second refresh of the same attempt: the crossing keeps its point, the line its lattice.
    t.refresh_elements(q, 0.0);
    const Shares second = shares();
    CHECK(second.along == 0);
    CHECK(second.crossing == 1);
    CHECK(second.points == 1);
}

namespace {

struct TurnRun {
    bool completed = false;
    std::string message;
    std::vector<double> angle, normal, penetration, share;
    std::vector<int> iterations, contact_sets;
};

/// Fibre l (length L, 16 elements, both ends clamped r / 2 above the touching height) pressed
/// by a force P at its middle onto a clamped fibre m along x (the bending of l takes about a
/// third of P, the contact the rest), then turned about the vertical through its middle from
/// 90 to 0 degrees in increments of 0.5 degree, its clamps turning with it.
TurnRun turn_crossing(double blend_deg, double line_resolution) {
    constexpr double r = 0.01;
    constexpr double len = 0.8;
    const double x0 = 0.013;
    const double lift = 0.5 * r;
    assembly::ElasticFibres<Beam> fibres(
        {straight({x0, -0.5 * len, 2 * r + lift}, {x0, 0.5 * len, 2 * r + lift}, 16, r),
         straight({-0.5, 0, 0}, {0.5, 0, 0}, 20, r)});
    const Vector ref = fibres.reference();
    assembly::DofMap dofs(fibres.dofs());
    for (int n = 0; n < fibres.fibre(1).nodes(); ++n) {
        bc::clamp(dofs, fibres, ref, 1, n);
    }
    // The turn: phi = 0 up to lambda = 1, then -90 degrees x (lambda - 1).
    auto phi = [](double l) { return -std::numbers::pi / 2 * std::clamp(l - 1, 0.0, 1.0); };
    const int last = fibres.fibre(0).nodes() - 1;
    for (const int n : {0, last}) {
        const Vec3<double> p = ref.segment<3>(fibres.dof(0, n, 0));
        for (int c = 0; c < 9; ++c) {
            const Index i = fibres.dof(0, n, c);
            const int k = c % 3;
            const Vec3<double> v = c < 3 ? Vec3<double>(p - Vec3<double>(x0, 0, 0))
                                         : Vec3<double>(ref.segment<3>(fibres.dof(0, n, c - k)));
            const double base = c < 3 && k == 0 ? x0 : 0;
            dofs.fix_motion(i, [v, k, base, phi](double l) {
                const double a = phi(l);
                const double rx = std::cos(a) * v.x() - std::sin(a) * v.y();
                const double ry = std::sin(a) * v.x() + std::cos(a) * v.y();
                return base + (k == 0 ? rx : k == 1 ? ry : v.z());
            });
        }
    }
    const double ei = std::numbers::pi * std::pow(r, 4) / 4;
    const double force = 3 * 192 * ei * lift / std::pow(len, 3);
    using Term = CrossingContact;
    Term contact(
        fibres, geometry::PeriodicCell::open(Vec3<double>::Constant(10)),
        RegularizedPenalty(0.01 * r), RegularizedCoulomb(0.0, 1e-3 * r),
        ContactSettings{
            .penalty = 1.0,
            .moving_points = true,
            .point_angle_blend_deg = blend_deg,
            .line_resolution = line_resolution},
        anchored());
    bc::NodalLoads press([](double l) { return std::min(l, 1.0); });
    press.add(fibres.dof(0, last / 2, bc::z), -force);
    assembly::Model<assembly::ElasticFibres<Beam>, bc::NodalLoads, Term> model(
        std::move(dofs), ref, fibres, press, contact);
    Vector q = model.initial_guess();
    solver::Factorization<solver::Lu> lin;
    solver::SteppingOptions so;
    so.initial_step = 0.1;
    so.max_step = 0.1;
    so.lambda_end = 1.0;
    TurnRun out;
    auto record = [&](const solver::IncrementRecord& rec, const Vector&) {
        if (rec.lambda <= 1) {
            return;
        }
        const auto& t = model.template term<Term>();
        const auto [rn, pen] = contact_load(t);
        out.angle.push_back(90 + phi(rec.lambda) * 180 / std::numbers::pi);
        out.normal.push_back(rn);
        out.penetration.push_back(pen);
        out.share.push_back(t.elements().empty() ? -1 : t.elements().front().point_share);
        out.iterations.push_back(rec.iterations);
        out.contact_sets.push_back(rec.contact_sets);
    };
    const solver::ContactLoopOptions loop{.tolerance = 1e-8};
    auto rep = solver::solve_contact_incremental(
        model, q, 0.0, lin, so, solver::NewtonOptions{}, loop, record);
    if (rep.completed) {
        so.initial_step = 1.0 / 180;
        so.max_step = 1.0 / 180;
        so.lambda_end = 2.0;
        rep = solver::solve_contact_incremental(
            model, q, 1.0, lin, so, solver::NewtonOptions{}, loop, record);
    }
    out.completed = rep.completed;
    out.message = rep.message;
    return out;
}

/// The largest change of the total normal force between neighbouring increments, relative to
/// the force, and the angle at which it happens.
std::pair<double, double> largest_jump(const TurnRun& run) {
    double worst = 0;
    double at = 0;
    for (std::size_t i = 1; i < run.normal.size(); ++i) {
        const double j = std::abs(run.normal[i] / run.normal[i - 1] - 1);
        if (j > worst) {
            worst = j;
            at = run.angle[i];
        }
    }
    return {worst, at};
}

} // namespace

TEST_CASE("Moving contact points: a crossing turned from 90 to 0 degrees under load, through "
          "the point/line blend, shows no jump in its contact force") {
    const TurnRun run = turn_crossing(5, 0.25);
    INFO(run.message);
    REQUIRE(run.completed);
    REQUIRE(run.angle.size() >= 180);
    CHECK(run.angle.back() == doctest::Approx(0.0));
    const auto [jump, at] = largest_jump(run);
    int worst_its = 0;
    int worst_sets = 0;
    double deepest = 0;
    for (std::size_t i = 0; i < run.angle.size(); ++i) {
        worst_its = std::max(worst_its, run.iterations[i]);
        worst_sets = std::max(worst_sets, run.contact_sets[i]);
        deepest = std::max(deepest, run.penetration[i]);
    }
    const TurnRun hard = turn_crossing(0, 0.25);
    const auto [hard_jump, hard_at] = largest_jump(hard);
    // The line lattice at the contact step, 2.5 r: the overlap of a crossing between two of its
    // points, uncarried, grows as the share of the point elements fades.
    const TurnRun coarse = turn_crossing(5, 0);
    const auto [coarse_jump, coarse_at] = largest_jump(coarse);
    MESSAGE(
        "turned crossing: contact force ", run.normal.front(), " at 90 degrees, ",
        run.normal.back(), " at 0; largest change between increments ", jump, " at ", at,
        " degrees (a switch without the blend: ", hard_jump, " at ", hard_at,
        " degrees; the line lattice at the contact step: ", coarse_jump, " at ", coarse_at,
        " degrees); deepest penetration ", deepest / 0.01, " r; Newton iterations <= ", worst_its,
        ", contact sets <= ", worst_sets);
    CHECK(jump < 0.01);
    CHECK(deepest <= 0.05 * 0.01);
    CHECK(coarse.completed);
    CHECK(coarse_jump > 0.01);
    // The blend is crossed: point contact above 25 degrees, both in the band, line below 15.
    for (std::size_t i = 0; i < run.angle.size(); ++i) {
        if (run.angle[i] > 25.5) {
            CHECK(run.share[i] == 1);
        } else if (run.angle[i] < 14.5) {
            CHECK(run.share[i] == 0);
        }
    }
}

TEST_CASE("Moving contact points: a line contact's points are material points of fibre l on "
          "a lattice of its contact step, whatever the zone's ends (the distance threshold) do") {
    // Two straight fibres 4 degrees apart, pressed 0.3 r into each other near x = 0.03, fibre m
    // shifted along its axis so that the zone is not symmetric. The same configuration
    // detected with two distance thresholds (margins 0.5 and 0.9 of the radii): the zones'
    // ends differ, the loaded points do not.
    constexpr double r = 0.01;
    const double a = 4 * std::numbers::pi / 180;
    const Vec3<double> t(std::cos(a), 0, std::sin(a));
    const Vec3<double> c(0.03, 0, 1.7 * r);
    assembly::ElasticFibres<Beam> fibres(
        {straight({-0.3, 0, 0}, {0.3, 0, 0}, 40, r), straight(c - 0.31 * t, c + 0.37 * t, 40, r)});
    const Vector q = fibres.reference();
    struct Detected {
        std::vector<ContactElementState> elements;
        double force = 0;
        double length = 0;
    };
    auto detect = [&](double margin) {
        DetectionSettings d = anchored();
        d.margin = margin;
        FibreContact<Beam> term(
            fibres, geometry::PeriodicCell::open(Vec3<double>::Constant(3)),
            RegularizedPenalty(0.01 * r), RegularizedCoulomb(0.0, 1e-3 * r),
            ContactSettings{.penalty = 1.0, .moving_points = true}, d);
        term.refresh_elements(q, 0.0);
        TermOnly<FibreContact<Beam>> sys(q.size(), term);
        sys.residual(term, q, 0.0);
        Detected out{term.elements()};
        for (const auto& e : term.elements()) {
            out.force += e.weight * e.normal_force;
            out.length += e.weight;
        }
        return out;
    };
    const Detected narrow = detect(0.5);
    const Detected wide = detect(0.9);
    REQUIRE(narrow.elements.size() >= 8);
    CHECK(wide.elements.size() > narrow.elements.size());
    // Every point but the zone's two ends at the middle of a step of the lattice, on fibre l.
    for (const auto* d : {&narrow, &wide}) {
        const auto& els = d->elements;
        for (std::size_t i = 1; i + 1 < els.size(); ++i) {
            CHECK(els[i].motion == PointMotion::projection);
            const double j = els[i].s_l / els[i].step - 0.5;
            CHECK(std::abs(j - std::round(j)) < 1e-9);
        }
    }
    // The loaded points of the narrow zone are points of the wide one, at the same place on
    // both fibres, with the same weight and force: the total force is the same.
    int loaded = 0;
    for (const auto& e : narrow.elements) {
        if (e.normal_force <= 0) {
            continue;
        }
        ++loaded;
        const auto same =
            std::find_if(wide.elements.begin(), wide.elements.end(), [&](const auto& w) {
                return std::abs(w.s_l - e.s_l) < 1e-12;
            });
        REQUIRE(same != wide.elements.end());
        CHECK(same->s_m == doctest::Approx(e.s_m).epsilon(1e-12));
        CHECK(same->weight == doctest::Approx(e.weight).epsilon(1e-12));
        CHECK(same->normal_force == doctest::Approx(e.normal_force).epsilon(1e-12));
    }
    CHECK(loaded >= 3);
    CHECK(narrow.force > 0);
    CHECK(wide.force == doctest::Approx(narrow.force).epsilon(1e-12));
    // The weights measure the zone on fibre l: they sum to its extent there.
    const auto extent = [](const Detected& d) {
        return d.elements.back().s_l - d.elements.front().s_l;
    };
    CHECK(narrow.length == doctest::Approx(extent(narrow)).epsilon(1e-12));
    CHECK(wide.length == doctest::Approx(extent(wide)).epsilon(1e-12));
    MESSAGE(
        "line contact: ", narrow.elements.size(), " and ", wide.elements.size(), " points, ",
        loaded, " loaded, force ", narrow.force, " / ", wide.force);
}

TEST_CASE("Moving contact points: a fibre that crosses another twice within one proximity zone "
          "has a contact element at each closest approach, each carrying its overlap") {
    // Fibre l along x; fibre m a parabola y = sag - kappa x^2 in the plane z = 1.9 r, which
    // crosses l's line at x = -0.02 and x = 0.02 at 50 degrees, its apex 1.19 r beside l: the
    // centre lines come within 1.9 r twice and 2.24 r between, all within the detection's
    // reach, so one zone holds both crossings. Four quadratic elements with nodes uniform in x
    // hold the parabola exactly.
    constexpr double r = 0.01;
    const double xc = 0.02;
    const double sag = 0.5 * xc * std::tan(50 * std::numbers::pi / 180);
    const double kappa = sag / (xc * xc);
    std::vector<Vec3<double>> nodes;
    for (int k = 0; k <= 8; ++k) {
        const double x = -0.05 + 0.1 * k / 8;
        nodes.emplace_back(x, sag - kappa * x * x, 1.9 * r);
    }
    auto arc = beam::make_fibre_from_nodes<Beam>(
        std::span<const Vec3<double>>(nodes), r, mat, Vec3<double>::UnitZ());
    assembly::ElasticFibres<Beam> fibres({straight({-0.3, 0, 0}, {0.3, 0, 0}, 24, r), arc});
    FibreContact<Beam> term(
        fibres, geometry::PeriodicCell::open(Vec3<double>::Constant(3)),
        RegularizedPenalty(0.01 * r), RegularizedCoulomb(0.0, 1e-3 * r),
        ContactSettings{.penalty = 1.0, .moving_points = true}, anchored());
    const Vector q = fibres.reference();
    term.refresh_elements(q, 0.0);
    REQUIRE(term.zones().size() == 1);
    // The two crossings, and the patch elements beside them (ContactSettings::crossing_patch).
    auto crossings = [&term]() {
        std::vector<ContactElementState> out;
        for (const auto& e : term.elements()) {
            if (!e.patch) {
                out.push_back(e);
            }
        }
        return out;
    };
    REQUIRE(crossings().size() == 2);
    std::vector<double> at;
    for (const auto& e : crossings()) {
        CHECK(e.motion == PointMotion::crossing);
        CHECK(!e.pinned_l);
        CHECK(!e.pinned_m);
        // The closest approach of the centre lines: on l's line, where m crosses it, 1.9 r
        // below m's plane, the sections undeformed.
        CHECK(e.penetration == doctest::Approx(0.1 * r).epsilon(1e-6));
        // More than a contact step apart, each carries a whole step (share_crossing_steps).
        CHECK(e.weight == doctest::Approx(e.point_share * e.step).epsilon(1e-12));
        at.push_back(e.s_l);
    }
    std::sort(at.begin(), at.end());
    CHECK(at[0] == doctest::Approx(0.3 - xc).epsilon(1e-9));
    CHECK(at[1] == doctest::Approx(0.3 + xc).epsilon(1e-9));
    // A refresh at the same configuration returns the same two crossings, and only they are
    // loaded.
    const std::size_t all = term.elements().size();
    term.refresh_elements(q, 0.0);
    CHECK(crossings().size() == 2);
    CHECK(term.elements().size() == all);
    TermOnly<FibreContact<Beam>> sys(q.size(), term);
    sys.residual(term, q, 0.0);
    CHECK(term.active_elements() == 2);
    const double err = tangent_error(term, q, 0.0, 1e-6 * r);
    CHECK(err < 1e-6);
    MESSAGE("two crossings in one zone at s_l = ", at[0], ", ", at[1], "; tangent error ", err);
}

namespace {

struct PatchRun {
    bool completed = false;
    std::string message;
    Approach audit;
    double deepest = 0; ///< the contact elements' largest penetration / r
    int loaded_patch = 0;
};

/// Fibre l crossing fibre m (along x) at @p angle_deg, 2 r above it, 20 elements of 1.5 r each,
/// the centre lines held straight (every node's centre held) while l's is lowered by @p depth_r
/// radii in four increments: only the sections deform, and the outlines overlap over a patch
/// 2 sqrt(4 r^2 - d^2) / sin(angle) long on each fibre about the crossing (d = 2 r - depth the
/// distance of the centre lines), longer than an element at 60 degrees and 0.8 r.
PatchRun press_into_patch(bool patch, double depth_r, double angle_deg) {
    constexpr double r = 0.01;
    constexpr double len = 0.3;
    const double a = angle_deg * std::numbers::pi / 180;
    const Vec3<double> u(0.5 * len * std::cos(a), 0.5 * len * std::sin(a), 0);
    const Vec3<double> c(0.0013, 0.0007, 2 * r);
    assembly::ElasticFibres<Beam> fibres(
        {straight(c - u, c + u, 20, r), straight({-0.5 * len, 0, 0}, {0.5 * len, 0, 0}, 20, r)});
    const Vector ref = fibres.reference();
    assembly::DofMap dofs(fibres.dofs());
    for (int f = 0; f < 2; ++f) {
        for (int n = 0; n < fibres.fibre(f).nodes(); ++n) {
            bc::fix_components(dofs, fibres, ref, f, n, {bc::x, bc::y});
            const Index iz = fibres.dof(f, n, bc::z);
            const double zr = ref[iz];
            const double dz = f == 0 ? -depth_r * r : 0.0;
            dofs.fix_motion(iz, [zr, dz](double l) { return zr + dz * l; });
        }
    }
    using Term = CrossingContact;
    ContactSettings cs{.penalty = 1.0, .penetration_target = 0.1, .moving_points = true};
    cs.crossing_patch = patch;
    Term contact(
        fibres, geometry::PeriodicCell::open(Vec3<double>::Constant(10)),
        RegularizedPenalty(0.01 * r), RegularizedCoulomb(0.0, 1e-3 * r), cs, anchored());
    assembly::Model<assembly::ElasticFibres<Beam>, Term> model(
        std::move(dofs), ref, fibres, contact);
    Vector q = model.initial_guess();
    solver::Factorization<solver::Lu> lin;
    solver::SteppingOptions so;
    so.initial_step = 0.25;
    so.max_step = 0.25;
    so.lambda_end = 1.0;
    solver::NewtonOptions no;
    no.damping = 1e-3;
    PatchRun out;
    const auto rep = solver::solve_contact_incremental(
        model, q, 0.0, lin, so, no, solver::ContactLoopOptions{.tolerance = 1e-8},
        [&](const solver::IncrementRecord& rec, const Vector& qr) {
            Vector qf;
            model.expand(qr, rec.lambda, qf);
            const auto& t = model.template term<Term>();
            std::vector<Carrier> carriers;
            out.loaded_patch = 0;
            for (const auto& e : t.elements()) {
                if (e.normal_force > 0) {
                    carriers.push_back({e.fibre_l, e.fibre_m, e.s_l, e.s_m});
                    out.loaded_patch += e.patch ? 1 : 0;
                }
            }
            out.audit = closest_approach(fibres, qf, t.cell(rec.lambda), {}, 2 * r, 8, carriers);
            out.deepest = contact_load(t).second / r;
        });
    out.completed = rep.completed;
    out.message = rep.message;
    return out;
}

} // namespace

TEST_CASE("Moving contact points: a crossing pressed into a patch longer than an element is "
          "carried there by its patch elements, within the penetration target") {
    const PatchRun point = press_into_patch(false, 0.8, 60);
    const PatchRun patch = press_into_patch(true, 0.8, 60);
    INFO(point.message, " / ", patch.message);
    REQUIRE(point.completed);
    REQUIRE(patch.completed);
    // The point alone: the outlines overlap by more than twice the target (0.1 r) more than an
    // element from any loaded element.
    CHECK(point.audit.missed < 0.95);
    CHECK(point.loaded_patch == 0);
    // With the patch elements every overlap has a loaded element beside it, each element
    // within the target, and the deepest overlap anywhere is half as deep.
    CHECK(patch.loaded_patch >= 2);
    CHECK(patch.audit.missed >= 0.95);
    CHECK(patch.deepest <= 0.1 * (1 + 1e-6));
    CHECK(1 - patch.audit.ratio < 0.6 * (1 - point.audit.ratio));
    MESSAGE(
        "crossing pressed 0.8 r into a patch at 60 degrees: the point alone leaves an overlap of ",
        2 * (1 - point.audit.missed), " r uncarried (deepest overlap ", 2 * (1 - point.audit.ratio),
        " r); with ", patch.loaded_patch, " loaded patch elements none (deepest overlap ",
        2 * (1 - patch.audit.ratio), " r, elements within ", patch.deepest, " r)");
}

TEST_CASE("share_crossing_steps: two closest approaches of one zone share the contact step they "
          "have in common, continuously in their separation") {
    constexpr double step = 0.01;
    auto crossing = [&](int zone, double s_l, double s_m, double share) {
        ContactElementState c;
        c.zone = zone;
        c.motion = PointMotion::crossing;
        c.s_l = s_l;
        c.s_m = s_m;
        c.point_share = share;
        c.step = step;
        c.weight = share * step;
        return c;
    };
    ContactElementState line;
    line.zone = 0;
    line.motion = PointMotion::projection;
    line.weight = 0.3 * step;
    const double share = 0.8;
    double last_total = share * step; // two at one root carry the one step a merge leaves
    for (int k = 0; k <= 150; ++k) {
        // Separation d = |ds_l| + |ds_m| from 0 to 1.5 steps, a third of it along m.
        const double d = k * 0.01 * step;
        std::vector<ContactElementState> elements{
            line, crossing(0, 0.5 + 2 * d / 3, 0.2 - d / 3, share), crossing(0, 0.5, 0.2, share),
            crossing(1, 0.1, 0.9, 1.0)};
        share_crossing_steps(elements);
        const double expected = share * step * 0.5 * (1 + std::min(1.0, d / step));
        CHECK(elements[1].weight == doctest::Approx(expected).epsilon(1e-12));
        CHECK(elements[2].weight == doctest::Approx(expected).epsilon(1e-12));
        CHECK(elements[0].weight == 0.3 * step);            // a line element keeps its weight
        CHECK(elements[3].weight == doctest::Approx(step)); // a lone crossing: one step
        const double total = elements[1].weight + elements[2].weight;
        CHECK(std::abs(total - last_total) <= 0.01 * share * step * (1 + 1e-9)); // Lipschitz in d
        last_total = total;
    }
    CHECK(last_total == doctest::Approx(2 * share * step)); // a step apart or more: one each
    // Three in a zone, given out of order along l: half a step, then two steps apart.
    std::vector<ContactElementState> three{
        crossing(0, 0.5 + 2.5 * step, 0.2, 1.0), crossing(0, 0.5, 0.2, 1.0),
        crossing(0, 0.5 + 0.5 * step, 0.2, 1.0)};
    share_crossing_steps(three);
    CHECK(three[0].weight == doctest::Approx(step));
    CHECK(three[1].weight == doctest::Approx(0.75 * step));
    CHECK(three[2].weight == doctest::Approx(0.75 * step));
}

TEST_CASE(
    "share_crossing_steps: two zones of one pair of fibres whose crossings reach one root "
    "carry one contact step between them, as one zone would, and other pairs and other images "
    "do not share") {
    constexpr double step = 0.0125;
    auto crossing = [&](int zone, std::size_t l, std::size_t m, geometry::Shift shift, double s_l,
                        double s_m) {
        ContactElementState c;
        c.zone = zone;
        c.fibre_l = l;
        c.fibre_m = m;
        c.shift = shift;
        c.motion = PointMotion::crossing;
        c.s_l = s_l;
        c.s_m = s_m;
        c.point_share = 1.0;
        c.step = step;
        c.weight = step;
        return c;
    };
    const geometry::Shift none{0, 0, 0};
    // Zones 43 and 44 of fibres 5 and 31 at one root (the detection split one contact in two),
    // a crossing of another pair and one of the same pair through another image at the same
    // abscissae, and one zone of the pair farther than a step.
    std::vector<ContactElementState> elements{
        crossing(42, 5, 31, none, 0.2848, 0.2513), crossing(43, 5, 31, none, 0.2819, 2.0387),
        crossing(44, 5, 31, none, 0.2819, 2.0387), crossing(50, 5, 30, none, 0.2819, 2.0387),
        crossing(51, 5, 31, {1, 0, 0}, 0.2819, 2.0387)};
    share_crossing_steps(elements);
    CHECK(elements[1].weight == doctest::Approx(0.5 * step).epsilon(1e-12));
    CHECK(elements[2].weight == doctest::Approx(0.5 * step).epsilon(1e-12));
    CHECK(elements[1].weight + elements[2].weight == doctest::Approx(step).epsilon(1e-12));
    CHECK(elements[0].weight == step); // 1.79 apart along m
    CHECK(elements[3].weight == step); // another pair
    CHECK(elements[4].weight == step); // another image
    // Merged into one zone, the contact carries the same step: the weights do not jump.
    std::vector<ContactElementState> merged{crossing(43, 5, 31, none, 0.2819, 2.0387)};
    share_crossing_steps(merged);
    CHECK(merged[0].weight == doctest::Approx(elements[1].weight + elements[2].weight));
}

TEST_SUITE_END();

} // namespace TANGLE_TEST_UNIT
