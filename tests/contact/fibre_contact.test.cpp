#include "support/random.hpp"
#include "support/rope.hpp"
#include "support/term_only.hpp"

#include <tangle/assembly/model.hpp>
#include <tangle/bc/loads.hpp>
#include <tangle/bc/supports.hpp>
#include <tangle/beam/fibre.hpp>
#include <tangle/contact/fibre_contact.hpp>
#include <tangle/contact/plane_contact.hpp>
#include <tangle/solver/contact_loop.hpp>

#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <iostream>
#include <numbers>
#include <sstream>
#include <thread>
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
const geometry::PeriodicCell box = geometry::PeriodicCell::open(Vec3<double>::Constant(10));

beam::Fibre<Beam>
straight(const Vec3<double>& a, const Vec3<double>& b, int n_el, double radius = r) {
    return beam::make_straight_fibre<Beam>(a, b, n_el, radius, mat);
}

using test::tangent_error;
using test::TermOnly;

/// Two fibres of 20 elements (contact step 0.025) crossing at 25 degrees, centre lines d0 apart
/// at the closest approach, which sits 0.3 step off an element grid point.
assembly::ElasticFibres<Beam> crossing_at_25_degrees(double d0) {
    const double deg = 25 * std::numbers::pi / 180;
    const Vec3<double> dir(std::cos(deg), std::sin(deg), 0);
    const Vec3<double> c(0.3 * 0.025, 0, 0);
    return assembly::ElasticFibres<Beam>(
        {straight({-0.5, 0, 0.5 * d0}, {0.5, 0, 0.5 * d0}, 20),
         straight(
             c - 0.5 * dir - Vec3<double>(0, 0, 0.5 * d0),
             c + 0.5 * dir - Vec3<double>(0, 0, 0.5 * d0), 20)});
}

} // namespace

TEST_CASE("FibreContact: tangent equals finite differences of the residual (normal, stick, "
          "slide, periodic image)") {
    struct Case {
        const char* name;
        double drag; // tangential motion of fibre m since the commit
        bool periodic;
    };
    for (const Case& cs :
         {Case{"normal + stick", 2e-5, false}, Case{"slide", 3e-3, false},
          Case{"stick through a periodic face", 2e-5, true}}) {
        CAPTURE(cs.name);
        // Fibre l along x at z = 0; fibre m crossing at 60 degrees, overlapping by 0.3 r, seen
        // through the image (0, 0, -1) when periodic.
        const double lz = 1.0;
        const double zm = cs.periodic ? lz + 1.7 * r : 1.7 * r;
        const Vec3<double> t(std::cos(1.0), std::sin(1.0), 0);
        assembly::ElasticFibres<Beam> fibres(
            {straight({-0.3, 0, 0}, {0.3, 0, 0}, 4),
             straight(Vec3<double>(0, 0, zm) - 0.3 * t, Vec3<double>(0, 0, zm) + 0.3 * t, 4)});
        const geometry::PeriodicCell cell(
            Vec3<double>(2, 2, lz), {false, false, cs.periodic}, Vec3<double>(-1, -1, -0.5));
        FibreContact<Beam> term(
            fibres, cell, RegularizedPenalty(0.05 * r), RegularizedCoulomb(0.3, 1e-3),
            ContactSettings{.penalty = 1.0});
        Vector q = fibres.reference();
        term.refresh_elements(q, 0.0); // commits the reference: no slip yet
        // Deform: random perturbation of every DOF, and drag fibre m along l's axis.
        for (Index i = 0; i < q.size(); ++i) {
            q[i] += test::uniform(-1e-4, 1e-4) * r;
        }
        for (int n = 0; n < fibres.fibre(1).nodes(); ++n) {
            q[fibres.dof(1, n, 0)] += cs.drag;
        }
        term.refresh_elements(q, 0.0);
        REQUIRE(term.elements().size() >= 3);
        TermOnly<FibreContact<Beam>> sys(q.size(), term);
        sys.residual(term, q, 0.0);
        REQUIRE(term.active_elements() >= 1);
        const bool any_sliding =
            std::any_of(term.elements().begin(), term.elements().end(), [](const auto& c) {
                return c.sliding;
            });
        CHECK(any_sliding == (cs.drag > 1e-3));
        CHECK(tangent_error(term, q, 0.0, 1e-8 * r) < 1e-6);
    }
}

TEST_CASE("PlaneContact: tangent equals finite differences of the residual (stick, slide), "
          "particles fixed on their section or following the point facing the plane, initial "
          "penetration resisted or left free") {
    for (const bool follow : {false, true}) {
        for (const bool free_start : {false, true}) {
            for (double drag : {1e-5, 5e-3}) {
                CAPTURE(drag);
                CAPTURE(follow);
                CAPTURE(free_start);
                // A fibre lying on the plane, its sections twisted and tilted so that the facing
                // point is off the section axes; with free_start it starts 0.1 r into the plane.
                const double z0 = free_start ? 0.9 * r : 1.05 * r;
                beam::Fibre<Beam> f = straight({-0.3, 0.1, z0}, {0.3, -0.1, z0 + 0.05 * r}, 4);
                assembly::ElasticFibres<Beam> fibres({f});
                Vector q = fibres.reference();
                const Eigen::Matrix3d twist =
                    Eigen::AngleAxisd(0.4, Vec3<double>(0.3, 1, 0.2).normalized()).matrix();
                for (int n = 0; n < fibres.fibre(0).nodes(); ++n) {
                    for (const int g : {3, 6}) {
                        const Index i = fibres.dof(0, n, g);
                        q.segment<3>(i) = twist * q.segment<3>(i);
                    }
                }
                PlaneContactSettings where;
                where.follow_section = follow;
                where.initial_penetration_free = free_start;
                PlaneContact<Beam> term(
                    fibres, {RigidPlane{{0, 0, 0}, {0, 0, 1}, {0, 0, 0.01}}},
                    RegularizedPenalty(0.02 * r), RegularizedCoulomb(0.4, 1e-3),
                    ContactSettings{.penalty = 2.0}, where);
                term.refresh_elements(q, 0.0);
                for (Index i = 0; i < q.size(); ++i) {
                    q[i] += test::uniform(-1e-4, 1e-4) * r;
                }
                for (int n = 0; n < fibres.fibre(0).nodes(); ++n) {
                    q[fibres.dof(0, n, 1)] += drag;
                }
                // The plane moves up by 0.5 * 0.01 = 0.25 r: every point presses.
                term.refresh_elements(q, 0.5);
                REQUIRE(term.elements().size() >= 8);
                TermOnly<PlaneContact<Beam>> sys(q.size(), term);
                sys.residual(term, q, 0.5);
                REQUIRE(term.active_elements() >= 8);
                const bool any_sliding =
                    std::any_of(term.elements().begin(), term.elements().end(), [](const auto& c) {
                        return c.sliding;
                    });
                CHECK(any_sliding == (drag > 1e-3));
                if (free_start) {
                    CHECK(std::any_of(
                        term.elements().begin(), term.elements().end(),
                        [](const auto& c) { return c.offset > 0; }));
                }
                const double error = tangent_error(term, q, 0.5, 1e-8 * r);
                MESSAGE("relative tangent error ", error);
                CHECK(error < 1e-6);
            }
        }
    }
}

