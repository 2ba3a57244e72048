#pragma once
/// @file
/// @brief Umbrella header of the bc module.

#include <tangle/bc/held_end_friction.hpp>
#include <tangle/bc/loads.hpp>
#include <tangle/bc/supports.hpp>
