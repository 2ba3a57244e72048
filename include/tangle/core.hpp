#pragma once
/// @file
/// @brief Umbrella header of the core module.

#include <tangle/core/error.hpp>
#include <tangle/core/parallel.hpp>
#include <tangle/core/timer.hpp>
#include <tangle/core/types.hpp>
