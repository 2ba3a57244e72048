// Loop A of the contact loop with scripted contact sets: a unit spring pulls the unknown x
// towards a rest position that each refresh of the "contact elements" replaces by the next one of
// a script. With the rest positions converging, loop A settles; with two positions alternating
// (a period-2 cycle of contact sets), it never does and the increment fails, named.
#include <tangle/assembly/model.hpp>
#include <tangle/solver/contact_loop.hpp>

#include <doctest/doctest.h>

#include <array>
#include <cmath>
#include <cstddef>
#include <functional>
#include <string>
#include <utility>
#include <vector>

// The unity build puts several test files in one translation unit: each file's names stay in
// its own namespace.
namespace TANGLE_TEST_UNIT {

using namespace tangle;

namespace {

// Energy 1/2 (x - rest)^2 on full DOF 0; refresh_elements() moves rest to script(k) at its
// k-th call (k = 1, 2, ...), the rest position of the k-th contact set.
class ScriptedSet {
  public:
    static constexpr assembly::Roles roles =
        assembly::Role::contact_levels | assembly::Role::force_scale;

    explicit ScriptedSet(std::function<double(int)> script) : m_script(std::move(script)) {}
    void declare(assembly::SparseSystem& sys) {
        const std::array<Index, 1> d{0};
        m_block = sys.add_block(d);
    }
    void add_to(const Vector& q, double /*lambda*/, assembly::SparseSystem& sys) const {
        Eigen::Matrix<double, 1, 1> f;
        Eigen::Matrix<double, 1, 1> k;
        f << q[0] - m_rest;
        k << 1.0;
        sys.add(m_block, f, k);
    }
    double energy(const Vector& q, double /*lambda*/) const {
        return 0.5 * (q[0] - m_rest) * (q[0] - m_rest);
    }
    void refresh_elements(const Vector& /*q*/, double /*lambda*/) { m_rest = m_script(++m_sets); }
    double refresh_normals(const Vector& /*q*/, double /*lambda*/) { return 0.0; }
    int adapt_penalty(const Vector& /*q*/, double /*lambda*/) { return 0; }
    double force_scale() const { return 1.0; }
    int sets() const { return m_sets; }

  private:
    std::function<double(int)> m_script;
    double m_rest = 0;
    int m_sets = 0;
    assembly::BlockId m_block{};
};

static_assert(solver::ContactLevels<ScriptedSet>);

struct LoopRun {
    solver::NewtonReport report;
    double x = 0; // the converged unknown
    int sets = 0; // refreshes of the contact elements, the first detection included
};

// One increment of the contact loop on a scripted set.
LoopRun run_loop(std::function<double(int)> script) {
    assembly::Model<ScriptedSet> model(
        assembly::DofMap(1), Vector::Zero(1), ScriptedSet(std::move(script)));
    Vector q = Vector::Zero(1);
    solver::Factorization<solver::Lu> lin;
    solver::NewtonOptions no;
    no.force_scale = 1.0;
    solver::ContactLoopOptions loop;
    loop.tolerance = 1e-6;
    LoopRun run;
    run.report = solver::solve_contact_step(model, q, 1.0, lin, no, loop);
    run.x = q[0];
    run.sets = model.term<ScriptedSet>().sets();
    return run;
}

// Rest positions 1 + 0.1^k: the residual with new elements after set a is 0.9 x 0.1^a.
double converging(int k) { return 1.0 + std::pow(0.1, k); }
// Two sets alternating: the residual with new elements is 1 for ever.
double alternating(int k) { return k % 2 == 0 ? 1.0 : 0.0; }

} // namespace

TEST_SUITE_BEGIN("solver");

TEST_CASE("Contact loop A: settling contact sets converge when the residual with new elements is "
          "within the tolerance, a cycle of two sets spends the budget and fails, named") {
    const LoopRun settle = run_loop(converging);
    REQUIRE(settle.report.converged);
    CHECK(settle.report.failure == solver::Failure::none);
    // 0.9 x 0.1^a within the tolerance, 1e-6 x the force scale 1.1 (the first set's
    // out-of-balance), first at a = 6.
    CHECK(settle.report.contact_sets == 6);
    CHECK(settle.sets == 7); // the first detection and six refreshes
    CHECK(settle.x == doctest::Approx(converging(6)).epsilon(1e-9));
    const LoopRun cycle = run_loop(alternating);
    CHECK_FALSE(cycle.report.converged);
    CHECK(cycle.report.failure == solver::Failure::elements_unsettled);
    CHECK(cycle.report.contact_sets == 10);
    CHECK(cycle.report.message.find("did not settle in 10 updates") != std::string::npos);
}

TEST_SUITE_END();

} // namespace TANGLE_TEST_UNIT
