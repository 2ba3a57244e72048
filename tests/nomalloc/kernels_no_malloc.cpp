// Separate executable: Eigen is built with EIGEN_RUNTIME_NO_MALLOC here, and any heap
// allocation by Eigen inside the element kernels aborts (eigen_assert). The setup of the
// element (construction) may allocate; energy, internal_forces and tangent may not.
#define EIGEN_RUNTIME_NO_MALLOC
#include <tangle/beam/enriched_beam.hpp>
#include <tangle/beam/fibre.hpp>

#include <cmath>
#include <cstdio>

namespace {
template<class Element>
int check() {
    using namespace tangle;
    const beam::TwoLawKirchhoff<double> mat(1.0, 0.3);
    auto arc = [](double t) -> Vec3<double> { return {std::cos(t), std::sin(t), 0.2 * t}; };
    const auto fibre = beam::make_fibre<Element>(arc, 1, 0.05, mat);
    const Element& e = fibre.element(0);
    typename Element::NodalVector q = e.reference();
    q.array() += 1e-3;
    typename Element::NodalVector f;
    typename Element::NodalMatrix k;
    Eigen::internal::set_is_malloc_allowed(false);
    const double w = e.energy(q);
    e.internal_forces(q, f);
    e.tangent(q, f, k);
    const auto x = e.centreline(q, 0.3);
    Eigen::internal::set_is_malloc_allowed(true);
    std::printf(
        "P = %d: energy %.3e, |f| %.3e, |k| %.3e, x %.3f: no heap allocation\n", Element::order, w,
        f.norm(), k.norm(), x.x());
    return std::isfinite(w) ? 0 : 1;
}
} // namespace

int main() {
    return check<tangle::beam::LinearBeam>() + check<tangle::beam::QuadraticBeam>()
           + check<tangle::beam::CubicBeam>();
}
