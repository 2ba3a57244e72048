#include <tangle/assembly/elastic_fibres.hpp>
#include <tangle/assembly/model.hpp>
#include <tangle/bc/end_contact.hpp>
#include <tangle/bc/supports.hpp>
#include <tangle/beam/enriched_beam.hpp>
#include <tangle/beam/fibre.hpp>
#include <tangle/contact/laws/coulomb.hpp>
#include <tangle/contact/laws/penalty.hpp>
#include <tangle/solver/contact_loop.hpp>
#include <tangle/solver/linear_solvers.hpp>

#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <random>
#include <support/term_only.hpp>
#include <utility>
#include <vector>

// The unity build puts several test files in one translation unit: each file's names stay in
// its own namespace.
namespace TANGLE_TEST_UNIT {

using namespace tangle;
using Ends = bc::EndContact<contact::RegularizedPenalty, contact::RegularizedCoulomb>;
using Fibres = assembly::ElasticFibres<beam::QuadraticBeam>;
using EndModel = assembly::Model<Fibres, Ends>;

/// A straight fibre from @p a to @p b, 4 quadratic elements (nodes 0 to 8), radius 0.05.
Fibres end_fibre(const Vec3<double>& a, const Vec3<double>& b) {
    const beam::TwoLawKirchhoff<double> mat(1.0, 0.3);
    const Vec3<double> g1 = (b - a).cross(Vec3<double>::UnitY()).norm() > 1e-9
                                ? Vec3<double>::UnitY()
                                : Vec3<double>::UnitZ();
    return Fibres({beam::make_straight_fibre<beam::QuadraticBeam>(a, b, 4, 0.05, mat, g1)});
}

contact::ContactSettings end_settings(double target) {
    contact::ContactSettings cs;
    cs.penalty = 1.0;
    cs.penetration_target = target;
    return cs;
}

TEST_SUITE_BEGIN("bc");

TEST_CASE("EndContact: the tangent equals central differences, sticking and sliding, in the "
          "penalty's quadratic and linear parts, on a moving plane, and an end off its plane "
          "takes no force") {
    // A ladder: a fibre from the floor z = 0 (node 0) to the wall x = 1 (node 8), the wall
    // moving towards the fibre with lambda; the ends pushed into the planes by `depth`, the
    // rest of the fibre at a random configuration near its reference (the ends' slips).
    const Fibres fibres = end_fibre(Vec3<double>::Zero(), Vec3<double>(1.0, 0.0, 0.8));
    const Vector ref = fibres.reference();
    const std::vector<contact::RigidPlane> planes{
        {Vec3<double>::Zero(), Vec3<double>::UnitZ()},
        {Vec3<double>(1.0, 0.0, 0.0), -Vec3<double>::UnitX(), Vec3<double>(-0.01, 0.0, 0.0)}};
    const std::vector<bc::EndOnPlane> ends{
        {fibres.dof(0, 0, 0), 0, 0.05, 0.05}, {fibres.dof(0, 8, 0), 1, 0.05, 0.05}};
    const double lambda = 0.5; // the wall at x = 0.995
    for (const double slip : {10.0, 1e-3}) {
        for (const double depth : {2e-4, 5e-3}) {
            CAPTURE(slip);
            CAPTURE(depth);
            EndModel model(
                assembly::DofMap(fibres.dofs()), ref, fibres,
                Ends(
                    ends, planes, contact::RegularizedPenalty(1e-3),
                    contact::RegularizedCoulomb(0.3, slip), end_settings(0.1), ref));
            Vector q = model.initial_guess();
            std::mt19937_64 g(7);
            std::uniform_real_distribution<double> u(-0.02, 0.02);
            for (Index i = 0; i < q.size(); ++i) {
                q[i] += u(g);
            }
            q[fibres.dof(0, 0, 2)] = -depth;
            q[fibres.dof(0, 8, 0)] = 0.995 + depth;
            model.assemble(q, lambda, true);
            const Eigen::MatrixXd k = model.matrix();
            const Eigen::MatrixXd kfd = test::model_tangent_fd(model, q, lambda, 1e-8);
            CHECK((kfd - k).norm() <= 1e-6 * k.norm());
            const auto& t = model.term<Ends>();
            for (std::size_t e = 0; e < 2; ++e) {
                const auto [normal, traction, penetration] = t.last_force(e);
                CHECK(penetration == doctest::Approx(depth).epsilon(1e-9));
                CHECK(normal > 0);
                // On the plane: the traction is tangential; sliding, it is mu R_N.
                CHECK(std::abs(traction.dot(planes[e].normal)) <= 1e-15 * normal);
                if (slip < 1) {
                    CHECK(traction.norm() == doctest::Approx(0.3 * normal).epsilon(1e-12));
                } else {
                    CHECK(traction.norm() < 0.3 * normal);
                }
            }
        }
    }
    // Lifted off the floor, the end takes no force and adds nothing.
    EndModel model(
        assembly::DofMap(fibres.dofs()), ref, fibres,
        Ends(
            ends, planes, contact::RegularizedPenalty(1e-3), contact::RegularizedCoulomb(0.3, 1e-3),
            end_settings(0.1), ref));
    Vector q = model.initial_guess();
    q[fibres.dof(0, 0, 2)] = 1e-3;
    const Vector total = model.full_residual(q, lambda);
    const Vector fibre_only = model.term_residual<Fibres>(q, lambda);
    CHECK(std::get<0>(model.term<Ends>().last_force(0)) == 0.0);
    CHECK(model.term<Ends>().force_on_plane(0).norm() == 0.0);
    CHECK((total - fibre_only).segment<3>(fibres.dof(0, 0, 0)).norm() == 0.0);
}

/// A column along z from (0, 0, 0) to (0, 0, 1) between the plates z = 0 and z = 1, its ends in
/// contact with them, with friction mu: pressed by the top plate (down by `press` over lambda
/// in [0, 0.2]), then dragged along x by its middle node (held in x and y, its section vectors
/// fixed) over `drag`, 50 reversible slips, or (with `lift` > 0) the plate raised to `lift`
/// above its start. The penetration target, 1e-3 r = 5e-5, is a twentieth of the column's
/// shortening, so that the penalties are raised.
struct PressedColumn {
    Fibres fibres = end_fibre(Vec3<double>::Zero(), Vec3<double>::UnitZ());
    Vector ref = fibres.reference();
    Index mid_x = fibres.dof(0, 4, 0);
    double press = 1e-3;
    double drag = 0.05;
    double lift = 0;