TEST_CASE("PlaneContact: a fibre nearly normal to the plane (its facing point softened towards "
          "the centre): tangent equal to finite differences, gap within 0.14 soft r of the "
          "outline's") {
    // 4 and 5.7 degrees from the normal: |G^T n| about 0.07 and 0.1 against the softening 0.1.
    for (const double tilt : {0.07, 0.0995}) {
        CAPTURE(tilt);
        const Vec3<double> axis(tilt, 0, std::sqrt(1 - tilt * tilt));
        const Vec3<double> start(0, 0, 0.2 * r);
        assembly::ElasticFibres<Beam> fibres({straight(start, start + 0.2 * axis, 8)});
        const ContactSettings cs{.penalty = 2.0};
        PlaneContact<Beam> term(
            fibres, {RigidPlane{{0, 0, 0}, {0, 0, 1}, {0, 0, 0.01}}}, RegularizedPenalty(0.02 * r),
            RegularizedCoulomb(0.4, 1e-3), cs);
        Vector q = fibres.reference();
        term.refresh_elements(q, 0.0);
        for (Index i = 0; i < q.size(); ++i) {
            q[i] += test::uniform(-1e-4, 1e-4) * r;
        }
        term.refresh_elements(q, 1.0); // the plane at 0.5 r
        REQUIRE(!term.elements().empty());
        TermOnly<PlaneContact<Beam>> sys(q.size(), term);
        sys.residual(term, q, 1.0);
        REQUIRE(term.active_elements() >= 1);
        for (const auto& c : term.elements()) {
            // The outline's lowest point is r |u| below the centre (|u| = the tilt here), the
            // particle xi is |u| |xi| below it: higher by |u| (r - |xi|), within 0.14 soft r.
            const double excess = tilt * (r - c.xi.norm());
            CHECK(excess > 0); // softened
            CHECK(excess <= 0.14 * cs.support_softening * r);
        }
        const double error = tangent_error(term, q, 1.0, 1e-8 * r);
        MESSAGE("tilt ", tilt, ": relative tangent error ", error);
        CHECK(error < 1e-6);
    }
}

TEST_CASE("PlaneContact: a fibre's end section is a contact point of the planes it is not held "
          "on (an end that slides along a wall into another), with its tangent, and an end "
          "held on a face is none of that face") {
    // A fibre normal to the plane z = 0, its flat end 0.2 r above it; the plane rises to 0.4 r.
    // The end face lies 0.2 r under the plane then, while the section at the first midpoint (an
    // eighth of an element of 1.5 r up, tilted by 0.03) is 0.03 r under it.
    const Vec3<double> axis(0.03, 0, std::sqrt(1 - 0.03 * 0.03));
    const Vec3<double> start(0, 0, 0.2 * r);
    assembly::ElasticFibres<Beam> fibres({straight(start, start + 0.24 * axis, 8)});
    const ContactSettings cs{.penalty = 2.0};
    PlaneContactSettings where;
    where.initial_penetration_free = true;
    PlaneContact<Beam> term(
        fibres, {RigidPlane{{0, 0, 0}, {0, 0, 1}, {0, 0, 0.4 * r}}}, RegularizedPenalty(0.02 * r),
        RegularizedCoulomb(0.4, 1e-3), cs, where);
    Vector q = fibres.reference();
    term.refresh_elements(q, 0.0);
    term.commit(q, 0.0);
    term.refresh_elements(q, 1.0);
    const auto end =
        std::find_if(term.elements().begin(), term.elements().end(), [](const auto& c) {
            return c.element == 0 && c.zeta == -1.0;
        });
    REQUIRE(end != term.elements().end());
    CHECK(end->weight == doctest::Approx(fibres.fibre(0).element(0).length() / 8).epsilon(1e-12));
    // The end face is parallel to the plane within 1.7 degrees: every point of it 0.2 r under.
    CHECK(end->penetration == doctest::Approx(0.2 * r).epsilon(0.03));
    for (const auto& c : term.elements()) {
        if (&c != &*end) {
            CHECK(c.penetration < 0.2 * end->penetration);
        }
    }
    for (Index i = 0; i < q.size(); ++i) {
        q[i] += test::uniform(-1e-4, 1e-4) * r;
    }
    term.refresh_elements(q, 1.0);
    const double error = tangent_error(term, q, 1.0, 1e-8 * r);
    MESSAGE("end section on a plane: relative tangent error ", error);
    CHECK(error < 1e-6);

    // The same fibre with its end on the plane (held there): no end point on that plane.
    assembly::ElasticFibres<Beam> held({straight(Vec3<double>::Zero(), 0.24 * axis, 8)});
    PlaneContact<Beam> on_face(
        held, {RigidPlane{{0, 0, 0}, {0, 0, 1}, {0, 0, 0.4 * r}}}, RegularizedPenalty(0.02 * r),
        RegularizedCoulomb(0.4, 1e-3), cs, where);
    on_face.refresh_elements(held.reference(), 1.0);
    REQUIRE(!on_face.elements().empty());
    for (const auto& c : on_face.elements()) {
        CHECK(c.zeta != -1.0);
    }
}

TEST_CASE("PlaneContact: a section that rolls keeps its particle facing the plane, so a "
          "refresh of the contact elements moves no force") {
    for (const bool follow : {true, false}) {
        CAPTURE(follow);
        assembly::ElasticFibres<Beam> fibres({straight({0, 0, 0.9 * r}, {0.3, 0, 0.9 * r}, 4)});
        PlaneContactSettings where;
        where.follow_section = follow;
        const ContactSettings cs{.penalty = 2.0};
        PlaneContact<Beam> term(
            fibres, {RigidPlane{{0, 0, 0}, {0, 0, 1}, {0, 0, 0}}}, RegularizedPenalty(0.02 * r),
            RegularizedCoulomb(0.4, 1e-3), cs, where);
        Vector q = fibres.reference();
        term.refresh_elements(q, 0.0);
        // Roll every section by 0.3 rad about the fibre's axis (x), its centre moved by r theta.
        const double theta = 0.3;
        const Eigen::Matrix3d rot = Eigen::AngleAxisd(theta, Vec3<double>::UnitX()).matrix();
        for (int n = 0; n < fibres.fibre(0).nodes(); ++n) {
            q[fibres.dof(0, n, 1)] -= r * theta;
            for (const int g : {3, 6}) {
                const Index i = fibres.dof(0, n, g);
                q.segment<3>(i) = rot * q.segment<3>(i);
            }
        }
        TermOnly<PlaneContact<Beam>> sys(q.size(), term);
        const Vector before = sys.residual(term, q, 0.0);
        const double pen_before = term.penetration_ratio();
        term.refresh_elements(q, 0.0);
        const Vector after = sys.residual(term, q, 0.0);
        const double jump = (after - before).norm() / after.norm();
        MESSAGE(
            "residual change at the refresh: ", jump, ", largest penetration ", pen_before,
            " then ", term.penetration_ratio(), " x its target");
        if (follow) {
            CHECK(jump <= 1e-12);
            // The particle is the lowest point: the penetration is the centre's, 0.1 r.
            CHECK(
                term.penetration_ratio() * cs.penetration_target * r
                == doctest::Approx(0.1 * r).epsilon(1e-6));
        } else {
            CHECK(jump > 0.1); // the particle had turned off the bottom with its section
        }
    }
}

namespace {

using FrictionlessContact = FibreContact<Beam, RegularizedPenalty, Frictionless>;
using CoulombContact = FibreContact<Beam, RegularizedPenalty, RegularizedCoulomb>;

/// Sum of the z components of the full residual over the listed nodes' centres.
double sum_component(
    const Vector& r_full,
    const assembly::ElasticFibres<Beam>& fibres,
    std::size_t f,
    const std::vector<int>& nodes,
    int c) {
    double s = 0;
    for (const int n : nodes) {
        s += r_full[fibres.dof(f, n, c)];
    }
    return s;
}

} // namespace

