// Must not compile (tests/CMakeLists.txt): a term has commit(q, lambda) and revert() but does not
// declare Role::history; the model refuses it instead of skipping its commits.
#include <tangle/assembly/model.hpp>

namespace {

struct Term {
    void declare(tangle::assembly::SparseSystem& /*sys*/) {}
    void add_to(
        const tangle::Vector& /*q*/,
        double /*lambda*/,
        tangle::assembly::SparseSystem& /*s*/) const {}
    double energy(const tangle::Vector& /*q*/, double /*lambda*/) const { return 0; }
    void commit(const tangle::Vector& /*q*/, double /*lambda*/) {}
    void revert() {}
};

} // namespace

int main() {
    tangle::assembly::Model<Term> model(
        tangle::assembly::DofMap(1), tangle::Vector::Zero(1), Term{});
    model.commit(tangle::Vector::Zero(1), 0.0);
}
