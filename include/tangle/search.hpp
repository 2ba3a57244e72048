#pragma once
/// @file
/// @brief Umbrella header of the search module (broad phases).

#include <tangle/search/brute_force.hpp>
#include <tangle/search/bvh.hpp>
#include <tangle/search/cell_grid.hpp>
#include <tangle/search/cell_sweep.hpp>
#include <tangle/search/concepts.hpp>
#include <tangle/search/piece.hpp>
#include <tangle/search/sweep_and_prune.hpp>
#include <tangle/search/verlet_list.hpp>