TEST_CASE("Crossing beams pressed together at mid-span: contact force = applied force, "
          "adaptive penalty meets the target, symmetric response") {
    // Two clamped-clamped beams of length 1 crossing at 90 degrees; the upper one's clamped ends
    // are lowered by delta (displacement control), so its supports apply the load.
    const double length = 1.0;
    const int n_el = 8;
    const double gap0 = 0.02 * r;
    const double z0 = 2 * r + gap0;
    const double delta = gap0 + 1.5 * r;
    assembly::ElasticFibres<Beam> fibres(
        {straight({-0.5 * length, 0, 0}, {0.5 * length, 0, 0}, n_el),
         straight({0, -0.5 * length, z0}, {0, 0.5 * length, z0}, n_el)});
    const Vector ref = fibres.reference();
    assembly::DofMap dofs(fibres.dofs());
    const int last = fibres.fibre(0).nodes() - 1;
    for (const int n : {0, last}) {
        bc::clamp(dofs, fibres, ref, 0, n);
        bc::clamp(dofs, fibres, ref, 1, n);
        const Index iz = fibres.dof(1, n, bc::z);
        dofs.set_fixed_value(iz, ref[iz], -delta);
    }
    ContactSettings cs;
    cs.penalty = 0.002; // deliberately soft: the adaptation must raise it
    cs.penetration_target = 0.05;
    FrictionlessContact contact(fibres, box, RegularizedPenalty(0.01 * r), Frictionless{}, cs);
    assembly::Model<assembly::ElasticFibres<Beam>, FrictionlessContact> model(
        std::move(dofs), ref, fibres, contact);
    Vector q = model.initial_guess();
    solver::Factorization<solver::Ldlt> lin;
    solver::SteppingOptions so;
    so.initial_step = 0.25;
    solver::NewtonOptions no;
    const auto rep = solver::solve_contact_incremental(
        model, q, 0.0, lin, so, no, solver::ContactLoopOptions{}, [](const auto&, const auto&) {});
    INFO(rep.message);
    REQUIRE(rep.completed);
    const auto& term = model.term<FrictionlessContact>();
    REQUIRE(term.active_elements() >= 1);
    // Contact force: sum over the elements of the force on l (the lower beam), along -z.
    Vec3<double> fc = Vec3<double>::Zero();
    for (const auto& c : term.elements()) {
        fc += c.force_on_l();
    }
    const double force = -fc.z();
    CHECK(force > 0);
    CHECK(std::abs(fc.x()) < 1e-9 * force);
    CHECK(std::abs(fc.y()) < 1e-9 * force);
    // The supports of the upper beam apply it (residual at its prescribed DOFs), and those of the
    // lower beam take it.
    const Vector& rf = model.full_residual(q, 1.0);
    const double applied = sum_component(rf, fibres, 1, {0, last}, bc::z);
    const double taken = sum_component(rf, fibres, 0, {0, last}, bc::z);
    CHECK(applied == doctest::Approx(-force).epsilon(1e-8));
    CHECK(taken == doctest::Approx(force).epsilon(1e-8));
    // Adaptive penalty: the target is met and the soft initial kc had to be raised.
    CHECK(term.penetration_ratio() <= 1.0);
    CHECK(term.penetration_ratio() > 0.3);
    CHECK(term.zones().front().kc > cs.penalty);
    // Beam theory: the lower beam's mid-span deflection under a central load F is
    // F L^3 / (192 EI) (clamped-clamped), the load spread over a zone of a few radii.
    const Vector qf = [&] {
        Vector x;
        model.expand(q, 1.0, x);
        return x;
    }();
    const double ei = 1.0 * std::numbers::pi * std::pow(r, 4) / 4;
    const double w_mid =
        -(qf[fibres.dof(0, last / 2, bc::z)] - ref[fibres.dof(0, last / 2, bc::z)]);
    CHECK(w_mid == doctest::Approx(force * std::pow(length, 3) / (192 * ei)).epsilon(0.03));
    // Symmetry: the lower beam's deflection is even in x, the upper one's even in y.
    for (int n = 1; n < last / 2; ++n) {
        CHECK(
            std::abs(qf[fibres.dof(0, n, bc::z)] - qf[fibres.dof(0, last - n, bc::z)])
            < 1e-6 * w_mid);
        CHECK(
            std::abs(qf[fibres.dof(1, n, bc::z)] - qf[fibres.dof(1, last - n, bc::z)])
            < 1e-6 * w_mid);
    }
    MESSAGE(
        "crossing beams: F = ", force, ", penetration / target = ", term.penetration_ratio(),
        ", kc = ", term.zones().front().kc, ", increments ", rep.increments.size(),
        ", Newton iterations ", rep.total_iterations);
}

TEST_CASE("FibreContact: the raises of the zones' penalties in an increment are counted at its "
          "commit as what the new penalties store beyond the old ones, a revert drops them and a "
          "checkpoint carries them") {
    // Fibres crossing at 25 degrees, their centre lines 1.5 r apart (a penetration of 0.5 r,
    // ten times the target): each adaptation raises the soft penalty.
    const auto fibres = crossing_at_25_degrees(1.5 * r);
    ContactSettings cs;
    cs.penalty = 0.002;
    cs.penetration_target = 0.05;
    FrictionlessContact term(fibres, box, RegularizedPenalty(0.01 * r), Frictionless{}, cs);
    const Vector q = fibres.reference();
    auto same = [](double x) { return doctest::Approx(x).epsilon(1e-9).scale(0); };
    term.refresh_elements(q, 0.0);
    REQUIRE(!term.elements().empty());
    const double e0 = term.energy(q, 0.0);
    REQUIRE(e0 > 0);
    // Raised twice, then reverted: nothing counted, the penalties back.
    REQUIRE(term.adapt_penalty(q, 0.0) >= 1);
    REQUIRE(term.adapt_penalty(q, 0.0) >= 1);
    CHECK(term.energy(q, 0.0) > 2 * e0);
    term.revert();
    term.refresh_elements(q, 0.0);
    CHECK(term.energy(q, 0.0) == same(e0));
    term.commit(q, 0.0);
    CHECK(term.penalty_work() == 0);
    // Raised at q, committed at q2 (the fibres 0.2 r apart: less penetration, as after the
    // solve that follows a raise): counted at q2.
    REQUIRE(term.adapt_penalty(q, 0.0) >= 1);
    Vector q2 = q;
    for (int n = 0; n < fibres.fibre(1).nodes(); ++n) {
        q2[fibres.dof(1, n, 2)] -= 0.2 * r;
    }
    const double raised_at_q2 = term.energy(q2, 0.0);
    const double kc_raised = term.zones().front().kc;
    REQUIRE(kc_raised > cs.penalty);
    term.commit(q2, 0.0);
    // energy() is linear in kc: the raise stores (kc' - kc) / kc' of the potential at q2.
    CHECK(term.penalty_work() == same(raised_at_q2 * (kc_raised - cs.penalty) / kc_raised));
    // A commit with no raise adds nothing; a checkpoint carries the sum.
    const double work = term.penalty_work();
    term.refresh_elements(q2, 0.0);
    term.commit(q2, 0.0);
    CHECK(term.penalty_work() == work);
    std::stringstream state;
    term.save_state(state);
    FrictionlessContact restored(fibres, box, RegularizedPenalty(0.01 * r), Frictionless{}, cs);
    restored.load_state(state);
    CHECK(restored.penalty_work() == work);
}

namespace {

// A narrow phase composed into FibreContact by a user: Durville's detector, recording the
// zones and elements each detection finds.
class RecordingDetector : public ContactDetector<search::CellSweep> {
  public:
    using ContactDetector::ContactDetector;
    template<class Element>
    Detection detect(
        const assembly::ElasticFibres<Element>& fibres,
        const Vector& q,
        const geometry::PeriodicCell& cell) {
        Detection d = ContactDetector::detect(fibres, q, cell);
        found.emplace_back(d.zones.size(), d.elements.size());
        return d;
    }
    std::vector<std::pair<std::size_t, std::size_t>> found; ///< zones, elements per detection
};

static_assert(Detector<RecordingDetector, Beam>);
static_assert(!Detector<search::CellSweep, Beam>);

} // namespace

TEST_CASE("FibreContact with a user's detector: composed at compile time, the same forces, every "
          "detection seen") {
    // The crossing beams of the test above, to half the lowering.
    const int n_el = 8;
    const double z0 = 2.02 * r;
    const double delta = 0.52 * r;
    assembly::ElasticFibres<Beam> fibres(
        {straight({-0.5, 0, 0}, {0.5, 0, 0}, n_el), straight({0, -0.5, z0}, {0, 0.5, z0}, n_el)});
    const Vector ref = fibres.reference();
    assembly::DofMap dofs(fibres.dofs());
    const int last = fibres.fibre(0).nodes() - 1;
    for (const int n : {0, last}) {
        bc::clamp(dofs, fibres, ref, 0, n);
        bc::clamp(dofs, fibres, ref, 1, n);
        const Index iz = fibres.dof(1, n, bc::z);
        dofs.set_fixed_value(iz, ref[iz], -delta);
    }
    ContactSettings cs;
    cs.penalty = 0.002;
    cs.penetration_target = 0.05;
    auto solve = [&](auto contact) {
        using Term = decltype(contact);
        assembly::Model<assembly::ElasticFibres<Beam>, Term> model(dofs, ref, fibres, contact);
        Vector q = model.initial_guess();
        solver::Factorization<solver::Ldlt> lin;
        solver::SteppingOptions so;
        so.initial_step = 0.25;
        const auto rep = solver::solve_contact_incremental(
            model, q, 0.0, lin, so, solver::NewtonOptions{}, solver::ContactLoopOptions{},
            [](const auto&, const auto&) {});
        REQUIRE(rep.completed);
        const auto& term = model.template term<Term>();
        Vec3<double> fc = Vec3<double>::Zero();
        for (const auto& c : term.elements()) {
            fc += c.force_on_l();
        }
        return std::pair{fc, term};
    };
    using Recorded =
        FibreContact<Beam, RegularizedPenalty, Frictionless, search::CellSweep, RecordingDetector>;
    const auto [f_default, plain] =
        solve(FrictionlessContact(fibres, box, RegularizedPenalty(0.01 * r), Frictionless{}, cs));
    const auto [f_recorded, recorded] =
        solve(Recorded(fibres, box, RegularizedPenalty(0.01 * r), Frictionless{}, cs));
    CHECK(-f_default.z() > 0);
    CHECK(f_recorded == f_default);
    const auto& found = recorded.detector().found;
    CHECK(found.size() == static_cast<std::size_t>(recorded.timings().element_refreshes));
    CHECK(found.size() == static_cast<std::size_t>(plain.timings().element_refreshes));
    REQUIRE(!found.empty());
    CHECK(found.back().first == recorded.zones().size());
    CHECK(found.back().second >= 1);
}

namespace {

/// A rigid lower fibre along x (every DOF fixed) and a short upper fibre along y pressed on it by
/// a dead load N, then dragged along x by a prescribed path u(lambda) of all its centres (its
/// sections held, so it translates). Returns (u, friction force along x) per increment.
struct DragRun {
    std::vector<double> u, force, normal;
    double penetration_ratio = 0;
    bool completed = false;
    std::string message;
};

template<class Path>
DragRun drag_on_rigid_fibre(
    double mu,
    double slip,
    double n_load,
    Path path,
    double lambda_end,
    double step,
    double history_reach = 4.0,
    double loop_tolerance = 1e-6,
    double keep_reach = 0.25) {
    const double p0 = 0.02 * r;
    assembly::ElasticFibres<Beam> fibres(
        {straight({-0.3, 0, 0}, {0.5, 0, 0}, 16),
         straight({0, -0.1, 2 * r - p0}, {0, 0.1, 2 * r - p0}, 4)});
    const Vector ref = fibres.reference();
    assembly::DofMap dofs(fibres.dofs());
    for (int n = 0; n < fibres.fibre(0).nodes(); ++n) {
        bc::clamp(dofs, fibres, ref, 0, n);
    }
    const int nb = fibres.fibre(1).nodes();
    bc::NodalLoads load([](double l) { return std::min(l, 1.0); });
    for (int n = 0; n < nb; ++n) {
        bc::fix_components(dofs, fibres, ref, 1, n, {bc::y, 3, 4, 5, 6, 7, 8});
        const Index ix = fibres.dof(1, n, bc::x);
        const double x0 = ref[ix];
        dofs.fix_motion(ix, [x0, path](double l) { return x0 + path(l); });
        // Consistent nodal loads of a uniform line load on quadratic elements: 1/6, 4/6, 1/6.
        const double share = (n % 2 == 1) ? 4.0 / 6 : ((n == 0 || n == nb - 1) ? 1.0 / 6 : 2.0 / 6);
        load.add(fibres.dof(1, n, bc::z), -n_load * share / 4);
    }
    ContactSettings cs;
    cs.penalty = 1.0;
    cs.history_reach = history_reach;
    cs.keep_reach = keep_reach;
    CoulombContact contact(
        fibres, box, RegularizedPenalty(0.01 * r), RegularizedCoulomb(mu, slip), cs);
    assembly::Model<assembly::ElasticFibres<Beam>, bc::NodalLoads, CoulombContact> model(
        std::move(dofs), ref, fibres, load, contact);
    Vector q = model.initial_guess();
    solver::Factorization<solver::Lu> lin;
    solver::SteppingOptions so;
    so.initial_step = step;
    so.max_step = step;
    so.lambda_end = lambda_end;
    // The first increment relaxes the initial overlap: extrapolating it would lift the upper
    // fibre off, and a fibre held by contact alone has no stiffness then.
    so.extrapolate = false;
    DragRun out;
    const auto rep = solver::solve_contact_incremental(
        model, q, 0.0, lin, so, solver::NewtonOptions{},
        solver::ContactLoopOptions{.tolerance = loop_tolerance},
        [&](const solver::IncrementRecord& rec, const Vector& qr) {
            const Vector& rf = model.full_residual(qr, rec.lambda);
            double fx = 0;
            for (int n = 0; n < nb; ++n) {
                fx += rf[fibres.dof(1, n, bc::x)];
            }
            const auto& t = model.template term<CoulombContact>();
            double rn = 0;
            for (const auto& c : t.elements()) {
                rn += c.weight * c.normal_force;
            }
            out.u.push_back(path(rec.lambda));
            out.force.push_back(fx);
            out.normal.push_back(rn);
            out.penetration_ratio = std::max(out.penetration_ratio, t.penetration_ratio());
        });
    out.completed = rep.completed;
    out.message = rep.message;
    return out;
}

} // namespace

TEST_CASE("Stick-slip: linear in the reversible range, plateau mu N while sliding, loop width "
          "2 mu N on reversal") {
    const double mu = 0.3;
    const double slip = 0.01 * r;
    const double n_load = 2e-6;
    const double u_max = 5 * slip;
    // lambda in [0, 1]: press; [1, 2]: drag to +u_max; [2, 4]: back to -u_max; [4, 5]: to 0.
    auto path = [u_max](double l) {
        if (l <= 1) {
            return 0.0;
        }
        if (l <= 2) {
            return u_max * (l - 1);
        }
        if (l <= 4) {
            return u_max * (1 - (l - 2));
        }
        return u_max * (-1 + (l - 4));
    };
    const DragRun run = drag_on_rigid_fibre(mu, slip, n_load, path, 5.0, 0.05);
    INFO(run.message);
    REQUIRE(run.completed);
    // The exact response of the regularised law along the same increments: the elastic slip is
    // clamped to [-slip, slip], T = mu N e / slip (one contact point, translation).
    double e = 0;
    double u_prev = 0;
    double worst = 0;
    double t_at_zero_down = 0;
    double t_at_zero_up = 0;
    for (std::size_t i = 0; i < run.u.size(); ++i) {
        e = std::clamp(e + run.u[i] - u_prev, -slip, slip);
        u_prev = run.u[i];
        CHECK(
            run.normal[i] == doctest::Approx(n_load * std::min(1.0, 0.05 * (i + 1))).epsilon(1e-6));
        const double expected = mu * run.normal[i] * e / slip;
        worst = std::max(worst, std::abs(run.force[i] - expected) / (mu * n_load));
        const double lambda = 0.05 * (i + 1);
        if (std::abs(lambda - 3.0) < 1e-9) {
            t_at_zero_down = run.force[i];
        }
        if (std::abs(lambda - 5.0) < 1e-9) {
            t_at_zero_up = run.force[i];
        }
    }
    CHECK(worst < 1e-6);
    // Plateau and loop width.
    // (The force the driver applies: -mu N while pulling towards -x, +mu N towards +x.)
    CHECK(t_at_zero_down == doctest::Approx(-mu * n_load).epsilon(1e-6));
    CHECK(t_at_zero_up == doctest::Approx(mu * n_load).epsilon(1e-6));
    CHECK(t_at_zero_up - t_at_zero_down == doctest::Approx(2 * mu * n_load).epsilon(1e-6));
    CHECK(run.penetration_ratio <= 1.0);
    MESSAGE(
        "stick-slip: largest |T - T_exact| / (mu N) = ", worst, " over ", run.u.size(),
        " increments; loop width / (2 mu N) = ",
        (t_at_zero_up - t_at_zero_down) / (2 * mu * n_load));
}

