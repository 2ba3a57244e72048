#pragma once
/// @file
/// @brief Umbrella header of tangle.

#include <tangle/assembly.hpp>
#include <tangle/bc.hpp>
#include <tangle/beam.hpp>
#include <tangle/contact.hpp>
#include <tangle/core.hpp>
#include <tangle/geometry.hpp>
#include <tangle/io.hpp>
#include <tangle/sample.hpp>
#include <tangle/search.hpp>
#include <tangle/solver.hpp>
