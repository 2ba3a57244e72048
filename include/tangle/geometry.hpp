#pragma once
/// @file
/// @brief Umbrella header of the geometry module.

#include <tangle/geometry/aabb.hpp>
#include <tangle/geometry/periodic_cell.hpp>
#include <tangle/geometry/piecewise_linear.hpp>