TEST_CASE("Friction history follows the material: a contact point travelling along the fibre "
          "keeps sliding at mu N across rebuilt contact elements") {
    // Drag over 4 contact steps of the lower fibre: the contact point moves along its material.
    // An element keeps its particles and history while the detection moves it by less than
    // keep_reach steps; rebuilt, it recovers its elastic slip from the records of the previous
    // increment. Without that recovery the force would drop back into the reversible range at
    // each rebuild.
    const double mu = 0.2;
    const double slip = 0.1 * r;
    const double n_load = 2e-6;
    const double travel = 0.1; // four contact steps of the lower fibre (elements of 0.05)
    const double step = 0.01;  // 0.001 of travel per increment, 0.6 of the reversible slip
    auto path = [travel](double l) { return l <= 1 ? 0.0 : travel * (l - 1); };
    auto worst_of = [&](const DragRun& run) {
        double worst = 0;
        for (std::size_t i = 0; i < run.u.size(); ++i) {
            if (run.u[i] > 2 * slip) {
                worst = std::max(worst, std::abs(run.force[i] / (mu * n_load) - 1));
            }
        }
        return worst;
    };
    // keep_reach 0.02 (a twentieth of the travel per increment): every element is rebuilt at
    // each increment and recovers its slip from the records; the default keep_reach: elements
    // kept for about six increments, then rebuilt.
    for (const double keep : {0.02, 0.25}) {
        CAPTURE(keep);
        const DragRun run = drag_on_rigid_fibre(mu, slip, n_load, path, 2.0, step, 4.0, 1e-6, keep);
        INFO(run.message);
        REQUIRE(run.completed);
        CHECK(run.u.back() == doctest::Approx(travel));
        // Within the contact loop's tolerance (set to 1e-6 of the contact forces here).
        const double worst = worst_of(run);
        CHECK(worst < 1e-5);
        MESSAGE(
            "travelling contact, keep_reach ", keep,
            ": largest |T / (mu N) - 1| while sliding = ", worst);
    }
    // Control: with the history looked up at the exact abscissae only, every rebuilt element
    // starts from zero slip and the force falls to one increment's slip over the reversible
    // slip (the stepper shortened the steps after the contact opened: a change of the whole
    // contact force, SteppingOptions::max_contact_change).
    const DragRun forgetful =
        drag_on_rigid_fibre(mu, slip, n_load, path, 2.0, step, 1e-9, 1e-6, 0.02);
    REQUIRE(forgetful.completed);
    const auto n = forgetful.u.size();
    const double last_slip = forgetful.u[n - 1] - forgetful.u[n - 2];
    CHECK(last_slip < slip);
    CHECK(
        std::abs(forgetful.force.back()) / (mu * n_load)
        == doctest::Approx(last_slip / slip).epsilon(1e-3));
}

TEST_CASE("Parallel beams pushed together: line contact over the overlap, uniform pressure") {
    // A rigid lower fibre and a shorter upper fibre lying on it under a uniform line load q:
    // the contact elements cover the overlap and each carries R_N = q.
    const double q_load = 1e-5;
    const double l_up = 0.4;
    assembly::ElasticFibres<Beam> fibres(
        {straight({-0.3, 0, 0}, {0.3, 0, 0}, 12), straight({-0.2, 0, 2 * r}, {0.2, 0, 2 * r}, 8)});
    const Vector ref = fibres.reference();
    assembly::DofMap dofs(fibres.dofs());
    for (int n = 0; n < fibres.fibre(0).nodes(); ++n) {
        bc::clamp(dofs, fibres, ref, 0, n);
    }
    const int nb = fibres.fibre(1).nodes();
    bc::NodalLoads load;
    const double le = l_up / 8;
    for (int n = 0; n < nb; ++n) {
        bc::fix_components(dofs, fibres, ref, 1, n, {bc::y, 3, 4, 5, 6, 7, 8});
        const double share = (n % 2 == 1) ? 4.0 / 6 : ((n == 0 || n == nb - 1) ? 1.0 / 6 : 2.0 / 6);
        load.add(fibres.dof(1, n, bc::z), -q_load * le * share);
    }
    bc::fix_components(dofs, fibres, ref, 1, nb / 2, {bc::x});
    ContactSettings cs;
    cs.penalty = 0.1;
    // Start slightly overlapping (a load-controlled fibre held by contact alone needs contact
    // stiffness from the start).
    Vector start = ref;
    for (int n = 0; n < nb; ++n) {
        start[fibres.dof(1, n, bc::z)] -= 0.01 * r;
    }
    FrictionlessContact contact(fibres, box, RegularizedPenalty(0.005 * r), Frictionless{}, cs);
    assembly::Model<assembly::ElasticFibres<Beam>, bc::NodalLoads, FrictionlessContact> model(
        std::move(dofs), start, fibres, load, contact);
    Vector q = model.initial_guess();
    solver::Factorization<solver::Ldlt> lin;
    solver::SteppingOptions so;
    so.initial_step = 0.25;
    so.extrapolate = false;
    const auto rep = solver::solve_contact_incremental(
        model, q, 0.0, lin, so, solver::NewtonOptions{}, solver::ContactLoopOptions{},
        [](const auto&, const auto&) {});
    INFO(rep.message);
    REQUIRE(rep.completed);
    const auto& term = model.term<FrictionlessContact>();
    REQUIRE(term.zones().size() == 1);
    const auto& z = term.zones().front();
    // The zone is the overlap: [0.1, 0.5] on the lower fibre, the whole upper fibre.
    CHECK(z.a_l == doctest::Approx(0.1).epsilon(1e-6));
    CHECK(z.b_l == doctest::Approx(0.5).epsilon(1e-6));
    CHECK(z.a_m == doctest::Approx(0.0).epsilon(1e-6));
    CHECK(z.b_m == doctest::Approx(l_up).epsilon(1e-6));
    double total = 0;
    double worst = 0;
    for (const auto& c : term.elements()) {
        total += c.weight * c.normal_force;
        worst = std::max(worst, std::abs(c.normal_force / q_load - 1));
    }
    CHECK(total == doctest::Approx(q_load * l_up).epsilon(1e-6));
    CHECK(worst < 0.01);
    CHECK(term.penetration_ratio() <= 1.0);
    MESSAGE(
        "parallel beams: ", term.elements().size(),
        " contact elements, largest |R_N / q - 1| = ", worst);
}

