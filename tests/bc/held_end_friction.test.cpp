#include <tangle/assembly/elastic_fibres.hpp>
#include <tangle/assembly/model.hpp>
#include <tangle/bc/held_end_friction.hpp>
#include <tangle/bc/supports.hpp>
#include <tangle/beam/enriched_beam.hpp>
#include <tangle/beam/fibre.hpp>
#include <tangle/contact/laws/coulomb.hpp>
#include <tangle/solver/linear_solvers.hpp>
#include <tangle/solver/load_stepping.hpp>

#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <random>
#include <support/term_only.hpp>
#include <utility>

// The unity build puts several test files in one translation unit: each file's names stay in
// its own namespace.
namespace TANGLE_TEST_UNIT {

using namespace tangle;
using Friction = bc::HeldEndFriction<contact::RegularizedCoulomb>;
using Fibres = assembly::ElasticFibres<beam::QuadraticBeam>;
using HeldModel = assembly::Model<Fibres, Friction>;

/// A straight fibre from @p a to @p b, 4 quadratic elements (nodes 0 to 8), radius @p r.
Fibres held_fibre(const Vec3<double>& a, const Vec3<double>& b, double r) {
    const beam::TwoLawKirchhoff<double> mat(1.0, 0.3);
    const Vec3<double> g1 = (b - a).cross(Vec3<double>::UnitY()).norm() > 1e-9
                                ? Vec3<double>::UnitY()
                                : Vec3<double>::UnitZ();
    return Fibres({beam::make_straight_fibre<beam::QuadraticBeam>(a, b, 4, r, mat, g1)});
}

/// The holds of a ladder (held_fibre() from the floor z = 0 to the wall x = 1): node 0 on the
/// floor, node 8 on the wall, each plane on the side @p side says (+1: the fibre's side).
std::vector<bc::Hold> ladder_holds(const Fibres& fibres, const std::array<double, 2>& side) {
    return {{fibres.dof(0, 0, 0), 2, side[0]}, {fibres.dof(0, 8, 0), 0, side[1]}};
}

/// The ladder's model: the held DOFs prescribed, friction 0.3 with the reversible slip @p slip.
HeldModel ladder(const Fibres& fibres, const std::vector<bc::Hold>& holds, double slip) {
    const Vector ref = fibres.reference();
    assembly::DofMap dofs(fibres.dofs());
    bc::fix_components(dofs, fibres, ref, 0, 0, {bc::z});
    bc::fix_components(dofs, fibres, ref, 0, 8, {bc::x});
    return HeldModel(
        std::move(dofs), ref, fibres, Friction(holds, contact::RegularizedCoulomb(0.3, slip), ref));
}

TEST_SUITE_BEGIN("bc");

TEST_CASE("HeldEndFriction: the tangent, the reaction's coupling included, equals central "
          "differences, sticking and sliding") {
    // A ladder: a fibre from the floor z = 0 (node 0 held in z) to the wall x = 1 (node 8 held
    // in x), at a random configuration near its reference: the elastic forces make both
    // reactions, the ends' motions on the planes their slips.
    const Fibres fibres = held_fibre(Vec3<double>::Zero(), Vec3<double>(1.0, 0.0, 0.8), 0.05);
    // Each plane on either side of the fibre: a hold that pushes the end or one that pulls.
    const std::array<std::array<double, 2>, 4> sides{{{1, -1}, {1, 1}, {-1, -1}, {-1, 1}}};
    std::array<int, 2> pushed{0, 0}; // per slip: ends pushed over the four sides
    for (int c = 0; c < 8; ++c) {
        const double slip = c < 4 ? 10.0 : 1e-3;
        const auto& side = sides[static_cast<std::size_t>(c % 4)];
        CAPTURE(slip);
        CAPTURE(side[0]);
        CAPTURE(side[1]);
        const std::vector<bc::Hold> holds = ladder_holds(fibres, side);
        HeldModel model = ladder(fibres, holds, slip);
        Vector q = model.initial_guess();
        std::mt19937_64 g(7); // the same configuration for every case
        std::uniform_real_distribution<double> u(-0.02, 0.02);
        for (Index i = 0; i < q.size(); ++i) {
            q[i] += u(g);
        }
        model.assemble(q, 0.0, true);
        const Eigen::MatrixXd k = model.matrix();
        const Eigen::MatrixXd kfd = test::model_tangent_fd(model, q, 0.0, 1e-7);
        CHECK((kfd - k).norm() <= 1e-6 * k.norm());
        model.assemble(q, 0.0, true);
        const auto& fr = model.term<Friction>();
        const Vector fibre_only = model.term_residual<Fibres>(q, 0.0);
        for (std::size_t h = 0; h < 2; ++h) {
            const auto [normal, traction] = fr.last_force(h);
            // The plane's force on the end along the inward normal, if it pushes.
            const double push = holds[h].inward * fibre_only[holds[h].node + holds[h].axis];
            CHECK(normal == doctest::Approx(std::max(0.0, push)).epsilon(1e-12));
            if (push <= 0) {
                CHECK(traction.norm() == 0.0);
                continue;
            }
            ++pushed[c / 4];
            if (slip < 1) {
                // Sliding: the traction is mu |R| along the slip.
                CHECK(traction.norm() == doctest::Approx(0.3 * normal).epsilon(1e-12));
            } else {
                CHECK(traction.norm() < 0.3 * normal);
            }
            // On the plane: nothing along the held coordinate.
            CHECK(traction[holds[h].axis] == 0.0);
        }
        // The friction's forces at the ends are the whole difference from the fibres' own
        // residual.
        const Vector total = model.full_residual(q, 0.0);
        const Vector diff = total - fibre_only;
        const auto t0 = fr.last_force(0).second;
        const auto t8 = fr.last_force(1).second;
        CHECK((diff.segment<3>(fibres.dof(0, 0, 0)) - t0).norm() <= 1e-14 * (1 + t0.norm()));
        CHECK((diff.segment<3>(fibres.dof(0, 8, 0)) - t8).norm() <= 1e-14 * (1 + t8.norm()));
    }
    // Each end is pushed on one side of its plane and pulled on the other.
    CHECK(pushed[0] == 4);
    CHECK(pushed[1] == 4);
}

TEST_CASE("HeldEndFriction: at the committed configuration, a zero trial slip, the tangent "
          "holds the stick stiffness") {
    // The ladder of the case above, its ends where they were committed (the reference) and the
    // rest of the fibre moved: the trial slips are zero, so are the tractions, and the tangent
    // is the stick stiffness mu R_N / slip on the free DOFs of each pushed end (the reaction's
    // coupling is zero there).
    const Fibres fibres = held_fibre(Vec3<double>::Zero(), Vec3<double>(1.0, 0.0, 0.8), 0.05);
    const std::array<std::array<double, 2>, 4> sides{{{1, -1}, {1, 1}, {-1, -1}, {-1, 1}}};
    int pushed = 0;
    for (const auto& side : sides) {
        CAPTURE(side[0]);
        CAPTURE(side[1]);
        const std::vector<bc::Hold> holds = ladder_holds(fibres, side);
        HeldModel model = ladder(fibres, holds, 1e-3);
        const Vector q0 = model.initial_guess();
        Vector q = q0;
        std::mt19937_64 g(11);
        std::uniform_real_distribution<double> u(-0.02, 0.02);
        for (Index i = 0; i < q.size(); ++i) {
            q[i] += u(g);
        }
        for (const bc::Hold& h : holds) {
            for (Index a = 0; a < 3; ++a) {
                if (const Index r = model.dofs().reduced(h.node + a); r >= 0) {
                    q[r] = q0[r];
                }
            }
        }
        model.assemble(q, 0.0, true);
        const Eigen::MatrixXd k = model.matrix();
        const Eigen::MatrixXd kfd = test::model_tangent_fd(model, q, 0.0, 1e-7);
        CHECK((kfd - k).norm() <= 1e-6 * k.norm());
        const auto& fr = model.term<Friction>();
        for (std::size_t h = 0; h < 2; ++h) {
            const auto [normal, traction] = fr.last_force(h);
            CHECK(traction.norm() == 0.0);
            pushed += normal > 0 ? 1 : 0;
        }
    }
    CHECK(pushed == 4);
}

/// A column along z from (0, 0, 0) to (0, 0, 1) between the plates z = 0 and z = 1, its
/// ends held on them with friction mu: pressed by the top plate (down by 1e-3 over lambda in
/// [0, 0.2]), then dragged along x by its middle node (held in x and y, its section vectors
/// fixed) over 0.05, 50 reversible slips.
struct DraggedColumn {
    Fibres fibres = held_fibre(Vec3<double>::Zero(), Vec3<double>::UnitZ(), 0.05);
    Vector ref = fibres.reference();
    Index mid_x = fibres.dof(0, 4, 0);

