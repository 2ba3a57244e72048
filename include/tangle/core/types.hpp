#pragma once
/// @file
/// @brief Scalar, index and fixed-size Eigen aliases shared by every module.

#include <tangle/core/eigen.hpp>

namespace tangle {

/// Index type of global degrees of freedom (signed, as Eigen's).
using Index = Eigen::Index;

template<class S>
using Vec3 = Eigen::Matrix<S, 3, 1>;

template<class S>
using Mat3 = Eigen::Matrix<S, 3, 3>;

template<class S, int N>
using Vec = Eigen::Matrix<S, N, 1>;

template<class S, int R, int C>
using Mat = Eigen::Matrix<S, R, C>;

/// Heap-free vector of at most N entries (IPC's VectorMax pattern).
template<class S, int N>
using VectorMax = Eigen::Matrix<S, Eigen::Dynamic, 1, Eigen::ColMajor, N, 1>;

/// Read-only reference to any Eigen expression of type T, no copy for plain objects.
template<class T>
using ConstRef = const Eigen::Ref<const T>&;

using Vector = Eigen::VectorXd;

} // namespace tangle