namespace {

struct CapstanRun {
    solver::SteppingReport report;
    double ratio = 0; ///< T_out / T_in at the end
    double penetration_ratio = 0;
    int most_iterations = 0; ///< Newton iterations of the hardest increment
    int crossings = 0;       ///< contact elements placed as crossings, summed over increments
};

/// A flexible fibre wrapped over a rigid cylinder by theta = pi, one end loaded by T_in, the
/// other pulled until the whole strand slides.
CapstanRun
capstan(const solver::ContactLoopOptions& loop, double min_step = 1e-6, bool moving = false) {
    // The cylinder is a thick fibre (radius 0.1, every DOF fixed) along z; the strand (radius
    // 0.005) lies on it over half a turn, x >= 0, both ends pointing towards -x. End A (start)
    // carries a dead load T_in along -x; end B is clamped, then pulled along -x.
    const double big = 0.1;
    const double small = 0.0025;
    const double rc = big + small;
    const double mu = 0.2;
    // Strain 1e-2: the strand's bending stiffness is then 1.5 % of T_in rc^2 (EI / (T rc^2)),
    // so that the flexible strand of the capstan equation is a fair model. At 3e-3 (5 %) the
    // ratio depends on how the contact samples the bending boundary layers at the ends: the
    // moving points' lattice of half steps found 1.983, 5.8 % above exp(mu pi). The strand's
    // elastic stretch, 1e-2 of its length, stays below the pull, so that it all slides.
    const double t_in = 1e-2 * std::numbers::pi * small * small;
    const int n_el = 24;
    std::vector<Vec3<double>> nodes;
    for (int k = 0; k <= 2 * n_el; ++k) {
        const double phi = -0.5 * std::numbers::pi + std::numbers::pi * k / (2 * n_el);
        nodes.emplace_back(rc * std::cos(phi), rc * std::sin(phi), 0.0);
    }
    auto strand = beam::make_fibre_from_nodes<Beam>(
        std::span<const Vec3<double>>(nodes), small, mat, Vec3<double>::UnitZ());
    assembly::ElasticFibres<Beam> fibres(
        {beam::make_straight_fibre<Beam>({0, 0, -0.2}, {0, 0, 0.2}, 4, big, mat), strand});
    const Vector ref = fibres.reference();
    assembly::DofMap dofs(fibres.dofs());
    for (int n = 0; n < fibres.fibre(0).nodes(); ++n) {
        bc::clamp(dofs, fibres, ref, 0, n);
    }
    const int last = fibres.fibre(1).nodes() - 1;
    for (int n = 0; n <= last; ++n) {
        bc::fix_components(dofs, fibres, ref, 1, n, {bc::z});
    }
    // End B: clamped, its x follows the pull u(lambda) = 0 up to 1, then grows.
    const double pull = 5e-3; // 100 reversible slips
    bc::fix_components(dofs, fibres, ref, 1, last, {bc::y, 3, 4, 5, 6, 7, 8});
    const Index bx = fibres.dof(1, last, bc::x);
    const double x_b = ref[bx];
    dofs.fix_motion(bx, [x_b, pull](double l) { return x_b - pull * std::max(0.0, l - 1); });
    bc::NodalLoads load([](double l) { return std::min(l, 1.0); });
    load.add(fibres.dof(1, 0, bc::x), -t_in);
    ContactSettings cs;
    cs.penalty = 1.0;
    cs.penetration_target = 0.05;
    cs.moving_points = moving;
    DetectionSettings ds;
    ds.anchor_crossings = moving;
    CoulombContact contact(
        fibres, box, RegularizedPenalty(0.005 * small), RegularizedCoulomb(mu, 0.02 * small), cs,
        ds);
    assembly::Model<assembly::ElasticFibres<Beam>, bc::NodalLoads, CoulombContact> model(
        std::move(dofs), ref, fibres, load, contact);
    Vector q = model.initial_guess();
    solver::Factorization<solver::Lu> lin;
    solver::SteppingOptions so;
    so.initial_step = 0.1;
    so.max_step = 0.1;
    so.lambda_end = 2.0;
    so.min_step = min_step;
    so.extrapolate = false;
    CapstanRun out;
    double t_out = 0;
    const auto rep = solver::solve_contact_incremental(
        model, q, 0.0, lin, so, solver::NewtonOptions{}, loop,
        [&](const solver::IncrementRecord& rec, const Vector& qr) {
            t_out = -model.full_residual(qr, rec.lambda)[bx];
            out.most_iterations = std::max(out.most_iterations, rec.iterations);
            out.crossings += static_cast<int>(std::count_if(
                model.term<CoulombContact>().elements().begin(),
                model.term<CoulombContact>().elements().end(),
                [](const auto& c) { return c.motion == PointMotion::crossing; }));
        });
    out.report = rep;
    out.ratio = t_out / t_in;
    out.penetration_ratio = model.term<CoulombContact>().penetration_ratio();
    return out;
}

} // namespace

TEST_CASE("Capstan: a flexible fibre wrapped over a rigid cylinder by theta = pi and pulled: "
          "T_out / T_in = exp(mu theta)") {
    const double mu = 0.2;
    const CapstanRun run = capstan({});
    const auto& rep = run.report;
    INFO(rep.message);
    REQUIRE(rep.completed);
    const double ratio = run.ratio;
    const double exact = std::exp(mu * std::numbers::pi);
    CHECK(ratio == doctest::Approx(exact).epsilon(0.03));
    CHECK(run.penetration_ratio <= 1.0);
    MESSAGE(
        "capstan: T_out / T_in = ", ratio, ", exp(mu pi) = ", exact, ", error ", ratio / exact - 1,
        "; ", rep.increments.size(), " increments, ", rep.total_iterations, " Newton iterations");
}

TEST_CASE("Capstan with contact points that follow the configuration: the wrap is a contact "
          "along a length (its closest approach is not isolated), T_out / T_in = exp(mu theta), "
          "and every increment converges in a few Newton iterations") {
    const double exact = std::exp(0.2 * std::numbers::pi);
    const CapstanRun fixed = capstan({});
    const CapstanRun run = capstan({}, 1e-6, true);
    INFO(run.report.message);
    REQUIRE(run.report.completed);
    CHECK(run.crossings == 0); // the strand crosses the cylinder at 90 degrees, yet wraps it
    CHECK(run.ratio == doctest::Approx(exact).epsilon(0.03));
    CHECK(run.penetration_ratio <= 1.0);
    CHECK(run.most_iterations <= 8);
    MESSAGE(
        "capstan, moving points: T_out / T_in = ", run.ratio, " (exp(mu pi) = ", exact, "), ",
        run.report.increments.size(), " increments, ", run.report.total_iterations,
        " Newton iterations, at most ", run.most_iterations,
        " per increment; fixed particles: ", fixed.report.increments.size(), " increments, ",
        fixed.report.total_iterations, " iterations, at most ", fixed.most_iterations);
}

TEST_CASE("Loop B inside Newton (normals recomputed after every step): the capstan ratio of "
          "Durville's loop B, in fewer Newton iterations") {
    const double exact = std::exp(0.2 * std::numbers::pi);
    solver::ContactLoopOptions tight;
    tight.tolerance = 1e-6;
    const CapstanRun outer = capstan(tight);
    solver::ContactLoopOptions inside = tight;
    inside.normals_in_newton = true;
    const CapstanRun run = capstan(inside);
    INFO(run.report.message);
    REQUIRE(outer.report.completed);
    REQUIRE(run.report.completed);
    CHECK(run.ratio == doctest::Approx(exact).epsilon(0.03));
    // The two paths differ by what each level leaves within its tolerance (friction keeps it):
    // 0.6 % at the loop's default 1e-4, 0.2 % at 1e-6.
    CHECK(run.ratio == doctest::Approx(outer.ratio).epsilon(5e-3));
    CHECK(run.penetration_ratio <= 1.0);
    int outer_updates = 0;
    int inside_updates = 0;
    for (const auto& rec : outer.report.increments) {
        outer_updates += rec.normal_updates;
    }
    for (const auto& rec : run.report.increments) {
        inside_updates += rec.normal_updates;
    }
    // The check after each solve (normals refreshed at its converged state) passes at once:
    // one normal update per contact set, where loop B needs several solves.
    CHECK(inside_updates < outer_updates);
    CHECK(run.report.total_iterations < outer.report.total_iterations);
    MESSAGE(
        "capstan, loop B inside Newton: T_out / T_in = ", run.ratio, " (loop B outside ",
        outer.ratio, ", exp(mu pi) = ", exact, "); Newton iterations ", run.report.total_iterations,
        " against ", outer.report.total_iterations, ", normal updates ", inside_updates,
        " against ", outer_updates);
}

TEST_CASE("Two-ply rope (and rebuilding contact elements with no motion changes no force): two "
          "fibres twisted by a full turn of their end sections converge, never "
          "come closer than 2r minus the allowed penetration, with opposite contact forces") {
    for (const bool friction : {false, true}) {
        CAPTURE(friction);
        const test::RopeRun run =
            friction ? test::twist_rope<Beam>(16, 1.0, RegularizedCoulomb(0.2, 0.01 * r), 0.05)
                     : test::twist_rope<Beam>(16, 1.0, Frictionless{}, 0.05);
        INFO(run.message);
        REQUIRE(run.completed);
        CHECK(run.min_distance >= run.allowed * (1 - 1e-6));
        CHECK(run.min_distance < 2 * r); // they do touch
        CHECK(run.penetration_ratio <= 1.0);
        REQUIRE(run.force_scale > 0);
        CHECK((run.force_0 + run.force_1).norm() <= 1e-12 * run.force_scale);
        CHECK(run.force_0.norm() > 0);
        CHECK(run.rebuild_change <= 1e-12);
        MESSAGE(
            "rope (", std::string(friction ? "mu = 0.2" : "frictionless"), "): ", run.increments,
            " increments, ", run.iterations, " Newton iterations, ", run.seconds,
            " s; closest centre lines ", run.min_distance / r, " r (allowed ", run.allowed / r,
            " r)");
    }
}

