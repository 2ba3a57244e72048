#pragma once
/// @file
/// @brief A rigid plane (a face of a sample, a table), the settings of the fibre-plane contact
/// elements and the state of one (PlaneContact).

#include <tangle/core/types.hpp>

#include <Eigen/Core>

#include <cstddef>
#include <functional>
#include <utility>

namespace tangle::contact {

/// A rigid plane with unit normal `normal` pointing to the side the fibres must stay on (a face
/// of a sample moving with the load factor), through origin + lambda velocity, or through
/// origin + motion(lambda) when a motion is given (a face that goes and comes back, or turns
/// from one direction to another: loading cycles, a compression followed by a shear).
struct RigidPlane {
    Vec3<double> origin = Vec3<double>::Zero();
    Vec3<double> normal = Vec3<double>::UnitZ();
    Vec3<double> velocity = Vec3<double>::Zero();
    std::function<Vec3<double>(double)> motion;

    RigidPlane() = default;
    RigidPlane(
        const Vec3<double>& origin_,
        const Vec3<double>& normal_,
        const Vec3<double>& velocity_ = Vec3<double>::Zero(),
        std::function<Vec3<double>(double)> motion_ = {})
        : origin(origin_), normal(normal_), velocity(velocity_), motion(std::move(motion_)) {}

    Vec3<double> point(double lambda) const {
        return motion ? Vec3<double>(origin + motion(lambda))
                      : Vec3<double>(origin + lambda * velocity);
    }
};

/// Where the fibre-plane contact elements sit.
struct PlaneContactSettings {
    /// Contact points per element (at the midpoints of equal parts in the parent coordinate);
    /// each stands for element length / points of fibre.
    int points_per_element = 4;
    /// A point becomes a contact element when its centre is closer to the plane than
    /// r (1 + margin).
    double margin = 0.5;
    /// A section that already penetrates a plane in the reference configuration (the ends of
    /// fibres held on a face, and the parts near them) is in contact only beyond that initial
    /// penetration: the gap is measured from the depth its outline reached in the reference (a
    /// stress-free initial interference, the depth of the reference section's point facing the
    /// plane), so it can neither be pushed out nor go further in. That depth is a constant of
    /// the section, whichever point of its outline faces the plane later, so the face's forces
    /// derive from a potential (energy()). Off: every penetration is resisted.
    bool initial_penetration_free = false;
    /// The particle of each contact element is the point of the deformed outline facing the
    /// plane (the one that minimises the gap) at every configuration, not only when loop A
    /// refreshes the elements: a section that rolls or twists on a face keeps its contact at
    /// its lowest point, so a refresh moves no particle and loop A settles at once. The
    /// friction slip is then the motion, since the last commit, of the material point now
    /// facing the plane (zero for rolling without sliding). The tangent holds the particle's
    /// derivative (xi = -r G^T n / |G^T n| differentiated in the section vectors G). Off:
    /// particles move with their section between refreshes, as between fibres (Durville 2004).
    bool follow_section = true;
};

/// One fibre-plane contact element: the particle of the section (element, zeta) of a fibre
/// facing the plane (xi on the outline in the direction -normal), the plane's normal, the
/// length it stands for, its zone's penalty and history.
struct PlaneElementState {
    std::size_t plane = 0;
    std::size_t fibre = 0;
    int zone = 0;
    int element = 0;
    double zeta = 0;
    double s = 0;
    Eigen::Vector2d xi = Eigen::Vector2d::Zero();
    double weight = 0;
    double kc = 0;
    double offset = 0; ///< initial penetration left unresisted (initial_penetration_free)
    Vec3<double> d_n = Vec3<double>::Zero();
    Vec3<double> e_n = Vec3<double>::Zero();
    Vec3<double> t_n = Vec3<double>::Zero(); ///< friction traction at the last commit
    double penetration = 0;
    double normal_force = 0;
    Vec3<double> traction = Vec3<double>::Zero();
    Vec3<double> slip = Vec3<double>::Zero();
    bool sliding = false;
    /// The particle is the section's point facing the plane at the current configuration
    /// (follow_section, a section not parallel to the plane): xi depends on the DOFs.
    bool facing = false;
};

} // namespace tangle::contact
