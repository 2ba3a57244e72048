#pragma once
/// @file
/// @brief Eigen-decomposition of a small dense symmetric matrix by cyclic Jacobi rotations.
///
/// The beam element decomposes its constant operator once, at construction (36 x 36 for the
/// quadratic element). Jacobi's method is short, accurate to the last bits for every
/// eigenvalue relative to the matrix's norm, and keeps the library's setup code off Eigen's
/// Eigenvalues module, whose instantiation dominates the compile time of a program that uses
/// only the beam and the solver. Method: Golub and Van Loan, Matrix Computations (4th ed.),
/// section 8.5 (the symmetric Schur decomposition of a 2 x 2 block, cyclic-by-row sweeps).

#include <tangle/core/eigen.hpp>
#include <tangle/core/error.hpp>

#include <cmath>
#include <limits>
#include <utility>

namespace tangle {

/// Eigenvalues (ascending) and orthonormal eigenvectors (columns, in the same order) of a
/// symmetric matrix.
template<class S>
struct SymmetricEigen {
    Eigen::Matrix<S, Eigen::Dynamic, 1> values;
    Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic> vectors;
};

/// Decomposes the symmetric matrix `a` (only its symmetric part (a + a^T) / 2 is used):
/// a = V diag(values) V^T. Sweeps of rotations over every off-diagonal entry, until the
/// off-diagonal part is below round-off of the matrix's norm (the convergence is quadratic
/// once it is small; at most 64 sweeps). Throws if `a` is not square or not finite.
template<class S>
SymmetricEigen<S> symmetric_eigen(const Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>& a) {
    using Dense = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;
    require(
        a.rows() == a.cols(), "symmetric_eigen: rows", a.rows(),
        "a square matrix (as many rows as columns)");
    require_all_finite("symmetric_eigen: a", a);
    const Eigen::Index n = a.rows();
    Dense m = S(0.5) * (a + a.transpose());
    Dense v = Dense::Identity(n, n);
    const S norm2 = m.squaredNorm();
    const S eps = std::numeric_limits<S>::epsilon();
    constexpr int max_sweeps = 64;
    for (int sweep = 0; sweep < max_sweeps; ++sweep) {
        S off = 0;
        for (Eigen::Index q = 1; q < n; ++q) {
            off += m.col(q).head(q).squaredNorm();
        }
        if (!(off > eps * eps * norm2)) {
            break;
        }
        for (Eigen::Index p = 0; p + 1 < n; ++p) {
            for (Eigen::Index q = p + 1; q < n; ++q) {
                const S apq = m(p, q);
                if (apq == S(0)) {
                    continue;
                }
                // The rotation (c, s) that zeroes m(p, q): t = tan(theta), the smaller root
                // of t^2 + 2 tau t - 1 = 0.
                const S tau = (m(q, q) - m(p, p)) / (S(2) * apq);
                const S t = (tau >= 0 ? S(1) : S(-1)) / (std::abs(tau) + std::hypot(S(1), tau));
                const S c = S(1) / std::hypot(S(1), t);
                const S s = t * c;
                // m <- J^T m J with J the rotation in the (p, q) plane: columns, then rows.
                for (Eigen::Index k = 0; k < n; ++k) {
                    const S kp = m(k, p);
                    const S kq = m(k, q);
                    m(k, p) = c * kp - s * kq;
                    m(k, q) = s * kp + c * kq;
                }
                for (Eigen::Index k = 0; k < n; ++k) {
                    const S pk = m(p, k);
                    const S qk = m(q, k);
                    m(p, k) = c * pk - s * qk;
                    m(q, k) = s * pk + c * qk;
                }
                m(p, q) = 0;
                m(q, p) = 0;
                for (Eigen::Index k = 0; k < n; ++k) {
                    const S kp = v(k, p);
                    const S kq = v(k, q);
                    v(k, p) = c * kp - s * kq;
                    v(k, q) = s * kp + c * kq;
                }
            }
        }
    }
    // Ascending order, the eigenvectors with their eigenvalues (selection sort: n is small).
    SymmetricEigen<S> out{m.diagonal(), std::move(v)};
    for (Eigen::Index i = 0; i + 1 < n; ++i) {
        Eigen::Index lo = i;
        for (Eigen::Index j = i + 1; j < n; ++j) {
            if (out.values[j] < out.values[lo]) {
                lo = j;
            }
        }
        if (lo != i) {
            std::swap(out.values[i], out.values[lo]);
            out.vectors.col(i).swap(out.vectors.col(lo));
        }
    }
    return out;
}

} // namespace tangle
