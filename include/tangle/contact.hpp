#pragma once
/// @file
/// @brief Umbrella header of the contact module (detection, laws, contact-friction terms).

#include <tangle/contact/centreline.hpp>
#include <tangle/contact/contact_detector.hpp>
#include <tangle/contact/contact_kernel.hpp>
#include <tangle/contact/detection.hpp>
#include <tangle/contact/element_pieces.hpp>
#include <tangle/contact/fibre_contact.hpp>
#include <tangle/contact/laws/concepts.hpp>
#include <tangle/contact/laws/coulomb.hpp>
#include <tangle/contact/laws/penalty.hpp>
#include <tangle/contact/particle.hpp>
#include <tangle/contact/plane_contact.hpp>
