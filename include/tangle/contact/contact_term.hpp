#pragma once
/// @file
/// @brief What the fibre-fibre and the fibre-plane contact terms share (FibreContact,
/// PlaneContact): their settings, the fibres and the laws, the contact elements of the last
/// refresh and their blocks in the pattern, the committed state, and the observers built on
/// them.

#include <tangle/assembly/elastic_fibres.hpp>
#include <tangle/assembly/sparse_system.hpp>
#include <tangle/beam/concepts.hpp>
#include <tangle/contact/contact_kernel.hpp>
#include <tangle/contact/laws/concepts.hpp>
#include <tangle/core/error.hpp>
#include <tangle/core/types.hpp>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace tangle::contact {

/// Settings of the contact-friction term.
struct ContactSettings {
    /// Initial penalty coefficient kc of every new zone: normal reaction per unit length of
    /// contact per unit penetration (a stress; the Young modulus of the fibres is a sound
    /// start). Required, > 0.
    double penalty = 0;
    /// Largest penetration allowed in a zone, as a fraction of the smaller radius of the pair.
    double penetration_target = 0.05;
    /// Raise kc zone by zone so that no zone's largest penetration exceeds the target.
    bool adaptive = true;
    /// A raised kc brings the zone's largest penetration to adapt_goal x target (at the same
    /// reaction), leaving room before the next raise.
    double adapt_goal = 0.7;
    /// kc never exceeds penalty x max_penalty_factor (a zone that cannot meet the target with a
    /// sane kc is a modelling error, reported by the loop).
    double max_penalty_factor = 1e8;
    /// Friction history is recovered from the committed record nearest in material abscissae
    /// (|ds_l| + |ds_m|) within history_reach contact steps of the new element.
    double history_reach = 4.0;
    /// Loop A keeps an element's material particles (sections and outline points on both
    /// fibres, normal, slip history) when the new detection places it within keep_reach contact
    /// steps (|ds_l| + |ds_m|) of them, with outline points turned by less than keep_angle
    /// (radians) on both sections. Without it loop A chases the contact point of every loaded
    /// element by a fraction of a step at each pass (the fibres move under the forces of the
    /// new particles, which moves the closest approach again), converging slowly or not at
    /// all in soft samples; with it a refresh at equilibrium returns the same elements, a fixed
    /// point. The price: the contact point is located to within keep_reach steps along the
    /// fibres, and the particles to keep_angle on the outlines (a gap error of at most
    /// r keep_angle^2 / 2). 0: always take the new detection's particles.
    double keep_reach = 0.25;
    double keep_angle = 0.1;
    /// Contact points that follow the configuration inside Newton (needs
    /// DetectionSettings::anchor_crossings). A crossing zone is one contact element at the
    /// closest approach of the two centre lines, recomputed at every iterate; the other zones
    /// (contacts along a length) are material points of one fibre on the lattice of the
    /// contact step, each paired with its projection on the other fibre's centre line,
    /// recomputed at every iterate (add_line_elements()). The particles are the
    /// support points of the deformed sections along the normal, and the tangent holds the
    /// derivatives of all of them (contact/contact_point.hpp). A crossing that slides along the
    /// fibres is then followed by Newton itself, where fixed particles measure a gap beside it;
    /// loop A changes the contact set only when zones appear, vanish, merge or split. false:
    /// Durville's fixed material particles.
    bool moving_points = false;
    /// With moving_points: a crossing zone whose fibres cross at more than point_angle_deg +
    /// point_angle_blend_deg (degrees) is a point contact at the closest approach; below
    /// point_angle_deg - point_angle_blend_deg, and in zones along a length, each element pairs
    /// its point on l with its projection on m (a line contact: the closest approach of shallow
    /// crossings is ill-conditioned, and the contact spreads over several steps). In between,
    /// the zone is both, the point elements carrying a share w of the contact and the line
    /// elements 1 - w, w rising smoothly (a smoothstep) with the angle across the band, so that
    /// the contact force of a crossing turned through the band does not jump: the all-angle
    /// scheme of Meier, Popp and Wall (2017), which blends between 10 and 30 degrees. The share
    /// is decided at the first refresh of each attempt and kept by the later ones, so that loop
    /// A never changes it: decided at every refresh, a zone could alternate for ever, the point
    /// load of a crossing bending the fibres until the zone reads as a wrap, the spread load of
    /// the line contact straightening them until it reads as a crossing (the paper sample, seed
    /// 5 at 89.4 %, fibres 24 and 25).
    double point_angle_deg = 20;
    double point_angle_blend_deg = 5;
    /// With moving_points: the line elements' lattice is refined (h / k, k a whole number)
    /// until the gap between straight fibres rises by at most line_resolution x the
    /// penetration target from a point of the lattice to the middle between two, at the
    /// zone's crossing conditioning (the curvature of the centre-line distance along l): an
    /// overlap narrower than the lattice, which no point of it would carry. At the contact step
    /// alone, a crossing at 15 degrees treated as a line lets the fibres overlap by 0.025 r
    /// between two points 2.5 r apart, uncarried.
    double line_resolution = 0.25;
    /// With moving_points: a crossing's point carries one contact step about its closest
    /// approach; beyond it, where a loaded crossing presses the fibres into a patch (the
    /// sections flattened under the point, the fibres wrapped about each other), the overlap
    /// is carried by patch elements: material points of each fibre one, two, ... contact steps
    /// from the crossing's point, within the zone and two steps beyond it (a zone stops at a
    /// fibre end, and a patch can reach past the cut), each paired with its projection on the
    /// other fibre's centre line (a line contact's element), weighing half a step of the
    /// crossing's share (the two fibres' arcs averaged). Placed at every refresh about the
    /// crossing's point (kept within keep_reach like any element); only those whose outlines
    /// are within a tenth of the radii's sum at their placement. false: the point alone.
    bool crossing_patch = true;
    /// Softening of the support points (particles on the deformed outlines along the normal)
    /// of sections nearly normal to the contact normal (contact::support_scale(): exact where
    /// |G^T N| >= this, the sine of the angle between the fibre and N for unit section
    /// vectors): the moving points' particles here, the faces' in PlaneContact (with
    /// follow_section). 0: exact support points.
    double support_softening = 0.1;
};