    double plate(double l) const {
        if (l <= 0.2) {
            return 1.0 - press * l / 0.2;
        }
        return 1.0 - press + (press + lift) * (lift > 0 ? (l - 0.2) / 0.8 : 0.0);
    }

    EndModel model(double mu) const {
        assembly::DofMap dofs(fibres.dofs());
        dofs.fix_motion(mid_x, [d = drag](double l) { return d * std::max(0.0, (l - 0.2) / 0.8); });
        bc::fix_components(dofs, fibres, ref, 0, 4, {bc::y, 3, 4, 5, 6, 7, 8});
        const std::vector<contact::RigidPlane> planes{
            {Vec3<double>::Zero(), Vec3<double>::UnitZ()},
            {Vec3<double>::UnitZ(), -Vec3<double>::UnitZ(), Vec3<double>::Zero(),
             [c = *this](double l) { return Vec3<double>(0.0, 0.0, c.plate(l) - 1.0); }}};
        const std::vector<bc::EndOnPlane> ends{
            {fibres.dof(0, 0, 0), 0, 0.05, 0.05}, {fibres.dof(0, 8, 0), 1, 0.05, 0.05}};
        return EndModel(
            std::move(dofs), ref, fibres,
            Ends(
                ends, planes, contact::RegularizedPenalty(1e-6),
                contact::RegularizedCoulomb(mu, 1e-3), end_settings(1e-3), ref));
    }
};

/// Steps of 0.05 to @p lambda_end, each from the last converged state (no secant predictor).
solver::SteppingOptions column_steps(double lambda_end) {
    solver::SteppingOptions so;
    so.lambda_end = lambda_end;
    so.initial_step = 0.05;
    so.max_step = 0.05;
    so.extrapolate = false;
    return so;
}

TEST_CASE("EndContact: a column pressed between two plates and dragged along them takes mu "
          "times the plates' normal forces, its penetrations within the target, and the work "
          "is the stored energy and the dissipation") {
    const PressedColumn col;
    for (const double mu : {0.0, 0.2}) {
        CAPTURE(mu);
        EndModel model = col.model(mu);
        const auto& ends = model.term<Ends>();
        Vector q = model.initial_guess();
        solver::Factorization<solver::Lu> lin;
        const solver::SteppingOptions so = column_steps(1.0);
        solver::NewtonOptions no;
        no.residual_tolerance = 1e-12;
        // The work on the column of the middle node's support and of the top plate, by the
        // trapezoidal rule over the increments.
        double work = 0;
        double drag_before = 0;
        double x_before = 0;
        double plate_before = 0;
        double z_before = 1.0;
        int most_iterations = 0;
        const auto rep = solver::solve_contact_incremental(
            model, q, 0.0, lin, so, no, solver::ContactLoopOptions{.tolerance = 1e-8},
            [&](const solver::IncrementRecord& rec, const Vector& x) {
                const Vector& r = model.full_residual(x, rec.lambda);
                Vector full;
                model.expand(x, rec.lambda, full);
                const double plate = -ends.force_on_plane(1).z(); // the plate on the column
                const double z = col.plate(rec.lambda);
                work += 0.5 * (r[col.mid_x] + drag_before) * (full[col.mid_x] - x_before);
                work += 0.5 * (plate + plate_before) * (z - z_before);
                drag_before = r[col.mid_x];
                x_before = full[col.mid_x];
                plate_before = plate;
                z_before = z;
                most_iterations = std::max(most_iterations, rec.iterations);
            });
        REQUIRE(rep.completed);
        const Vector& r = model.full_residual(q, 1.0);
        const auto [nb, tb, pb] = ends.last_force(0);
        const auto [nt, tt, pt] = ends.last_force(1);
        // The penalties raised until both penetrations are within the target.
        CHECK(ends.penalty(0) > 1.0);
        CHECK(ends.penalty(1) > 1.0);
        CHECK(pb > 0);
        CHECK(pb <= 1e-3 * 0.05);
        CHECK(pt <= 1e-3 * 0.05);
        // The column's axial force: E A times its strain, the plates' travel less the
        // penetrations, within the section's own response.
        const double ea = std::numbers::pi * 0.05 * 0.05;
        CHECK(nb == doctest::Approx(ea * (col.press - pb - pt)).epsilon(0.02));
        CHECK(nt == doctest::Approx(nb).epsilon(1e-6));
        CHECK(ends.force_on_plane(0).z() == doctest::Approx(-nb).epsilon(1e-12));
        const double drag = r[col.mid_x];
        if (mu == 0) {
            CHECK(std::abs(drag) <= 1e-9 * nb);
            CHECK(ends.friction_dissipation() == 0.0);
        } else {
            // Both ends sliding: the drag is mu (N_bottom + N_top).
            CHECK(drag == doctest::Approx(mu * (nb + nt)).epsilon(1e-6));
            CHECK(tb.norm() == doctest::Approx(mu * nb).epsilon(1e-12));
            CHECK(tt.norm() == doctest::Approx(mu * nt).epsilon(1e-12));
            CHECK(
                ends.friction_dissipation()
                == doctest::Approx(mu * (nb + nt) * 0.05).epsilon(0.05));
        }
        // The work goes into the column's elastic energy, the penalties' potentials (a tenth of
        // the work at mu = 0) and the dissipation, less what the raises of the penalties put
        // into the potentials (4 %), up to what the reversible slips hold (at most
        // mu N slip / 2 per end) and the trapezoidal rule over increments in which a raise
        // changes the stiffness (0.3 %).
        Vector full;
        model.expand(q, 1.0, full);
        const double stored = model.term<Fibres>().energy(full, 1.0) + ends.energy(full, 1.0);
        const double held = mu * (nb + nt) * 1e-3 / 2;
        CHECK(work > 0);
        CHECK(
            std::abs(work + ends.penalty_work() - stored - ends.friction_dissipation())
            <= held + 1e-2 * work);
        // The exact tangent: Newton converges in a few iterations per increment.
        CHECK(most_iterations <= 8);
    }
}

TEST_CASE("EndContact: a plate that goes back beyond its start lets the end go, where a hold "
          "would pull it") {
    PressedColumn col;
    col.drag = 0;
    col.lift = 1e-3;
    EndModel model = col.model(0.2);
    const auto& ends = model.term<Ends>();
    Vector q = model.initial_guess();
    solver::Factorization<solver::Lu> lin;
    const solver::SteppingOptions so = column_steps(1.0);
    // Once free, the column is held by nothing along z: the damping keeps the steps finite.
    solver::NewtonOptions no;
    no.damping = 1e-3;
    double pressed = 0;
    const auto rep = solver::solve_contact_incremental(
        model, q, 0.0, lin, so, no, {}, [&](const solver::IncrementRecord& rec, const Vector&) {
            if (std::abs(rec.lambda - 0.2) < 1e-12) {
                pressed = std::get<0>(ends.last_force(1));
            }
        });
    REQUIRE(rep.completed);
    CHECK(pressed > 0);
    // The column back at its length, its top end off the plate, no force anywhere.
    const Vector& r = model.full_residual(q, 1.0);
    Vector full;
    model.expand(q, 1.0, full);
    CHECK(std::get<0>(ends.last_force(1)) == 0.0);
    CHECK(std::get<0>(ends.last_force(0)) <= 1e-6 * pressed);
    CHECK(full[col.fibres.dof(0, 8, 2)] < col.plate(1.0));
    CHECK(r.norm() <= 1e-6 * pressed);
    CHECK(model.term<Fibres>().energy(full, 1.0) <= 1e-9 * pressed * col.press);
}

TEST_CASE("EndContact: the saved state restores the same forces and penalties") {
    const PressedColumn col;
    EndModel model = col.model(0.2);
    Vector q = model.initial_guess();
    solver::Factorization<solver::Lu> lin;
    const solver::SteppingOptions so = column_steps(0.5);
    const auto rep = solver::solve_contact_incremental(
        model, q, 0.0, lin, so, {}, {}, [](const auto&, const auto&) {});
    REQUIRE(rep.completed);
    EndModel other = col.model(0.2);
    const auto [saved, restored] = test::restored_residuals<Ends>(model, other, q, 0.6);
    CHECK((saved - restored).norm() == 0.0);
    for (std::size_t k = 0; k < 2; ++k) {
        CHECK(other.term<Ends>().penalty(k) == model.term<Ends>().penalty(k));
    }
    CHECK(other.term<Ends>().friction_dissipation() == model.term<Ends>().friction_dissipation());
    CHECK(other.term<Ends>().penalty_work() == model.term<Ends>().penalty_work());
}

TEST_CASE("EndContact: refuses an end that is no node, a plane that does not exist, and "
          "lengths that are not positive") {
    const PressedColumn col;
    const std::vector<contact::RigidPlane> planes{{Vec3<double>::Zero(), Vec3<double>::UnitZ()}};
    const contact::RegularizedPenalty pen(1e-6);
    const contact::RegularizedCoulomb law(0.2, 1e-3);
    const auto cs = end_settings(0.1);
    auto make = [&](bc::EndOnPlane e) { return Ends({e}, planes, pen, law, cs, col.ref); };
    CHECK_THROWS_WITH_AS(
        make({4, 0, 0.05, 0.05}), doctest::Contains("node of an end = 4"), InvalidArgument);
    CHECK_THROWS_WITH_AS(
        make({0, 1, 0.05, 0.05}), doctest::Contains("plane of an end = 1"), InvalidArgument);
    CHECK_THROWS_WITH_AS(
        make({0, 0, 0.0, 0.05}), doctest::Contains("radius of an end = 0"), InvalidArgument);
    CHECK_THROWS_WITH_AS(
        make({0, 0, 0.05, -1.0}), doctest::Contains("weight of an end = -1"), InvalidArgument);
    contact::ContactSettings none;
    CHECK_THROWS_WITH_AS(
        Ends({}, planes, pen, law, none, col.ref), doctest::Contains("penalty = 0"),
        InvalidArgument);
}

TEST_SUITE_END();

} // namespace TANGLE_TEST_UNIT