TEST_CASE("Contact terms: bad input gets a clear error") {
    assembly::ElasticFibres<Beam> fibres(
        {straight({-0.3, 0, 0}, {0.3, 0, 0}, 4),
         straight({0, -0.3, 1.5 * r}, {0, 0.3, 1.5 * r}, 4)});
    const RegularizedPenalty law(0.01 * r);
    const RegularizedCoulomb coulomb(0.2, 1e-4);
    auto make = [&](ContactSettings cs) { return CoulombContact(fibres, box, law, coulomb, cs); };
    CHECK_THROWS_WITH_AS(
        make(ContactSettings{.penalty = -1.0}), doctest::Contains("penalty kc = -1"),
        InvalidArgument);
    CHECK_THROWS_AS(make(ContactSettings{.penalty = 0.0}), InvalidArgument);
    CHECK_THROWS_WITH_AS(
        make(ContactSettings{.penalty = 1.0, .penetration_target = 0.0}),
        doctest::Contains("penetration target"), InvalidArgument);
    CHECK_THROWS_AS(
        make(ContactSettings{.penalty = 1.0, .penetration_target = -0.1}), InvalidArgument);
    CHECK_THROWS_WITH_AS(
        RegularizedCoulomb(-0.2, 1e-4), doctest::Contains("friction coefficient"), InvalidArgument);
    // A regularisation far below the radius is rejected (4C's overflow).
    CHECK_THROWS_WITH_AS(
        CoulombContact(
            fibres, box, RegularizedPenalty(1e-12), coulomb, ContactSettings{.penalty = 1.0}),
        doctest::Contains("regularisation depth"), InvalidArgument);
    CHECK_THROWS_AS(
        PlaneContact<Beam>(
            fibres, {RigidPlane{{0, 0, 0}, {0, 0, 0}, {0, 0, 0}}}, law, coulomb,
            ContactSettings{.penalty = 1.0}),
        InvalidArgument);
    // A contact element on a degenerate section (g2 collapsed onto g1).
    CoulombContact term = make(ContactSettings{.penalty = 1.0});
    Vector q = fibres.reference();
    for (int n = 0; n < fibres.fibre(1).nodes(); ++n) {
        q.segment<3>(fibres.dof(1, n, 6)) = q.segment<3>(fibres.dof(1, n, 3));
    }
    CHECK_THROWS_WITH_AS(
        term.refresh_elements(q, 0.0), doctest::Contains("non-degenerate section"),
        InvalidArgument);
}

TEST_CASE("PlaneContact: a fibre pressed on a rigid plane carries the load, slides at mu N, "
          "and follows a moving plane") {
    const double q_load = 1e-5;
    const double mu = 0.25;
    const double len = 0.4;
    assembly::ElasticFibres<Beam> fibres({straight({-0.2, 0, 0.99 * r}, {0.2, 0, 0.99 * r}, 8)});
    const Vector ref = fibres.reference();
    assembly::DofMap dofs(fibres.dofs());
    const int nb = fibres.fibre(0).nodes();
    // lambda in [0, 1]: the load comes on; [1, 2]: the fibre is dragged by 20 reversible slips
    // along x. The plane rises all along (0.1 r per unit lambda) and the fibre follows it; it
    // starts overlapping the plane by 0.01 r.
    const double slip = 0.01 * r;
    bc::NodalLoads load([](double l) { return std::min(l, 1.0); });
    const double le = len / 8;
    for (int n = 0; n < nb; ++n) {
        bc::fix_components(dofs, fibres, ref, 0, n, {bc::y, 3, 4, 5, 6, 7, 8});
        const Index ix = fibres.dof(0, n, bc::x);
        const double x0 = ref[ix];
        dofs.fix_motion(ix, [x0, slip](double l) { return x0 + 20 * slip * std::max(0.0, l - 1); });
        const double share = (n % 2 == 1) ? 4.0 / 6 : ((n == 0 || n == nb - 1) ? 1.0 / 6 : 2.0 / 6);
        load.add(fibres.dof(0, n, bc::z), -q_load * le * share);
    }
    const RigidPlane floor{{0, 0, 0}, {0, 0, 1}, {0, 0, 0.1 * r}}; // rises by 0.1 r per unit lambda
    using Term = PlaneContact<Beam, RegularizedPenalty, RegularizedCoulomb>;
    Term contact(
        fibres, {floor}, RegularizedPenalty(0.005 * r), RegularizedCoulomb(mu, slip),
        ContactSettings{.penalty = 0.1});
    assembly::Model<assembly::ElasticFibres<Beam>, bc::NodalLoads, Term> model(
        std::move(dofs), ref, fibres, load, contact);
    Vector q = model.initial_guess();
    solver::Factorization<solver::Lu> lin;
    solver::SteppingOptions so;
    so.initial_step = 0.1;
    so.max_step = 0.1;
    so.lambda_end = 2.0;
    so.extrapolate = false;
    double z_mid_1 = 0;
    const auto rep = solver::solve_contact_incremental(
        model, q, 0.0, lin, so, solver::NewtonOptions{}, solver::ContactLoopOptions{},
        [&](const solver::IncrementRecord& rec, const Vector& qr) {
            if (std::abs(rec.lambda - 1.0) < 1e-9) {
                Vector x;
                model.expand(qr, 1.0, x);
                z_mid_1 = x[fibres.dof(0, nb / 2, bc::z)];
            }
        });
    INFO(rep.message);
    REQUIRE(rep.completed);
    const Vector& rf = model.full_residual(q, 2.0);
    double fx = 0;
    for (int n = 0; n < nb; ++n) {
        fx += rf[fibres.dof(0, n, bc::x)];
    }
    const auto& term = model.term<Term>();
    const Vec3<double> on_plane = term.force_on_plane(0);
    CHECK(-on_plane.z() == doctest::Approx(q_load * len).epsilon(1e-6));
    CHECK(on_plane.x() == doctest::Approx(mu * q_load * len).epsilon(1e-5));
    CHECK(fx == doctest::Approx(mu * q_load * len).epsilon(1e-5));
    CHECK(term.penetration_ratio() <= 1.0);
    // The plane rose by 0.1 r between lambda = 1 and 2 and the fibre with it.
    Vector x;
    model.expand(q, 2.0, x);
    CHECK(x[fibres.dof(0, nb / 2, bc::z)] - z_mid_1 == doctest::Approx(0.1 * r).epsilon(1e-3));
}

TEST_CASE("Fibres that are parts of one periodic line: no contact across their junction, "
          "contact with the rest kept, plane contact skips fibre ends held on the plane") {
    // A line along x cut at the face x = 1 of a periodic unit box: fibre 0 ends where fibre 1
    // starts, through the image (-1, 0, 0); they touch there. A third fibre crosses fibre 0.
    const geometry::PeriodicCell cell(Vec3<double>(1, 1, 1), {true, true, true});
    assembly::ElasticFibres<Beam> fibres(
        {straight({0.5, 0.5, 0.5}, {1.0, 0.5, 0.5}, 8),
         straight({0.0, 0.5, 0.5}, {0.4, 0.5, 0.5}, 8),
         straight({0.7, 0.3, 0.5 + 1.8 * r}, {0.7, 0.7, 0.5 + 1.8 * r}, 8)});
    const Vector q = fibres.reference();
    auto zones_between = [](const CoulombContact& t, std::size_t a, std::size_t b) {
        return std::count_if(t.zones().begin(), t.zones().end(), [&](const auto& z) {
            return z.fibre_l == std::min(a, b) && z.fibre_m == std::max(a, b);
        });
    };
    CoulombContact separate(
        fibres, cell, RegularizedPenalty(0.01 * r), RegularizedCoulomb(0.2, 1e-4),
        ContactSettings{.penalty = 1.0});
    separate.refresh_elements(q, 0.0);
    CHECK(zones_between(separate, 0, 1) >= 1); // the junction looks like a contact
    CHECK(zones_between(separate, 0, 2) == 1);
    CoulombContact chained = separate;
    chained.set_chains({{0, 0.0}, {0, 0.5}, {1, 0.0}});
    chained.refresh_elements(q, 0.0);
    CHECK(zones_between(chained, 0, 1) == 0);
    CHECK(zones_between(chained, 0, 2) == 1);
    // A fibre whose start is held on the plane z = 0, rising at 10 degrees.
    const Vec3<double> dir(std::cos(0.17), 0, std::sin(0.17));
    assembly::ElasticFibres<Beam> riser({straight({0, 0, 0}, 0.3 * dir, 8)});
    PlaneContact<Beam> plane(
        riser, {RigidPlane{}}, RegularizedPenalty(0.01 * r), RegularizedCoulomb(0.2, 1e-4),
        ContactSettings{.penalty = 1.0});
    plane.refresh_elements(riser.reference(), 0.0);
    REQUIRE(!plane.elements().empty());
    const std::size_t all = plane.elements().size();
    PlaneContact<Beam> part = plane;
    part.exclude_range(0, 0, 0.0, 0.05);
    part.refresh_elements(riser.reference(), 0.0);
    CHECK(part.elements().size() < all);
    CHECK(!part.elements().empty());
    for (const auto& e : part.elements()) {
        CHECK(e.s >= 0.05);
    }
    plane.exclude_end(0, 0, true, 0.25);
    plane.refresh_elements(riser.reference(), 0.0);
    CHECK(plane.elements().empty());
    CHECK_THROWS_AS(plane.exclude_end(1, 0, true, 0.1), InvalidArgument);
}