/// The base of the contact terms: @p State is the term's contact element (its response of the
/// last assembly in normal_force, traction and weight). The terms keep their own detection,
/// history records and penalties.
template<beam::BeamElement Element, NormalLaw NL, FrictionLaw FL, class State>
class ContactTerm {
  public:
    static constexpr bool symmetric = FL::symmetric;

    /// The contact elements of the last refresh, with their responses of the last assembly.
    const std::vector<State>& elements() const noexcept { return m_elements; }
    const assembly::ElasticFibres<Element>& fibres() const noexcept { return m_fibres; }
    const ContactSettings& settings() const noexcept { return m_settings; }
    const NL& normal_law() const noexcept { return m_normal; }
    const FL& friction_law() const noexcept { return m_friction; }

    /// Contact elements that carry a normal reaction at the last assembly.
    std::size_t active_elements() const noexcept {
        return static_cast<std::size_t>(
            std::count_if(m_elements.begin(), m_elements.end(), [](const auto& c) {
                return c.normal_force > 0;
            }));
    }
    /// Total magnitude of the contact forces at the last assembly, sum of w (R_N + |t|): the
    /// force scale of the contact loop's level tolerances.
    double force_scale() const noexcept { return contact_force_scale(m_elements); }

    /// The contact elements changed since the pattern was declared (assembly::Role::
    /// dynamic_pattern).
    bool pattern_changed() const noexcept { return m_pattern_dirty; }

