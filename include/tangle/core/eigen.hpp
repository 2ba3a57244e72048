#pragma once
/// @file
/// @brief Eigen/Core, as the library includes it.
///
/// GCC 12 at -O3 reports "iteration 2305843009213693951 invokes undefined behavior"
/// (-Waggressive-loop-optimizations, on by default) inside Eigen 3.4's dense matrix-vector
/// product (BlasUtil.h:193, GeneralMatrixVector.h:396 and 441) when it clones that product for
/// the one-row case that Eigen's SparseLU reaches in its panel updates: a false positive on a
/// loop that never runs. The warning is classified by the location of the code it names, so
/// it is silenced for Eigen/Core alone; everything else keeps it.

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Waggressive-loop-optimizations"
#endif
#include <Eigen/Core>
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif
