// Loop A of the contact loop with scripted contact sets: a unit spring pulls the unknown x
// towards a rest position that each refresh of the "contact elements" replaces by the next one of
// a script. With the rest positions converging, loop A settles; with two positions alternating
// (a period-2 cycle of contact sets), it never does, and the stagnation rule gives up early.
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
static_assert(!solver::BlendableLevels<ScriptedSet>);

// The same with blending: energy sum_i w_i / 2 (x - rest_i)^2 over the set's "elements";
// blend_previous_elements() makes the set the union of the last two at half weights.
class BlendableScriptedSet {
  public:
    explicit BlendableScriptedSet(std::function<double(int)> script)
        : m_script(std::move(script)) {}
    void declare(assembly::SparseSystem& sys) {
        const std::array<Index, 1> d{0};
        m_block = sys.add_block(d);
    }
    void add_to(const Vector& q, double /*lambda*/, assembly::SparseSystem& sys) const {
        Eigen::Matrix<double, 1, 1> f;
        Eigen::Matrix<double, 1, 1> k;
        f << 0.0;
        k << 0.0;
        for (const auto& [w, rest] : m_set) {
            f[0] += w * (q[0] - rest);
            k(0, 0) += w;
        }
        sys.add(m_block, f, k);
    }
    double energy(const Vector& q, double /*lambda*/) const {
        double e = 0;
        for (const auto& [w, rest] : m_set) {
            e += 0.5 * w * (q[0] - rest) * (q[0] - rest);
        }
        return e;
    }
    void refresh_elements(const Vector& /*q*/, double /*lambda*/) {
        m_before = m_set;
        m_set = {{1.0, m_script(++m_sets)}};
    }
    double refresh_normals(const Vector& /*q*/, double /*lambda*/) { return 0.0; }
    int adapt_penalty(const Vector& /*q*/, double /*lambda*/) { return 0; }
    double force_scale() const { return 1.0; }
    std::size_t blend_previous_elements() {
        if (m_before.empty() || m_set.size() != 1) {
            return 0;
        }
        m_set = {{0.5, m_set[0].second}, {0.5, m_before[0].second}};
        m_before.clear();
        ++m_blends;
        return m_set.size();
    }
    int sets() const { return m_sets; }
    int blends() const { return m_blends; }

  private:
    std::function<double(int)> m_script;
    std::vector<std::pair<double, double>> m_set, m_before;
    int m_sets = 0;
    int m_blends = 0;
    assembly::BlockId m_block{};
};

static_assert(solver::BlendableLevels<BlendableScriptedSet>);

struct LoopRun {
    solver::NewtonReport report;
    double x = 0;   // the converged unknown
    int sets = 0;   // refreshes of the contact elements, the first detection included
    int blends = 0; // blend_previous_elements() calls that blended (blendable sets only)
};

// One increment of the contact loop on a scripted set (ScriptedSet or BlendableScriptedSet).
template<class Set>
LoopRun run_set(std::function<double(int)> script, int stagnant_sets, bool blend) {
    assembly::Model<Set> model(assembly::DofMap(1), Vector::Zero(1), Set(std::move(script)));
    Vector q = Vector::Zero(1);
    solver::Factorization<solver::Lu> lin;
    solver::NewtonOptions no;
    no.force_scale = 1.0;
    solver::ContactLoopOptions loop;
    loop.tolerance = 1e-6;
    loop.stagnant_sets = stagnant_sets;
    loop.blend_cycles = blend;
    LoopRun run;
    run.report = solver::solve_contact_step(model, q, 1.0, lin, no, loop);
    run.x = q[0];
    run.sets = model.template term<Set>().sets();
    if constexpr (requires { model.template term<Set>().blends(); }) {
        run.blends = model.template term<Set>().blends();
    }
    return run;
}

LoopRun run_loop(std::function<double(int)> script, int stagnant_sets, bool blend = false) {
    return run_set<ScriptedSet>(std::move(script), stagnant_sets, blend);
}

// Rest positions 1 + 0.1^k: the residual with new elements after set a is 0.9 x 0.1^a.
double converging(int k) { return 1.0 + std::pow(0.1, k); }
// Two sets alternating: the residual with new elements is 1 for ever.
double alternating(int k) { return k % 2 == 0 ? 1.0 : 0.0; }
// Progress, but slow: a residual 0.85^k, halved only every 4.3 sets.
double slow(int k) { return 1.0 + std::pow(0.85, k); }

