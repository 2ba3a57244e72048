#include <tangle/solver/load_stepping.hpp>
#include <tangle/solver/newton.hpp>
#include <tangle/solver/symmetric_pattern_lu.hpp>

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <numbers>
#include <string>
#include <support/cantilever.hpp>
#include <utility>
#include <vector>

// The unity build puts several test files in one translation unit: each file's names stay in
// its own namespace.
namespace TANGLE_TEST_UNIT {

using namespace tangle;

TEST_SUITE_BEGIN("solver");

TEST_CASE("Newton: a cantilever without supports is a singular system, named as such") {
    const beam::TwoLawKirchhoff<double> mat(1.0, 0.3);
    auto model = test::make_cantilever<beam::QuadraticBeam>(1.0, 0.01, 4, mat, false);
    auto& fibres = model.term<assembly::ElasticFibres<beam::QuadraticBeam>>();
    model.term<bc::NodalLoads>().add(fibres.dof(0, 8, bc::y), 1e-9);
    Vector q = model.initial_guess();
    solver::Factorization<solver::Ldlt> lin;
    CHECK_THROWS_WITH_AS(
        solver::newton_solve(model, q, 1.0, lin), doctest::Contains("singular"), SingularSystem);
    // The load stepper stops cleanly at the last converged state instead of throwing.
    Vector q2 = model.initial_guess();
    auto rep = solver::solve_incremental(
        model, q2, 0.0, lin, solver::SteppingOptions{}, solver::NewtonOptions{},
        [](const auto&, const auto&) {});
    CHECK_FALSE(rep.completed);
    CHECK(rep.message.find("singular") != std::string::npos);
    CHECK((q2 - model.initial_guess()).norm() == doctest::Approx(0.0));
}

TEST_CASE_TEMPLATE(
    "Newton: SimplicialLDLT, SparseLU and SymmetricPatternLu give the same large-deflection "
    "solution",
    Linear,
    solver::Ldlt,
    solver::Lu,
    solver::SymmetricPatternLu) {
    const beam::TwoLawKirchhoff<double> mat(1.0, 0.3);
    const double r = 0.01;
    const double ei = std::numbers::pi * std::pow(r, 4) / 4;
    auto model = test::make_cantilever<beam::QuadraticBeam>(1.0, r, 8, mat);
    auto& fibres = model.term<assembly::ElasticFibres<beam::QuadraticBeam>>();
    const int tip = test::tip_node(model);
    model.term<bc::NodalLoads>().add(fibres.dof(0, tip, bc::y), 2.0 * ei);
    Vector q = model.initial_guess();
    solver::Factorization<Linear> lin;
    solver::SteppingOptions so;
    so.initial_step = 0.5;
    solver::NewtonOptions no;
    no.line_search = false;
    std::vector<int> iterations;
    auto rep =
        solver::solve_incremental(model, q, 0.0, lin, so, no, [&](const auto& rec, const auto&) {
            iterations.push_back(rec.iterations);
        });
    REQUIRE(rep.completed);
    CHECK(iterations.size() == rep.increments.size());
    Vector full;
    model.expand(q, 1.0, full);
    // Elastica at lambda = 2: v / L = 0.49346 (Mattiasson 1981).
    CHECK(full[fibres.dof(0, tip, bc::y)] == doctest::Approx(0.49346).epsilon(3e-3));
}

TEST_CASE("Newton's damped solve: K + mu diag|K| solved, the copy's values alone refreshed on "
          "the same pattern, a diagonal entry missing from K's pattern inserted") {
    auto sparse = [](const Eigen::MatrixXd& a) {
        solver::SparseMatrix m = a.sparseView();
        m.makeCompressed();
        return m;
    };
    auto damped_dense = [](Eigen::MatrixXd a, double mu) {
        for (Index i = 0; i < a.rows(); ++i) {
            a(i, i) += mu * std::abs(a(i, i));
        }
        return a;
    };
    const double mu = 0.1;
    solver::NewtonOptions opt;
    opt.damping = mu;
    const Vector r = Vector::LinSpaced(4, 1.0, 4.0);
    solver::Factorization<solver::Lu> lin;
    solver::detail::DampedTangent damped;
    Vector du;
    Eigen::MatrixXd a(4, 4);
    a << 4, 1, 0, 0, 1, 3, 1, 0, 0, 1, 5, 2, 0, 0, 2, 6;
    // Two iterates on one pattern (version 7), then a pattern without the entry (3, 3).
    for (const double scale : {1.0, 2.5}) {
        CAPTURE(scale);
        const Eigen::MatrixXd k = scale * a;
        REQUIRE(solver::detail::damped_solve(lin, sparse(k), mu, opt, 7, r, damped, du));
        const Vector expected = damped_dense(k, mu).lu().solve(-r);
        CHECK((du - expected).norm() <= 1e-12 * expected.norm());
        CHECK(damped.version == 7);
        CHECK(damped.matrix.nonZeros() == sparse(k).nonZeros());
    }
    Eigen::MatrixXd b = a;
    b(3, 3) = 0;
    REQUIRE(solver::detail::damped_solve(lin, sparse(b), mu, opt, 8, r, damped, du));
    const Vector expected = damped_dense(b, mu).lu().solve(-r);
    CHECK((du - expected).norm() <= 1e-12 * expected.norm());
    // The copy's pattern is not K's: the factorisation fingerprints it.
    CHECK(damped.version == 0);
    CHECK(damped.matrix.nonZeros() == sparse(b).nonZeros() + 1);
}

TEST_CASE("Newton: the Levenberg-Marquardt damping converges to the undamped equilibrium") {
    const beam::TwoLawKirchhoff<double> mat(1.0, 0.3);
    const double r = 0.01;
    const double ei = std::numbers::pi * std::pow(r, 4) / 4;
    auto model = test::make_cantilever<beam::QuadraticBeam>(1.0, r, 8, mat);
    auto& fibres = model.term<assembly::ElasticFibres<beam::QuadraticBeam>>();
    const int tip = test::tip_node(model);
    model.term<bc::NodalLoads>().add(fibres.dof(0, tip, bc::y), 0.3 * ei);
    solver::Factorization<solver::Ldlt> lin;
    Vector plain = model.initial_guess();
    const auto a = solver::newton_solve(model, plain, 1.0, lin);
    REQUIRE(a.converged);
    for (const double mu : {1e-3, 0.1, 1.0}) {
        CAPTURE(mu);
        solver::NewtonOptions no;
        no.damping = mu;
        no.max_iterations = 100;
        Vector damped = model.initial_guess();
        const auto b = solver::newton_solve(model, damped, 1.0, lin, no);
        REQUIRE(b.converged);
        MESSAGE(
            "damping ", mu, ": ", b.iterations, " iterations (plain Newton: ", a.iterations, ")");
        CHECK((damped - plain).norm() <= 1e-9 * plain.norm());
    }
}

namespace {

/// r(x) = x - 1 with a tangent of the wrong sign (-0.5 instead of 1): every Newton direction
/// points away from the root, and the residual grows along the whole step.
struct WrongTangent {
    Vector r = Vector::Zero(1);
    solver::SparseMatrix k{1, 1};
    Index size() const { return 1; }
    void assemble(const Vector& x, double /*lambda*/, bool /*matrix*/) {
        r[0] = x[0] - 1;
        k.coeffRef(0, 0) = -0.5;
    }
    const Vector& residual() const { return r; }
    const solver::SparseMatrix& matrix() const { return k; }
    void commit(const Vector& /*x*/, double /*lambda*/) {}
    void revert() {}
};

} // namespace

TEST_CASE("Newton: a damped step along which no length lowers |du . r| is not taken, and the "
          "damping grows until the step descends") {
    WrongTangent p;
    solver::Factorization<solver::Lu> lin;
    solver::NewtonOptions no;
    no.max_iterations = 200;
    Vector plain = Vector::Constant(1, 3.0);
    const auto a = solver::newton_solve(p, plain, 0.0, lin, no);
    CHECK_FALSE(a.converged);
    CHECK(a.failure == solver::Failure::diverged); // the steps run away from the root
    CHECK(a.rejected_steps == 0);
    CHECK(std::abs(plain[0] - 1) > 2.0); // taken steps went away from the root
    no.damping = 2e-3; // 2e-3, 2e-2, 0.2, 2: the damped tangent -0.5 + 0.5 mu turns positive
    Vector damped = Vector::Constant(1, 3.0);
    const auto b = solver::newton_solve(p, damped, 0.0, lin, no);
    MESSAGE(b.iterations, " iterations, ", b.rejected_steps, " steps rejected");
    REQUIRE(b.converged);
    CHECK(b.rejected_steps >= 3);
    CHECK(damped[0] == doctest::Approx(1.0).epsilon(1e-8));
}

TEST_CASE("Load stepping: a run stopped after some increments and continued from its "
          "SteppingState follows the uninterrupted increments exactly") {
    const beam::TwoLawKirchhoff<double> mat(1.0, 0.3);
    const double r = 0.01;
    const double ei = std::numbers::pi * std::pow(r, 4) / 4;
    auto model = test::make_cantilever<beam::QuadraticBeam>(1.0, r, 8, mat);
    auto& fibres = model.term<assembly::ElasticFibres<beam::QuadraticBeam>>();
    const int tip = test::tip_node(model);
    model.term<bc::NodalLoads>().add(fibres.dof(0, tip, bc::y), 3.0 * ei);
    solver::Factorization<solver::Ldlt> lin;
    solver::SteppingOptions so;
    so.initial_step = 0.05;
    so.growth = 1.3;
    auto step = [&](auto& p, Vector& x, double l) { return solver::newton_solve(p, x, l, lin); };
    std::vector<double> whole;
    Vector q_whole = model.initial_guess();
    const auto w = solver::solve_incremental_with(
        model, q_whole, 0.0, so, step,
        [&](const auto& rec, const auto&) { whole.push_back(rec.lambda); });
    REQUIRE(w.completed);
    REQUIRE(whole.size() >= 6);

    std::vector<double> sliced;
    Vector q = model.initial_guess();
    solver::SteppingState state;
    solver::SteppingOptions first = so;
    first.max_increments = 3;
    const auto a = solver::solve_incremental_with(
        model, q, 0.0, first, step,
        [&](const auto& rec, const auto&) { sliced.push_back(rec.lambda); }, state);
    CHECK_FALSE(a.completed);
    CHECK(state.increments == 3);
    state.commit_start = false;
    const auto b = solver::solve_incremental_with(
        model, q, a.lambda, so, step,
        [&](const auto& rec, const auto&) { sliced.push_back(rec.lambda); }, state);
    REQUIRE(b.completed);
    REQUIRE(sliced.size() == whole.size());
    for (std::size_t i = 0; i < whole.size(); ++i) {
        CHECK(sliced[i] == whole[i]);
    }
    CHECK((q - q_whole).norm() == 0.0);
}

TEST_CASE("Load stepping: a failed increment is cut and retried, then grows when easy") {
    const beam::TwoLawKirchhoff<double> mat(1.0, 0.3);
    const double r = 0.01;
    const double ei = std::numbers::pi * std::pow(r, 4) / 4;
    auto model = test::make_cantilever<beam::QuadraticBeam>(1.0, r, 8, mat);
    auto& fibres = model.term<assembly::ElasticFibres<beam::QuadraticBeam>>();
    model.term<bc::NodalLoads>().add(fibres.dof(0, test::tip_node(model), bc::y), 10.0 * ei);
    Vector q = model.initial_guess();
    solver::Factorization<solver::Ldlt> lin;
    solver::SteppingOptions so;
    so.initial_step = 1.0; // one step to lambda = 10 is too much for 4 Newton iterations
    solver::NewtonOptions no;
    no.max_iterations = 6;
    no.line_search = false;
    auto rep =
        solver::solve_incremental(model, q, 0.0, lin, so, no, [](const auto&, const auto&) {});
    REQUIRE(rep.completed);
    CHECK(rep.increments.front().cuts > 0);
    CHECK(rep.increments.front().step < 1.0);
}

namespace {

// A problem of one unknown x: residual r(x), tangent k(x).
class Scalar {
  public:
    Scalar(std::function<double(double)> r, std::function<double(double)> k)
        : m_rf(std::move(r)), m_kf(std::move(k)) {}
    Index size() const { return 1; }
    void assemble(const Vector& q, double /*lambda*/, bool matrix) {
        const double x = q[0];
        m_r.resize(1);
        m_r[0] = m_rf(x);
        ++assemblies;
        if (matrix) {
            m_k.resize(1, 1);
            m_k.insert(0, 0) = m_kf(x);
            m_k.makeCompressed();
        }
        assembled_at = x;
    }
    const Vector& residual() const { return m_r; }
    const solver::SparseMatrix& matrix() const { return m_k; }
    void commit(const Vector& /*q*/, double /*lambda*/) {}
    void revert() {}
    int assemblies = 0;
    double assembled_at = 0;

