#pragma once
/// @file
/// @brief Umbrella header of the sample module (random periodic samples of entangled fibres).

#include <tangle/sample/periodic_sample.hpp>
#include <tangle/sample/random_sample.hpp>
