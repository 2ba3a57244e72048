#pragma once
/// @file
/// @brief Umbrella header of the assembly module.

#include <tangle/assembly/concepts.hpp>
#include <tangle/assembly/dof_map.hpp>
#include <tangle/assembly/elastic_fibres.hpp>
#include <tangle/assembly/model.hpp>
#include <tangle/assembly/sparse_system.hpp>
