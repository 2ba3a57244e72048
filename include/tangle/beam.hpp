#pragma once
/// @file
/// @brief Umbrella header of the beam module.

#include <tangle/beam/concepts.hpp>
#include <tangle/beam/disk_rule.hpp>
#include <tangle/beam/enriched_beam.hpp>
#include <tangle/beam/fibre.hpp>
#include <tangle/beam/gauss_legendre.hpp>
#include <tangle/beam/lagrange_shape.hpp>
#include <tangle/beam/two_law_kirchhoff.hpp>