LoopRun run_blending(std::function<double(int)> script, int stagnant_sets, bool blend) {
    return run_set<BlendableScriptedSet>(std::move(script), stagnant_sets, blend);
}

} // namespace

TEST_SUITE_BEGIN("solver");

TEST_CASE("Contact loop A with blend_cycles: a period-2 cycle ends on the union of its two sets "
          "at half weights, solved and accepted; sets that settle are never blended") {
    SUBCASE("a cycle given up by the stagnation rule: the mean of the two rest positions") {
        for (const int w : {2, 4}) {
            const LoopRun run = run_blending(alternating, w, true);
            INFO("stagnant_sets = ", w, ": ", run.report.message);
            REQUIRE(run.report.converged);
            CHECK(run.report.blended_sets == 1);
            CHECK(run.blends == 1);
            // The first detection and w + 1 sets before the rule, then one solve of the union
            // and no new detection after it.
            CHECK(run.sets == w + 2);
            CHECK(run.report.contact_sets == w + 2);
            CHECK(run.x == doctest::Approx(0.5).epsilon(1e-9));
            CHECK(run.report.residual <= 1e-7);
        }
    }
    SUBCASE("without the stagnation rule, at the end of the budget") {
        const LoopRun run = run_blending(alternating, 0, true);
        REQUIRE(run.report.converged);
        CHECK(run.report.blended_sets == 1);
        CHECK(run.sets == 11);
        CHECK(run.report.contact_sets == 11);
        CHECK(run.x == doctest::Approx(0.5).epsilon(1e-9));
    }
    SUBCASE("off, the cycle fails as before; settling sets are not blended") {
        const LoopRun off = run_blending(alternating, 4, false);
        CHECK_FALSE(off.report.converged);
        CHECK(off.blends == 0);
        CHECK(off.report.message.find("cycle") != std::string::npos);
        const LoopRun settle = run_blending(converging, 4, true);
        REQUIRE(settle.report.converged);
        CHECK(settle.blends == 0);
        CHECK(settle.report.blended_sets == 0);
        CHECK(settle.report.contact_sets == 6);
        CHECK(settle.x == doctest::Approx(converging(6)).epsilon(1e-9));
    }
    SUBCASE("a term that cannot blend (no earlier set) fails the increment as before") {
        // The plain scripted set has no blend_previous_elements(): the rule gives up.
        const LoopRun plain = run_loop(alternating, 3, true);
        CHECK_FALSE(plain.report.converged);
        CHECK(plain.report.blended_sets == 0);
    }
}

TEST_CASE("Contact loop A: a cycle of two contact sets is given up after stagnant_sets sets "
          "without progress; sets that settle, even slowly, are not") {
    SUBCASE("settling sets converge, with or without the rule, after the same sets") {
        const LoopRun plain = run_loop(converging, 0);
        const LoopRun ruled = run_loop(converging, 3);
        CHECK(plain.report.converged);
        CHECK(ruled.report.converged);
        // 0.9 x 0.1^a within the tolerance, 1e-6 x the force scale 1.1 (the first set's
        // out-of-balance), first at a = 6.
        CHECK(plain.report.contact_sets == 6);
        CHECK(ruled.report.contact_sets == 6);
    }
    SUBCASE("a period-2 cycle spends the whole budget without the rule, stagnant_sets + 1 "
            "sets with it") {
        const LoopRun plain = run_loop(alternating, 0);
        CHECK_FALSE(plain.report.converged);
        CHECK(plain.report.contact_sets == 10);
        CHECK(plain.report.message.find("did not settle") != std::string::npos);
        for (const int w : {2, 3, 4}) {
            const LoopRun ruled = run_loop(alternating, w);
            INFO("stagnant_sets = ", w, ": ", ruled.report.message);
            CHECK_FALSE(ruled.report.converged);
            CHECK(ruled.report.contact_sets == w + 1);
            CHECK(ruled.report.message.find("cycle") != std::string::npos);
        }
    }
    SUBCASE("a slow but steady decrease (halved every 4.3 sets) is cut by a window of 4, not "
            "by one of 5") {
        // Window of w sets: the rule needs the residual halved within w sets of the best
        // before them; 0.85^4 = 0.52 misses it, 0.85^5 = 0.44 makes it.
        const LoopRun four = run_loop(slow, 4);
        const LoopRun five = run_loop(slow, 5);
        CHECK(four.report.contact_sets == 5);
        CHECK(five.report.contact_sets == 10);
        CHECK(five.report.message.find("did not settle") != std::string::npos);
    }
}

TEST_SUITE_END();

} // namespace TANGLE_TEST_UNIT