  private:
    std::function<double(double)> m_rf;
    std::function<double(double)> m_kf;
    Vector m_r;
    solver::SparseMatrix m_k;
};

} // namespace

namespace {

// r(x) = -f - eps x + kappa max(0, x - L)^2 (f = 1, eps = 1e-3, kappa = 1e-5, L = 5000): a
// force f driving x along a mode of negative stiffness -eps up to a wall at L. The root
// x = -f / eps = -1000 is an unstable equilibrium (a maximum of the energy); the stable one is on
// the wall, x = L + y with kappa y^2 - eps y - (f + eps L) = 0.
Scalar snap() {
    return {
        [](double x) {
            const double w = std::max(0.0, x - 5000);
            return -1 - 1e-3 * x + 1e-5 * w * w;
        },
        [](double x) { return -1e-3 + 2e-5 * std::max(0.0, x - 5000); }};
}

double snap_stable_root() {
    const double eps = 1e-3;
    const double kappa = 1e-5;
    const double y = (eps + std::sqrt(eps * eps + 4 * kappa * (1 + eps * 5000))) / (2 * kappa);
    return 5000 + y;
}

} // namespace

namespace {

// One unknown x driven along a path of the load: r(x, lambda) = x - path(lambda), admissible
// for x <= bound (an element inverts beyond). commit() keeps the converged x and the largest
// accepted one.
class ScalarPath {
  public:
    explicit ScalarPath(
        std::function<double(double)> path, double bound = std::numeric_limits<double>::infinity())
        : m_path(std::move(path)), m_bound(bound) {}
    Index size() const { return 1; }
    void assemble(const Vector& q, double lambda, bool matrix) {
        m_r.resize(1);
        m_r[0] = q[0] - m_path(lambda);
        if (matrix) {
            m_k.resize(1, 1);
            m_k.insert(0, 0) = 1.0;
            m_k.makeCompressed();
        }
    }
    const Vector& residual() const { return m_r; }
    const solver::SparseMatrix& matrix() const { return m_k; }
    void commit(const Vector& q, double /*lambda*/) {
        committed = q[0];
        max_accepted = std::max(max_accepted, q[0]);
    }
    void revert() {}
    std::string inadmissibility(const Vector& q, double /*lambda*/) const {
        return q[0] > m_bound + 1e-12 ? std::string("x beyond the stop") : std::string();
    }
    double committed = 0;
    double max_accepted = 0;

  private:
    std::function<double(double)> m_path;
    double m_bound;
    Vector m_r;
    solver::SparseMatrix m_k;
};

static_assert(solver::AdmissibleProblem<ScalarPath>);

// The load drives x to a stop: x = min(lambda, 1), admissible for x <= 1. The path ends on the
// boundary of admissibility at lambda = 1 and stays there.
ScalarPath stop() {
    return ScalarPath([](double lambda) { return std::min(lambda, 1.0); }, 1.0);
}

// The path jumps at lambda = 1: x = lambda below 1 and lambda + 10 from 1 on (a snap: any
// increment over lambda = 1 moves x by 10, whatever its length).
ScalarPath jump() {
    return ScalarPath([](double lambda) { return lambda < 1 ? lambda : lambda + 10; });
}

// Steps of h from lambda = 0 to 2, none below 1e-3.
solver::SteppingOptions steps_to_two(double h) {
    solver::SteppingOptions so;
    so.lambda_end = 2.0;
    so.initial_step = h;
    so.max_step = h;
    so.min_step = 1e-3;
    return so;
}

// Newton measuring the residual against a force scale of 1.
solver::NewtonOptions unit_force_scale() {
    solver::NewtonOptions no;
    no.force_scale = 1.0;
    return no;
}

} // namespace

TEST_CASE("Load stepping: where the secant extrapolation of the last two states inverts an "
          "element (a path that stops on the boundary of admissibility), the increment starts "
          "from the converged state") {
    ScalarPath p = stop();
    Vector q = Vector::Zero(1);
    solver::Factorization<solver::Lu> lin;
    const solver::SteppingOptions so = steps_to_two(0.25);
    const solver::NewtonOptions no = unit_force_scale();
    const auto rep =
        solver::solve_incremental(p, q, 0.0, lin, so, no, [](const auto&, const auto&) {});
    MESSAGE("stop: ", rep.increments.size(), " increments, ", rep.message);
    // The extrapolation from lambda = 1 puts x at 1 + h for every step h: without the fallback
    // every cut extrapolates past the stop and the run ends there.
    REQUIRE(rep.completed);
    CHECK(q[0] == doctest::Approx(1.0));
    CHECK(p.max_accepted <= 1 + 1e-12);
    for (const auto& inc : rep.increments) {
        CHECK(inc.cuts == 0);
    }
    CHECK(rep.increments.size() == 8);
}

// The jump() path stepped with `so`, the slide of each attempt the distance x moved from its
// converged state: the start of every attempt and the converged x it starts from, the records.
struct JumpRun {
    solver::SteppingReport rep;
    std::vector<solver::IncrementRecord> recs;
    std::vector<double> starts;
    std::vector<double> from;
    Vector q = Vector::Zero(1);

