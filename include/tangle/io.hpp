#pragma once
/// @file
/// @brief Umbrella header of the io module.

#include <tangle/io/checkpoint.hpp>
#include <tangle/io/matrix_market.hpp>
#include <tangle/io/vtk_writer.hpp>
