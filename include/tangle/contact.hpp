#pragma once
/// @file
/// @brief Umbrella header of the contact module (detection).

#include <tangle/contact/centreline.hpp>
#include <tangle/contact/contact_detector.hpp>
#include <tangle/contact/element_pieces.hpp>
