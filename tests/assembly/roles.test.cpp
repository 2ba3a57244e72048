// The optional roles of assembly terms are declared, not detected: the model calls a term's
// commit(), revert() and prepare() only when it declares the role, and a role that is declared
// with the wrong signature, or whose functions are present but undeclared, is refused at compile
// time (tests/compile_fail/ shows the model's error on two such terms).
#include <tangle/assembly/concepts.hpp>
#include <tangle/assembly/dof_map.hpp>
#include <tangle/assembly/model.hpp>
#include <tangle/assembly/sparse_system.hpp>

#include <doctest/doctest.h>

#include <array>
#include <memory>

// The unity build puts several test files in one translation unit: each file's names stay in
// its own namespace.
namespace TANGLE_TEST_UNIT {

using namespace tangle;
using assembly::Role;

namespace {

// A spring to the origin on full DOF 0, with no optional role.
class Spring {
  public:
    void declare(assembly::SparseSystem& sys) {
        const std::array<Index, 1> d{0};
        m_block = sys.add_block(d);
    }
    void add_to(const Vector& q, double /*lambda*/, assembly::SparseSystem& sys) const {
        Eigen::Matrix<double, 1, 1> f;
        Eigen::Matrix<double, 1, 1> k;
        f[0] = q[0];
        k(0, 0) = 1;
        sys.add(m_block, f, k);
    }
    double energy(const Vector& q, double /*lambda*/) const { return 0.5 * q[0] * q[0]; }

  private:
    assembly::BlockId m_block{};
};

// Declared history with the functions it needs.
struct Fine {
    static constexpr assembly::Roles roles = Role::history;
    void commit(const Vector& /*q*/, double /*lambda*/) {}
    void revert() {}
};
// Declared history, but commit() lacks the load factor.
struct WrongSignature {
    static constexpr assembly::Roles roles = Role::history;
    void commit(const Vector& /*q*/) {}
    void revert() {}
};
// History functions with the right signatures, not declared.
struct Undeclared {
    void commit(const Vector& /*q*/, double /*lambda*/) {}
    void revert() {}
};
// A prepare() with a wrong signature, not declared: still named, still refused.
struct NamedOnly {
    void prepare(const Vector& /*q*/) {}
};
// Nothing optional.
struct Plain {};
// Declares contact motion, and has it.
struct Moving {
    static constexpr assembly::Roles roles = Role::contact_motion | Role::force_scale;
    double force_scale() const { return 1; }
};

// A unit spring between full DOF 0 and a DOF that can change (a contact element's pair): a
// term whose pattern changes.
class Link {
  public:
    static constexpr assembly::Roles roles = Role::dynamic_pattern;
    void declare(assembly::SparseSystem& sys) {
        const std::array<Index, 2> d{0, m_other};
        m_block = sys.add_block(d);
        m_changed = false;
    }
    void add_to(const Vector& q, double /*lambda*/, assembly::SparseSystem& sys) const {
        const double stretch = q[m_other] - q[0];
        Eigen::Vector2d f(-stretch, stretch);
        Eigen::Matrix2d k;
        k << 1, -1, -1, 1;
        sys.add(m_block, f, k);
    }
    double energy(const Vector& q, double /*lambda*/) const {
        return 0.5 * (q[m_other] - q[0]) * (q[m_other] - q[0]);
    }
    bool pattern_changed() const { return m_changed; }
    void link_to(Index other) {
        m_other = other;
        m_changed = true;
    }

  private:
    Index m_other = 1;
    bool m_changed = true;
    assembly::BlockId m_block{};
};

template<class T, Role R, bool Fulfils>
constexpr bool consistent = assembly::RoleConsistent<T, R, Fulfils>;

} // namespace

TEST_CASE("Roles: a declared role must be fulfilled, a named one declared") {
    static_assert(consistent<Fine, Role::history, assembly::HistoryTerm<Fine>>);
    static_assert(
        !consistent<WrongSignature, Role::history, assembly::HistoryTerm<WrongSignature>>);
    static_assert(!consistent<Undeclared, Role::history, assembly::HistoryTerm<Undeclared>>);
    static_assert(
        !consistent<NamedOnly, Role::configuration, assembly::ConfigurationTerm<NamedOnly>>);
    static_assert(consistent<Plain, Role::history, assembly::HistoryTerm<Plain>>);
    static_assert(consistent<Plain, Role::configuration, assembly::ConfigurationTerm<Plain>>);
    static_assert(consistent<Moving, Role::force_scale, assembly::ForceScaleTerm<Moving>>);
    static_assert(assembly::Declares<Moving, Role::contact_motion>);
    static_assert(!assembly::Declares<Moving, Role::history>);
    static_assert(!assembly::Declares<Plain, Role::force_scale>);
    constexpr assembly::Roles r = Role::history | Role::configuration | Role::admissibility;
    static_assert(r.has(Role::history) && r.has(Role::admissibility) && !r.has(Role::force_scale));
    CHECK(r.has(Role::configuration));
}

namespace {

// A spring whose declared history counts the model's calls.
class Counting : public Spring {
  public:
    static constexpr assembly::Roles roles = Role::history;
    explicit Counting(int* commits, int* reverts) : m_commits(commits), m_reverts(reverts) {}
    void commit(const Vector& /*q*/, double /*lambda*/) { ++*m_commits; }
    void revert() { ++*m_reverts; }

  private:
    int* m_commits;
    int* m_reverts;
};

} // namespace

TEST_CASE("Roles: the model commits and reverts the terms that declare history") {
    int commits = 0;
    int reverts = 0;
    assembly::DofMap dofs(1);
    Vector ref = Vector::Zero(1);
    assembly::Model<Counting, Spring> model(dofs, ref, Counting(&commits, &reverts), Spring{});
    const Vector q = Vector::Zero(model.size());
    model.commit(q, 0.0);
    model.commit(q, 0.5);
    model.revert();
    CHECK(commits == 2);
    CHECK(reverts == 1);
    static_assert(!assembly::Declares<Spring, Role::history>);
}

TEST_CASE("Roles: a copied model re-declares its changing terms on its own DOF map") {
    // The fibres' blocks are kept across contact sets (SparseSystem::keep_blocks()); a copy of
    // a model whose original is gone still assembles the right matrix when a link moves.
    assembly::DofMap dofs(4);
    const Vector ref = Vector::Zero(4);
    using M = assembly::Model<Spring, Link>;
    auto original = std::make_unique<M>(dofs, ref, Spring{}, Link{});
    const Vector q = Vector::LinSpaced(4, 0.0, 0.3);
    original->assemble(q, 0.0, true);
    M copy = *original;
    original.reset();
    copy.term<Link>().link_to(3);
    copy.assemble(q, 0.0, true);
    Eigen::MatrixXd expected = Eigen::MatrixXd::Zero(4, 4);
    expected(0, 0) = 2;
    expected(3, 3) = 1;
    expected(0, 3) = expected(3, 0) = -1;
    CHECK((Eigen::MatrixXd(copy.system().matrix()) - expected).norm() == 0.0);
    CHECK(copy.system().residual()[3] == doctest::Approx(0.3));
    CHECK(copy.system().residual()[0] == doctest::Approx(-0.3));
}

} // namespace TANGLE_TEST_UNIT