TEST_CASE("PlaneContact with initial_penetration_free: a penetration present in the reference "
          "configuration carries no force, only what comes on top of it does") {
    using Term = PlaneContact<Beam, RegularizedPenalty, RegularizedCoulomb>;
    const double rise = 0.02 * r; // the plane rises by this much at lambda = 1
    // Force on the plane of a straight fibre lying at height z0 over the plane z = 0.
    auto force = [&](double z0, bool free, double lambda) {
        assembly::ElasticFibres<Beam> fibres({straight({0, 0, z0}, {0.3, 0, z0}, 8)});
        const Vector ref = fibres.reference();
        PlaneContactSettings where;
        where.initial_penetration_free = free;
        Term term(
            fibres, {RigidPlane{{0, 0, 0}, {0, 0, 1}, {0, 0, rise}}}, RegularizedPenalty(0.01 * r),
            RegularizedCoulomb(0.2, 1e-4), ContactSettings{.penalty = 1.0}, where);
        assembly::Model<assembly::ElasticFibres<Beam>, Term> model(
            assembly::DofMap(fibres.dofs()), ref, fibres, term);
        model.term<Term>().refresh_elements(ref, lambda);
        model.term_residual<Term>(model.initial_guess(), lambda);
        return model.term<Term>().force_on_plane(0).z();
    };
    // A fibre whose centre starts 0.6 r above the plane penetrates it by 0.4 r.
    CHECK(force(0.6 * r, false, 0.0) < 0);
    CHECK(force(0.6 * r, true, 0.0) == 0.0);
    // Once the plane has risen, it is loaded as a fibre that started just touching it.
    const double touching = force(r, false, 1.0);
    REQUIRE(touching < 0);
    CHECK(force(0.6 * r, true, 1.0) == doctest::Approx(touching).epsilon(1e-12));
    CHECK(force(r, true, 1.0) == doctest::Approx(touching).epsilon(1e-12));
}

TEST_CASE("FibreContact: revert brings the detector's memory back to the commit") {
    // Fibres crossing at 25 degrees as in the detector's hysteresis case (contact step 0.025,
    // the switch at 8 steps near d = 2.08 r): committed at d = 2.21 r (a crossing grid,
    // 7.5 steps), an attempt at 0.5 r (a lattice, 11 steps) that fails, reverted, then a
    // retry at 1.93 r (8.5 steps, inside the hysteresis band) must keep the committed crossing
    // grid: with the failed attempt's memory it would take the lattice.
    const double d0 = 2.21 * r;
    const assembly::ElasticFibres<Beam> fibres = crossing_at_25_degrees(d0);
    DetectionSettings ds;
    ds.anchor_crossings = true;
    FibreContact<Beam> term(
        fibres, box, RegularizedPenalty(0.05 * r), RegularizedCoulomb(0.3, 1e-3),
        ContactSettings{.penalty = 1.0}, ds);
    // Fibre m moved so that the centre lines are d apart.
    auto at = [&](double d) {
        Vector q = fibres.reference();
        for (int n = 0; n < fibres.fibre(1).nodes(); ++n) {
            q[fibres.dof(1, n, 2)] -= 0.5 * (d - d0);
        }
        for (int n = 0; n < fibres.fibre(0).nodes(); ++n) {
            q[fibres.dof(0, n, 2)] += 0.5 * (d - d0);
        }
        return q;
    };
    auto zone = [&]() -> const ProximityZone& {
        REQUIRE(term.detection().zones.size() == 1);
        return term.detection().zones[0];
    };
    const double h = 0.025;
    const Vector q0 = at(d0);
    term.refresh_elements(q0, 0.0);
    CHECK_FALSE(zone().along);
    CHECK(zone().length > 7 * h);
    CHECK(zone().length < 8 * h);
    term.commit(q0, 0.0);
    term.refresh_elements(at(0.5 * r), 0.0); // the failed attempt
    CHECK(zone().along);
    term.revert();
    term.refresh_elements(at(1.93 * r), 0.0);
    CHECK(zone().length > 8 * h);
    CHECK(zone().length < 9 * h);
    CHECK_FALSE(zone().along);
}

TEST_CASE("FibreContact: prepare() places the responses the observers report, add_to() leaves "
          "the term as it is, and two threads assembling one term agree") {
    const double zm = 1.7 * r;
    const Vec3<double> t(std::cos(1.0), std::sin(1.0), 0);
    assembly::ElasticFibres<Beam> fibres(
        {straight({-0.3, 0, 0}, {0.3, 0, 0}, 4),
         straight(Vec3<double>(0, 0, zm) - 0.3 * t, Vec3<double>(0, 0, zm) + 0.3 * t, 4)});
    FibreContact<Beam> term(
        fibres, box, RegularizedPenalty(0.05 * r), RegularizedCoulomb(0.3, 1e-3),
        ContactSettings{.penalty = 1.0});
    Vector q = fibres.reference();
    term.refresh_elements(q, 0.0);
    for (int n = 0; n < fibres.fibre(1).nodes(); ++n) {
        q[fibres.dof(1, n, 0)] += 2e-5; // some stick
    }
    term.refresh_elements(q, 0.0);
    // Fibre m pressed 0.1 r further down.
    Vector deeper = q;
    for (int n = 0; n < fibres.fibre(1).nodes(); ++n) {
        deeper[fibres.dof(1, n, 2)] -= 0.1 * r;
    }
    term.prepare(q, 0.0);
    const double scale = term.force_scale();
    REQUIRE(term.active_elements() >= 1);
    REQUIRE(scale > 0);
    const std::vector<ContactElementState> prepared = term.elements();
    // Two systems assembled at once from the same const term.
    assembly::DofMap dofs(q.size());
    std::array<assembly::SparseSystem, 2> systems;
    for (auto& sys : systems) {
        sys.reset(dofs);
        term.declare(sys);
        sys.finalize_pattern();
        sys.set_zero(true);
    }
    const FibreContact<Beam>& reader = term;
    {
        std::thread other([&] { reader.add_to(q, 0.0, systems[1]); });
        reader.add_to(q, 0.0, systems[0]);
        other.join();
    }
    CHECK(systems[0].residual().norm() > 0);
    CHECK(systems[0].residual() == systems[1].residual());
    CHECK(Eigen::MatrixXd(systems[0].matrix()) == Eigen::MatrixXd(systems[1].matrix()));
    // The term is as prepare() left it: an assembly changes no element.
    REQUIRE(term.elements().size() == prepared.size());
    for (std::size_t i = 0; i < prepared.size(); ++i) {
        CHECK(term.elements()[i].normal_force == prepared[i].normal_force);
        CHECK(term.elements()[i].penetration == prepared[i].penetration);
        CHECK(term.elements()[i].traction == prepared[i].traction);
        CHECK(term.elements()[i].d == prepared[i].d);
    }
    // An assembly at another configuration changes nothing either; prepare() there does.
    systems[0].set_zero(false);
    reader.add_to(deeper, 0.0, systems[0]);
    CHECK(term.force_scale() == scale);
    term.prepare(deeper, 0.0);
    CHECK(term.force_scale() > 1.2 * scale);
    for (std::size_t i = 0; i < prepared.size(); ++i) {
        CHECK(term.elements()[i].penetration > prepared[i].penetration + 0.05 * r);
    }
}

TEST_SUITE_END();

} // namespace TANGLE_TEST_UNIT