    HeldModel model(double mu) const {
        assembly::DofMap dofs(fibres.dofs());
        bc::fix_components(dofs, fibres, ref, 0, 0, {bc::z});
        const Index top = fibres.dof(0, 8, 2);
        dofs.fix_motion(
            top, [z = ref[top]](double l) { return z - 1e-3 * std::min(1.0, l / 0.2); });
        dofs.fix_motion(mid_x, [](double l) { return 0.05 * std::max(0.0, (l - 0.2) / 0.8); });
        bc::fix_components(dofs, fibres, ref, 0, 4, {bc::y, 3, 4, 5, 6, 7, 8});
        const std::vector<bc::Hold> holds{
            {fibres.dof(0, 0, 0), 2, 1.0}, {fibres.dof(0, 8, 0), 2, -1.0}};
        return HeldModel(
            std::move(dofs), ref, fibres,
            Friction(holds, contact::RegularizedCoulomb(mu, 1e-3), ref));
    }
};

TEST_CASE("HeldEndFriction: a column pressed between two plates and dragged along them takes "
          "mu times the plates' normal forces, and the work is the dissipation") {
    const DraggedColumn col;
    for (const double mu : {0.0, 0.2}) {
        CAPTURE(mu);
        HeldModel model = col.model(mu);
        Vector q = model.initial_guess();
        solver::Factorization<solver::Lu> lin;
        solver::SteppingOptions so;
        so.initial_step = 0.05;
        so.max_step = 0.05;
        solver::NewtonOptions no;
        no.residual_tolerance = 1e-11;
        // The work of the supports that move (the middle node along x, the top plate), by
        // the trapezoidal rule over the increments.
        const std::array<Index, 2> moving{col.mid_x, col.fibres.dof(0, 8, 2)};
        double work = 0;
        std::array<double, 2> force_before{0, 0};
        std::array<double, 2> x_before{col.ref[moving[0]], col.ref[moving[1]]};
        int most_iterations = 0;
        const auto rep = solver::solve_incremental(
            model, q, 0.0, lin, so, no, [&](const solver::IncrementRecord& rec, const Vector& x) {
                const Vector& r = model.full_residual(x, rec.lambda);
                Vector full;
                model.expand(x, rec.lambda, full);
                for (std::size_t k = 0; k < 2; ++k) {
                    const auto i = moving[k];
                    work += 0.5 * (r[i] + force_before[k]) * (full[i] - x_before[k]);
                    force_before[k] = r[i];
                    x_before[k] = full[i];
                }
                most_iterations = std::max(most_iterations, rec.iterations);
            });
        REQUIRE(rep.completed);
        const Vector& r = model.full_residual(q, 1.0);
        const auto& fr = model.term<Friction>();
        const double nb = std::abs(r[col.fibres.dof(0, 0, 2)]);
        const double nt = std::abs(r[col.fibres.dof(0, 8, 2)]);
        // The column's axial force: E A times the strain, within the section's own response.
        const double ea = std::numbers::pi * 0.05 * 0.05;
        CHECK(nb == doctest::Approx(ea * 1e-3).epsilon(0.02));
        CHECK(nt == doctest::Approx(nb).epsilon(1e-6));
        const double drag = r[col.mid_x];
        if (mu == 0) {
            CHECK(std::abs(drag) <= 1e-12 * nb);
            CHECK(fr.friction_dissipation() == 0.0);
        } else {
            // Both ends sliding: the drag is mu (N_bottom + N_top).
            CHECK(drag == doctest::Approx(mu * (nb + nt)).epsilon(1e-8));
            for (std::size_t h = 0; h < 2; ++h) {
                CHECK(
                    fr.last_force(h).second.norm()
                    == doctest::Approx(mu * fr.last_force(h).first).epsilon(1e-12));
            }
            // The supports' work goes into the column's elastic energy and the dissipation, up
            // to what the reversible slips hold (at most mu N slip / 2 per end) and the
            // trapezoidal rule.
            CHECK(fr.friction_dissipation() > 0);
            Vector full;
            model.expand(q, 1.0, full);
            const double stored = model.term<Fibres>().energy(full, 1.0);
            const double held = mu * (nb + nt) * 1e-3 / 2;
            CHECK(std::abs(work - stored - fr.friction_dissipation()) <= held + 1e-3 * work);
            CHECK(
                fr.friction_dissipation() == doctest::Approx(mu * (nb + nt) * 0.05).epsilon(0.05));
        }
        // The exact tangent: Newton converges in a few iterations per increment.
        CHECK(most_iterations <= 6);
    }
}

TEST_CASE("HeldEndFriction: the saved state restores the same forces") {
    const DraggedColumn col;
    HeldModel model = col.model(0.2);
    Vector q = model.initial_guess();
    solver::Factorization<solver::Lu> lin;
    solver::SteppingOptions so;
    so.lambda_end = 0.5;
    so.initial_step = 0.05;
    so.max_step = 0.05;
    const auto rep =
        solver::solve_incremental(model, q, 0.0, lin, so, {}, [](const auto&, const auto&) {});
    REQUIRE(rep.completed);
    HeldModel other = col.model(0.2);
    const auto [saved, restored] = test::restored_residuals<Friction>(model, other, q, 0.6);
    CHECK((saved - restored).norm() == 0.0);
    CHECK(
        other.term<Friction>().friction_dissipation()
        == model.term<Friction>().friction_dissipation());
}

TEST_CASE("HeldEndFriction: refuses a hold that is no node, no axis or no prescribed DOF") {
    const DraggedColumn col;
    const contact::RegularizedCoulomb law(0.2, 1e-3);
    CHECK_THROWS_WITH_AS(
        Friction({{0, 3}}, law, col.ref), doctest::Contains("axis of hold = 3"), InvalidArgument);
    CHECK_THROWS_WITH_AS(
        Friction({{0, 2, 0.5}}, law, col.ref), doctest::Contains("inward sign of hold = 0.5"),
        InvalidArgument);
    CHECK_THROWS_WITH_AS(
        Friction({{4, 2}}, law, col.ref), doctest::Contains("node of hold = 4"), InvalidArgument);
    assembly::DofMap dofs(col.fibres.dofs());
    assembly::SparseSystem sys;
    sys.reset(dofs);
    Friction free_end({{0, 2}}, law, col.ref);
    CHECK_THROWS_WITH_AS(free_end.declare(sys), doctest::Contains("held DOF = 2"), InvalidArgument);
    CHECK_THROWS_WITH_AS(
        sys.reaction(2), doctest::Contains("reaction of DOF = 2"), InvalidArgument);
}

TEST_SUITE_END();

} // namespace TANGLE_TEST_UNIT