    /// The work the friction forces have taken from the fibres over the committed increments:
    /// at each commit, sum over the loaded elements of w (t_n + t) / 2 . P_N (d - d_n), the
    /// tractions at the two commits against the relative tangential motion of the points in
    /// contact between them (the trapezoidal rule; t_n travels with the reversible slip on the
    /// material). It is what the regularised Coulomb law dissipates, up to what its reversible
    /// slip holds at the last commit (at most w mu R_N slip / 2 per element, and nothing once
    /// the contacts open): the law's tangential spring, whose stiffness mu R_N / slip follows
    /// the normal force, is not a potential.
    double friction_dissipation() const noexcept { return m_friction_dissipation; }

    /// The energy that the raises of the zones' penalties (adapt_penalty()) put into the
    /// contact potentials over the committed increments: at each commit, sum over the
    /// elements of w (kc - kc_n) energy(p) at the committed configuration, kc_n the penalty of
    /// the element's zone at the last commit (or the one the zone was found with). A raise
    /// changes the model, not the configuration, so no force works for it: an energy balance
    /// counts it beside the external work. It is counted at the converged state, the end of
    /// the path of the face works and the state of the potentials: the raised zone pushes its
    /// fibres apart before the increment converges, and what it put in is what its new
    /// penalty stores there beyond the old one.
    double penalty_work() const noexcept { return m_penalty_work; }

  protected:
    /// Checks the settings shared by the terms; @p who names the term in the messages.
    ContactTerm(
        std::string_view who,
        assembly::ElasticFibres<Element> fibres,
        NL normal_law,
        FL friction_law,
        ContactSettings settings)
        : m_fibres(std::move(fibres)), m_normal(std::move(normal_law)),
          m_friction(std::move(friction_law)), m_settings(settings) {
        require(
            std::isfinite(settings.penalty) && settings.penalty > 0,
            std::string(who) + ": penalty kc", settings.penalty,
            "a finite value > 0 (normal reaction per length per penetration)");
        require(
            std::isfinite(settings.penetration_target) && settings.penetration_target > 0
                && settings.penetration_target < 1,
            std::string(who) + ": penetration target (fraction of the radius)",
            settings.penetration_target, "in (0, 1)");
    }

    assembly::ElasticFibres<Element> m_fibres;
    NL m_normal;
    FL m_friction;
    ContactSettings m_settings;
    std::vector<State> m_elements;
    std::vector<assembly::BlockId> m_blocks; ///< one per element, in the declared pattern
    Vector m_q_n;                            ///< the committed configuration
    double m_lambda_n = 0;                   ///< and its load factor
    bool m_has_commit = false;
    bool m_pattern_dirty = true;
    double m_friction_dissipation = 0; ///< since the first commit (friction_dissipation())
    double m_penalty_work = 0;         ///< since the first commit (penalty_work())

    /// Adds one element's share of a commit to penalty_work(): its penalty @p kc against
    /// @p kc_n, its zone's at the last commit, at its penetration @p p there.
    void account_penalty(double weight, double kc, double kc_n, double p) noexcept {
        if (kc != kc_n) {
            m_penalty_work += weight * (kc - kc_n) * m_normal.energy(p);
        }
    }

    /// Adds one element's share of a commit to friction_dissipation(): @p r its kernel result
    /// at the committed configuration, @p t_n its traction at the last commit, computed with
    /// the relative positions @p d (now) and @p d_n (at the last commit) along @p normal.
    void account_friction(
        const KernelResult& r,
        const Vec3<double>& t_n,
        double weight,
        const Vec3<double>& normal,
        const Vec3<double>& d,
        const Vec3<double>& d_n) noexcept {
        if (!(r.normal_force > 0)) {
            return; // an element that opened: its traction fell to zero during the increment
        }
        const Vec3<double> ds = d - d_n;
        m_friction_dissipation +=
            0.5 * weight * (t_n + r.traction).dot(ds - normal * normal.dot(ds));
    }
};

} // namespace tangle::contact
