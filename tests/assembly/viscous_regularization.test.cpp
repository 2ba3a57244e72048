// The viscous regularisation term: the backward-Euler recurrence of springs with dashpots
// (exact, through the library's DOF map, ties and load stepping), the work it dissipates, the
// prescribed DOFs left out, the reference motion, and the static equilibrium of a cantilever in
// large deflection recovered as the coefficient goes to zero (error linear in it).
#include <tangle/assembly/elastic_fibres.hpp>
#include <tangle/assembly/model.hpp>
#include <tangle/assembly/viscous_regularization.hpp>
#include <tangle/bc/loads.hpp>
#include <tangle/bc/supports.hpp>
#include <tangle/beam/fibre.hpp>
#include <tangle/solver/load_stepping.hpp>

#include <doctest/doctest.h>

#include <array>
#include <cmath>
#include <numbers>
#include <vector>

// The unity build puts several test files in one translation unit: each file's names stay in
// its own namespace.
namespace TANGLE_TEST_UNIT {

using namespace tangle;
using assembly::ViscousRegularization;

namespace {

// Linear springs to the origin on every full DOF: r_i = k_i q_i.
class Springs {
  public:
    explicit Springs(Vector k) : m_k(std::move(k)) {}
    void declare(assembly::SparseSystem& sys) {
        m_blocks.clear();
        for (Index i = 0; i < m_k.size(); ++i) {
            const std::array<Index, 1> d{i};
            m_blocks.push_back(sys.add_block(d));
        }
    }
    void add_to(const Vector& q, double /*lambda*/, assembly::SparseSystem& sys) const {
        for (Index i = 0; i < m_k.size(); ++i) {
            Eigen::Matrix<double, 1, 1> f;
            Eigen::Matrix<double, 1, 1> k;
            f[0] = m_k[i] * q[i];
            k(0, 0) = m_k[i];
            sys.add(m_blocks[static_cast<std::size_t>(i)], f, k);
        }
    }
    double energy(const Vector& q, double /*lambda*/) const {
        return 0.5 * q.dot(m_k.cwiseProduct(q));
    }

