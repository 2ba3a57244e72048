#pragma once
/// @file
/// @brief The state of a contact element between fibres and of its proximity zone
/// (FibreContact), and the weights of the closest approaches of a crossing zone.

#include <tangle/contact/contact_kernel.hpp>
#include <tangle/contact/contact_point.hpp>
#include <tangle/contact/detection.hpp>
#include <tangle/core/types.hpp>
#include <tangle/geometry/periodic_cell.hpp>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <tuple>
#include <vector>

namespace tangle::contact {

/// One contact element during an increment: fixed particles (sections (element, zeta) with
/// section coordinates xi on each fibre), fixed normal (from m to l), weight, the penalty of
/// its zone, the relative position d_n and elastic slip e_n at the last converged increment,
/// and the response of the last assembly.
struct ContactElementState {
    std::size_t fibre_l = 0, fibre_m = 0;
    geometry::Shift shift{0, 0, 0};
    int zone = 0;
    int element_l = 0, element_m = 0;
    double zeta_l = 0, zeta_m = 0;
    double s_l = 0, s_m = 0;
    Eigen::Vector2d xi_l = Eigen::Vector2d::Zero(), xi_m = Eigen::Vector2d::Zero();
    Vec3<double> normal = Vec3<double>::UnitZ();
    NormalRule rule = NormalRule::centres;
    /// How the particles move during a Newton solve (ContactSettings::moving_points).
    PointMotion motion = PointMotion::fixed;
    /// The share of its zone's contact carried as a point contact (ContactSettings::
    /// point_angle_blend_deg): its crossing elements weigh point_share of a contact step, its
    /// line elements 1 - point_share of their arcs.
    double point_share = 0;
    /// A patch element of a crossing (ContactSettings::crossing_patch).
    bool patch = false;
    /// A line element's lattice: the contact step over this (ContactSettings::line_resolution).
    int substeps = 1;
    /// A moving abscissa held at an element boundary or a fibre end by the last placement.
    bool pinned_l = false, pinned_m = false;
    /// A moving point held at a fibre end that is a periodic junction: its contact lies on the
    /// continuation of the fibre through the opposite face, whose own zone carries it; this
    /// element carries nothing.
    bool beyond = false;
    double weight = 0;
    double step = 0; ///< the zone's contact step (history_reach and keep_reach count in it)
    double kc = 0;
    Vec3<double> d_n = Vec3<double>::Zero();
    Vec3<double> e_n = Vec3<double>::Zero();
    Vec3<double> t_n = Vec3<double>::Zero(); ///< friction traction at the last commit
    // Response at the last assembly.
    Vec3<double> d = Vec3<double>::Zero();
    double penetration = 0;
    double normal_force = 0;                      ///< R_N per unit length
    Vec3<double> traction = Vec3<double>::Zero(); ///< friction traction per unit length
    Vec3<double> slip = Vec3<double>::Zero();
    bool sliding = false;

    /// Keeps the response of an assembly.
    void take(const KernelResult& r) {
        penetration = r.penetration;
        normal_force = r.normal_force;
        traction = r.traction;
        slip = r.slip;
        sliding = r.sliding;
    }

    /// Force this element exerts on fibre l (the opposite acts on m).
    Vec3<double> force_on_l() const { return weight * (normal_force * normal - traction); }
};

/// The weights of the closest approaches of the crossings in @p elements: each stands for one
/// contact step about its point, its weight point_share * step, and two of one pair of fibres
/// (and one image) less than a step apart share the part of the steps they have in common,
/// whether they belong to one zone or to two.
inline void share_crossing_steps(std::vector<ContactElementState>& elements) {
    // Each weight is point_share * step times the mean over its two sides of the separation
    // from its neighbour along the pair, in steps, capped at one (a side without a neighbour
    // counts one): one step for a lone crossing, half a step each for two at one root, and
    // continuous in the positions between. A zone can hold a second closest approach a
    // fraction of a step from the first (the point load of one flattens the sections beside
    // it and opens a second minimum of the distance there); with a full step each, the two
    // carried that step twice, and their merge when they met made the load jump by a step
    // (the paper sample, mu = 0.4, on the way back from 90 %: loop A alternating between one
    // and two elements). Two zones of one pair can also lead their crossings to one root
    // (the detection splits a contact where the point load dents the fibres, and merges it
    // again at the next configuration): counted by zone, that contact was carried twice in
    // one contact set and once in the next, and loop A alternated between the two (the paper
    // sample between walls, seed 2 at 86.2 %, fibres 5 and 31).
    std::vector<std::size_t> crossings;
    for (std::size_t i = 0; i < elements.size(); ++i) {
        if (elements[i].motion == PointMotion::crossing) {
            crossings.push_back(i);
        }
    }
    auto pair_key = [&](std::size_t x) {
        const auto& c = elements[x];
        return std::tuple(c.fibre_l, c.fibre_m, c.shift);
    };
    std::stable_sort(crossings.begin(), crossings.end(), [&](std::size_t x, std::size_t y) {
        const auto kx = pair_key(x);
        const auto ky = pair_key(y);
        return kx < ky || (kx == ky && elements[x].s_l < elements[y].s_l);
    });
    auto side = [&](std::size_t x, std::size_t y) {
        const auto& a = elements[x];
        const auto& b = elements[y];
        return std::min(1.0, (std::abs(a.s_l - b.s_l) + std::abs(a.s_m - b.s_m)) / a.step);
    };
    for (std::size_t i = 0; i < crossings.size();) {
        std::size_t j = i + 1;
        while (j < crossings.size() && pair_key(crossings[j]) == pair_key(crossings[i])) {
            ++j;
        }
        for (std::size_t k = i; k < j; ++k) {
            auto& c = elements[crossings[k]];
            const double before = k > i ? side(crossings[k], crossings[k - 1]) : 1.0;
            const double after = k + 1 < j ? side(crossings[k], crossings[k + 1]) : 1.0;
            c.weight = c.point_share * c.step * 0.5 * (before + after);
        }
        i = j;
    }
}

/// A proximity zone with the state the term keeps for it.
struct ZoneState {
    std::size_t fibre_l = 0, fibre_m = 0;
    geometry::Shift shift{0, 0, 0};
    double a_l = 0, b_l = 0, a_m = 0, b_m = 0;
    double kc = 0;
    double kc_n = 0;   ///< kc at the last commit, or the one the zone was found with
    double target = 0; ///< largest penetration allowed (a length)
    double max_penetration = 0;
};

} // namespace tangle::contact
