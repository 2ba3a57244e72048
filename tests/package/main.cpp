// Builds against the installed headers and checks one physical number: the axial stiffness
// of a single quadratic element.
#include <tangle/tangle.hpp>

#include <cmath>
#include <cstdio>
#include <numbers>

int main() {
    using namespace tangle;
    const beam::TwoLawKirchhoff<double> mat(1.0, 0.3);
    auto f = beam::make_straight_fibre<beam::QuadraticBeam>(
        Vec3<double>::Zero(), Vec3<double>(1, 0, 0), 1, 0.1, mat);
    const auto& e = f.element(0);
    // Uniform stretch eps of the centre line with the Poisson contraction of the sections:
    // energy = E A L eps_GL^2 / 2 with the Green-Lagrange axial strain.
    const double eps = 1e-4;
    beam::QuadraticBeam::NodalVector q = e.reference();
    for (int k = 0; k < 3; ++k) {
        q[9 * k] *= 1 + eps;
        q.segment<3>(9 * k + 3) *= 1 - 0.3 * eps;
        q.segment<3>(9 * k + 6) *= 1 - 0.3 * eps;
    }
    const double gl = eps + eps * eps / 2;
    const double expected = 0.5 * std::numbers::pi * 0.01 * gl * gl;
    const double ratio = e.energy(q) / expected;
    std::printf("tangle consumer: axial energy ratio %.6f\n", ratio);
    return std::abs(ratio - 1) < 1e-3 ? 0 : 1;
}
