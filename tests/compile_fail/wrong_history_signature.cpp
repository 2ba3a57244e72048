// Must not compile (tests/CMakeLists.txt): a term declares Role::history but its commit() lacks
// the load factor; the model refuses it instead of skipping its commits.
#include <tangle/assembly/model.hpp>

namespace {

struct Term {
    static constexpr tangle::assembly::Roles roles = tangle::assembly::Role::history;
    void declare(tangle::assembly::SparseSystem& /*sys*/) {}
    void add_to(
        const tangle::Vector& /*q*/,
        double /*lambda*/,
        tangle::assembly::SparseSystem& /*s*/) const {}
    double energy(const tangle::Vector& /*q*/, double /*lambda*/) const { return 0; }
    void commit(const tangle::Vector& /*q*/) {}
    void revert() {}
};

} // namespace

int main() {
    tangle::assembly::Model<Term> model(
        tangle::assembly::DofMap(1), tangle::Vector::Zero(1), Term{});
    model.commit(tangle::Vector::Zero(1), 0.0);
}
