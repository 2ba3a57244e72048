#pragma once
/// @file
/// @brief Umbrella header of the solver module.

#include <tangle/solver/concepts.hpp>
#include <tangle/solver/contact_loop.hpp>
#include <tangle/solver/linear_solvers.hpp>
#include <tangle/solver/load_stepping.hpp>
#include <tangle/solver/newton.hpp>
#include <tangle/solver/newton_options.hpp>
#include <tangle/solver/symmetric_pattern_lu.hpp>