    explicit JumpRun(const solver::SteppingOptions& so) {
        ScalarPath p = jump();
        solver::Factorization<solver::Lu> lin;
        const solver::NewtonOptions no = unit_force_scale();
        const auto step = [&](ScalarPath& pr, Vector& x, double lambda) {
            starts.push_back(x[0]);
            from.push_back(pr.committed);
            solver::NewtonReport nr = solver::newton_solve(pr, x, lambda, lin, no);
            nr.contact_slide = std::abs(x[0] - pr.committed); // in units of 1
            return nr;
        };
        rep = solver::solve_incremental_with(
            p, q, 0.0, so, step, [&](const auto& rec, const auto&) { recs.push_back(rec); });
    }
    /// The record of the only snap (the end if none).
    auto snap() const {
        return std::find_if(recs.begin(), recs.end(), [](const auto& r) { return r.snap; });
    }
    /// The first attempt that starts from a state beyond the jump (0 if none).
    std::size_t first_after_jump() const {
        for (std::size_t i = 0; i < starts.size(); ++i) {
            if (from[i] > 10) {
                return i;
            }
        }
        return 0;
    }
};

TEST_CASE("Load stepping: after a snap (a slide that does not shrink with the step) the next "
          "increment starts from the converged state, not from the secant through the jump") {
    solver::SteppingOptions so = steps_to_two(0.3);
    so.max_slide = 1.0;
    const JumpRun run(so);
    REQUIRE(run.rep.completed);
    CHECK(run.q[0] == doctest::Approx(12.0));
    REQUIRE(run.rep.snaps == 1);
    const auto snap_at = run.snap();
    REQUIRE(snap_at != run.recs.end());
    // 0.9 to 1.2 slides by 10.3, redone with half the step: 1.05, slide 10.15, a snap.
    CHECK(snap_at->lambda == doctest::Approx(1.05));
    CHECK(snap_at->cuts == 1);
    CHECK(run.rep.discarded_iterations >= 1); // the attempt of a full step, cut and redone
    // Every attempt after the snap starts from the state after it, the next from the secant of
    // one smooth increment: x one step ahead, not ten.
    REQUIRE(run.starts.size() == run.from.size());
    const std::size_t after = run.first_after_jump();
    REQUIRE(after > 0);
    REQUIRE(after + 1 < run.starts.size());
    CHECK(run.starts[after] == doctest::Approx(run.from[after]));
    CHECK(run.starts[after + 1] - run.from[after + 1] > 0.1);
    CHECK(run.starts[after + 1] - run.from[after + 1] < 0.3);
    for (const auto& r : run.recs) {
        CHECK(r.cuts <= 1);
    }
}

TEST_CASE("Load stepping: a slide beyond the bound at a step that cannot be cut is a snap, "
          "accepted at once, and the next increment starts from the state after it") {
    // The step is the smallest: no attempt can be cut, the jump is taken by the first.
    solver::SteppingOptions so = steps_to_two(0.3);
    so.min_step = 0.3;
    so.max_slide = 1.0;
    const JumpRun run(so);
    REQUIRE(run.rep.completed);
    REQUIRE(run.rep.snaps == 1);
    const auto snap_at = run.snap();
    REQUIRE(snap_at != run.recs.end());
    CHECK(snap_at->lambda == doctest::Approx(1.2)); // 0.9 to 1.2 at once
    CHECK(snap_at->cuts == 0);
    CHECK(run.rep.discarded_iterations == 0);
    // The increment after the jump starts where the jump ended, not ten further on.
    const std::size_t after = run.first_after_jump();
    REQUIRE(after > 0);
    CHECK(run.starts[after] == doctest::Approx(run.from[after]));
}

TEST_CASE("Newton with damping follows a mode of negative stiffness to the stable equilibrium "
          "instead of jumping to the unstable one") {
    solver::Factorization<solver::Lu> lin;
    solver::NewtonOptions no;
    no.max_iterations = 60;
    no.force_scale = 1.0;
    {
        Scalar p = snap();
        Vector q = Vector::Zero(1);
        const auto rep = solver::newton_solve(p, q, 0.0, lin, no);
        REQUIRE(rep.converged);
        CHECK(q[0] == doctest::Approx(-1000.0)); // plain Newton: the energy's maximum
    }
    no.damping = 2e-3;
    Scalar p = snap();
    Vector q = Vector::Zero(1);
    const auto rep = solver::newton_solve(p, q, 0.0, lin, no);
    MESSAGE(
        "snap: ", rep.iterations, " iterations, ", rep.descent_steps, " descent steps, ",
        rep.rejected_steps, " rejected, x = ", q[0]);
    REQUIRE(rep.converged);
    CHECK(q[0] == doctest::Approx(snap_stable_root()).epsilon(1e-9));
    CHECK(rep.descent_steps >= 2);  // 0 -> 1000 -> 3000 along the mode
    CHECK(rep.rejected_steps >= 3); // the first steps climb until mu > 1 makes K + mu |K| > 0
}

TEST_CASE("Newton: max_travel shortens every step and stops the solve once the iterate has "
          "travelled that far, solves continued from where they stopped reach the equilibrium") {
    solver::Factorization<solver::Lu> lin;
    solver::NewtonOptions no;
    no.max_iterations = 60;
    no.force_scale = 1.0;
    no.damping = 2e-3;
    no.max_travel = 500;
    Scalar p = snap();
    Vector q = Vector::Zero(1);
    int solves = 0;
    solver::NewtonReport rep;
    double start = 0;
    do {
        start = q[0];
        rep = solver::newton_solve(p, q, 0.0, lin, no);
        ++solves;
        if (!rep.converged) {
            REQUIRE(rep.travelled);
            CHECK(rep.failure == solver::Failure::travelled);
            CHECK(std::string(solver::failure_name(rep.failure)) == "travelled");
            CHECK(std::abs(q[0] - start) > 500);
            CHECK(std::abs(q[0] - start) <= 1000); // at most two steps of 500 past the start
        }
    } while (!rep.converged && solves < 40);
    MESSAGE("travel 500: ", solves, " solves, x = ", q[0]);
    REQUIRE(rep.converged);
    CHECK_FALSE(rep.travelled);
    CHECK(q[0] == doctest::Approx(snap_stable_root()).epsilon(1e-9));
    CHECK(solves >= 6); // 5826 in solves of at most 1000
}

TEST_SUITE_END();

} // namespace TANGLE_TEST_UNIT
