#pragma once
/// @file
/// @brief Umbrella header of the bc module.

#include <tangle/bc/loads.hpp>
#include <tangle/bc/supports.hpp>