  private:
    Vector m_k;
    std::vector<assembly::BlockId> m_blocks;
};

} // namespace

TEST_SUITE_BEGIN("assembly");

TEST_CASE("ViscousRegularization: springs with dashpots follow the backward-Euler recurrence, "
          "through ties and load stepping, and the dissipated work is its sum") {
    // Full DOFs: 0 prescribed (q0 = lambda), 1 tied to 2 (q1 = q2 + 0.5), 3 free.
    assembly::DofMap dofs(4);
    dofs.fix(0, 0.0, 1.0);
    dofs.tie(1, 2, 0.5);
    const Vector k = Vector::LinSpaced(4, 1.0, 4.0); // 1, 2, 3, 4
    Vector mass(4);
    mass << 2.0, 3.0, 5.0, 7.0;
    const double coefficient = 0.7;
    const double time_scale = 2.0;
    const double fu = 3.0;
    const double fv = -2.0;
    bc::NodalLoads loads;
    loads.add(2, fu);
    loads.add(3, fv);
    assembly::Model<Springs, bc::NodalLoads, ViscousRegularization> model(
        std::move(dofs), Vector::Zero(4), Springs(k), loads,
        ViscousRegularization(mass, coefficient, time_scale));
    solver::Factorization<solver::Ldlt> lin;
    solver::SteppingOptions so;
    so.initial_step = 0.125;
    so.max_step = 0.125;
    so.growth = 1.0;
    Vector q = model.initial_guess();
    // Reduced unknowns u = q2 (also carries q1) and v = q3; a = c m / dt on each.
    const Index iu = model.dofs().reduced(2);
    const Index iv = model.dofs().reduced(3);
    double u = 0;
    double v = 0;
    double lambda_n = 0;
    double work = 0;
    double worst = 0;
    int increments = 0;
    auto rep = solver::solve_incremental(
        model, q, 0.0, lin, so, solver::NewtonOptions{},
        [&](const solver::IncrementRecord& rec, const Vector& qr) {
            const double dt = time_scale * (rec.lambda - lambda_n);
            const double au = coefficient * (mass[1] + mass[2]) / dt;
            const double av = coefficient * mass[3] / dt;
            // k1 (u + 0.5) + k2 u + au (u - u_n) = lambda fu; k3 v + av (v - v_n) = lambda fv.
            const double u1 = (au * u + rec.lambda * fu - 0.5 * k[1]) / (au + k[1] + k[2]);
            const double v1 = (av * v + rec.lambda * fv) / (av + k[3]);
            work += au * (u1 - u) * (u1 - u) + av * (v1 - v) * (v1 - v);
            worst = std::max({worst, std::abs(qr[iu] - u1), std::abs(qr[iv] - v1)});
            u = u1;
            v = v1;
            lambda_n = rec.lambda;
            ++increments;
            // The reaction at the prescribed DOF is the spring's.
            CHECK(model.full_residual(qr, rec.lambda)[0] == doctest::Approx(k[0] * rec.lambda));
        });
    REQUIRE(rep.completed);
    CHECK(increments == 8);
    MESSAGE("largest difference from the recurrence: ", worst);
    CHECK(worst <= 1e-12);
    const double w = model.term<ViscousRegularization>().dissipated_work();
    CHECK(w > 0);
    CHECK(w == doctest::Approx(work).epsilon(1e-10));
    // The dashpots lag behind the static solution, which they approach as they relax.
    const double u_static = (fu - 0.5 * k[1]) / (k[1] + k[2]);
    CHECK(std::abs(u - u_static) > 1e-3);
    // Committed at a far earlier pseudo-time, the dashpots are slack: the static solution.
    for (int i = 0; i < 3; ++i) {
        Vector full;
        model.expand(q, 1.0, full);
        model.term<ViscousRegularization>().commit(full, 1.0 - 1e6);
        REQUIRE(solver::newton_solve(model, q, 1.0, lin).converged);
    }
    CHECK(q[iu] == doctest::Approx(u_static).epsilon(1e-10));
}

TEST_CASE("ViscousRegularization: resists the motion relative to its reference motion, not "
          "that of a prescribed DOF, its tangent is the derivative of its forces") {
    assembly::DofMap dofs(4);
    dofs.fix(3, 0.0, 1.0); // q3 = lambda, damped if it were free
    Vector mass(4);
    mass << 1.0, 2.0, 0.0, 4.0; // the third DOF is not damped
    const double ratio = 0.8;
    auto shrink = [ratio](const Vector& qn, double, double, Vector& qref) { qref = ratio * qn; };
    assembly::Model<ViscousRegularization> model(
        std::move(dofs), Vector::Zero(4), ViscousRegularization(mass, 0.5, 1.0, shrink));
    Vector qn(3);
    qn << 1.0, -2.0, 3.0;
    // Inactive before a first commit.
    model.assemble(qn, 0.25, true);
    CHECK(model.residual().norm() == 0.0);
    // No viscous force on the prescribed DOF, which moves by 0.25 from lambda = 0 to 0.25.
    {
        Vector full;
        model.expand(qn, 0.0, full);
        model.term<ViscousRegularization>().commit(full, 0.0);
        Vector q = qn;
        q[0] += 0.1;
        const Vector& f = model.term_residual<ViscousRegularization>(q, 0.25);
        CHECK(f[3] == 0.0);
        CHECK(f[0] == doctest::Approx(0.5 * 1.0 * (q[0] - ratio * qn[0]) / 0.25));
    }
    // Following the reference motion costs nothing.
    const Vector qref = ratio * qn;
    model.assemble(qref, 0.25, true);
    CHECK(model.residual().norm() <= 1e-15);
    // Forces c m (q - qref) / dt, tangent c m / dt, checked by finite differences.
    Vector q = qref + Vector::Constant(3, 0.1);
    model.assemble(q, 0.25, true);
    const Vector r = model.residual();
    CHECK(r[0] == doctest::Approx(0.5 * 1.0 * 0.1 / 0.25));
    CHECK(r[1] == doctest::Approx(0.5 * 2.0 * 0.1 / 0.25));
    CHECK(r[2] == 0.0);
    const Eigen::MatrixXd kt = Eigen::MatrixXd(model.matrix());
    const double h = 1e-6;
    for (Index j = 0; j < 3; ++j) {
        Vector qp = q;
        qp[j] += h;
        model.assemble(qp, 0.25, false);
        const Vector rp = model.residual();
        CHECK(((rp - r) / h - kt.col(j)).norm() <= 1e-8 * kt.col(j).norm() + 1e-12);
    }
    // No work at lambda_n (dt = 0): the term is off.
    CHECK(model.term<ViscousRegularization>().increment_work(q, 0.0) == 0.0);
}

TEST_CASE("ViscousRegularization: a cantilever in large deflection recovers its static "
          "equilibrium as the coefficient goes to zero, the error linear in it") {
    using Element = beam::QuadraticBeam;
    const beam::TwoLawKirchhoff<double> mat(1.0, 0.3);
    const double r = 0.01;
    const double ei = std::numbers::pi * std::pow(r, 4) / 4;
    auto solve = [&](double coefficient) {
        auto fibre = beam::make_straight_fibre<Element>(
            Vec3<double>::Zero(), Vec3<double>(1, 0, 0), 8, r, mat, Vec3<double>::UnitY());
        assembly::ElasticFibres<Element> fibres({std::move(fibre)});
        const Vector ref = fibres.reference();
        assembly::DofMap dofs(fibres.dofs());
        bc::clamp(dofs, fibres, ref, 0, 0);
        bc::NodalLoads loads;
        const int tip = fibres.fibre(0).nodes() - 1;
        const Index tip_y = fibres.dof(0, tip, 1);
        loads.add(tip_y, 2.0 * ei);
        ViscousRegularization viscous(fibres.lumped_mass(), coefficient);
        assembly::Model<assembly::ElasticFibres<Element>, bc::NodalLoads, ViscousRegularization>
            model(std::move(dofs), ref, fibres, loads, std::move(viscous));
        Vector q = model.initial_guess();
        solver::Factorization<solver::Ldlt> lin;
        solver::SteppingOptions so;
        so.initial_step = 0.1;
        so.max_step = 0.1;
        so.growth = 1.0;
        const auto rep = solver::solve_incremental(
            model, q, 0.0, lin, so, solver::NewtonOptions{}, [](const auto&, const auto&) {});
        REQUIRE(rep.completed);
        Vector full;
        model.expand(q, 1.0, full);
        return std::pair{full[tip_y], model.term<ViscousRegularization>().dissipated_work()};
    };
    const auto [v0, w0] = solve(0.0);
    CHECK(w0 == 0.0);
    // Elastica at lambda = 2: v / L = 0.49346 (Mattiasson 1981).
    CHECK(v0 == doctest::Approx(0.49346).epsilon(3e-3));
    // Coefficients small against EI / L^4 (7.9e-9 E here) times the steps: the lag is linear.
    const auto [v1, w1] = solve(1e-10);
    const auto [v2, w2] = solve(1e-11);
    const double e1 = v0 - v1;
    const double e2 = v0 - v2;
    MESSAGE(
        "tip lag: ", e1, " at c = 1e-10, ", e2, " at c = 1e-11; dissipated work ", w1, ", ", w2);
    CHECK(e1 > 0); // the dashpots hold the tip back
    CHECK(e2 > 0);
    CHECK(e1 / e2 == doctest::Approx(10.0).epsilon(0.05));
    CHECK(w1 / w2 == doctest::Approx(10.0).epsilon(0.05));
}

TEST_CASE("ViscousRegularization: bad input is refused, naming the value") {
    CHECK_THROWS_WITH_AS(
        ViscousRegularization(Vector::Ones(2), -1.0), doctest::Contains("coefficient"),
        InvalidArgument);
    CHECK_THROWS_WITH_AS(
        ViscousRegularization(Vector::Ones(2), 1.0, 0.0), doctest::Contains("time scale"),
        InvalidArgument);
    Vector m = Vector::Ones(3);
    m[1] = std::nan("");
    CHECK_THROWS_WITH_AS(
        ViscousRegularization(m, 1.0), doctest::Contains("mass of DOF 1"), InvalidArgument);
    m[1] = -1;
    CHECK_THROWS_AS(ViscousRegularization(m, 1.0), InvalidArgument);
}

TEST_SUITE_END();

} // namespace TANGLE_TEST_UNIT
