#pragma once
/// @file
/// @brief Contact-friction between fibres as an assembly term: Durville's contact elements
/// with a per-zone adaptive penalty and a friction history kept on the material.

#include <tangle/assembly/concepts.hpp>
#include <tangle/assembly/elastic_fibres.hpp>
#include <tangle/assembly/sparse_system.hpp>
#include <tangle/beam/concepts.hpp>
#include <tangle/contact/centreline.hpp>
#include <tangle/contact/contact_detector.hpp>
#include <tangle/contact/contact_element_state.hpp>
#include <tangle/contact/contact_kernel.hpp>
#include <tangle/contact/contact_point.hpp>
#include <tangle/contact/contact_term.hpp>
#include <tangle/contact/laws/concepts.hpp>
#include <tangle/contact/laws/coulomb.hpp>
#include <tangle/contact/laws/penalty.hpp>
#include <tangle/contact/particle.hpp>
#include <tangle/core/error.hpp>
#include <tangle/core/parallel.hpp>
#include <tangle/core/timer.hpp>
#include <tangle/core/types.hpp>
#include <tangle/geometry/periodic_cell.hpp>
#include <tangle/io/checkpoint.hpp>
#include <tangle/search/cell_sweep.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <istream>
#include <limits>
#include <numbers>
#include <numeric>
#include <ostream>
#include <string>
#include <tuple>
#include <vector>

namespace tangle::contact {

/// Contact-friction between fibres (Durville 2004), an assembly term composed at compile time
/// from a beam element, a normal law, a friction law and a broad phase:
///   FibreContact<Element, RegularizedPenalty, RegularizedCoulomb, search::CellSweep>.
/// Its contact elements come from a ContactDetector; with them and their normals fixed, the
/// gap of each is linear in the DOFs of its two sections (particles x0 + xi1 g1 + xi2 g2 with
/// fixed xi, the dependence on the deformed section vectors included) and the element reduces to
/// contact_kernel(). The levels of the solution loop call refresh_elements() (loop A),
/// refresh_normals() (loop B) and adapt_penalty(); commit() stores the friction history on the
/// material abscissae and the zones' penalties, revert() restores them.
///
/// State and threads: prepare(q, lambda) (assembly::ConfigurationTerm, called by the model before
/// every assembly) places the moving points and computes every element's response at q, which
/// the observers report; add_to() and energy() only read the term, their scratch is local, so
/// concurrent calls on one term (into distinct systems) are safe. prepare(), the levels of the
/// loop, commit(), revert() and the state I/O modify the term: one thread at a time, none of
/// them during add_to().
///
/// Composed at compile time: the beam element, the normal and friction laws, the broad phase of
/// the detection and its narrow phase (@p Detect, a Detector: by default Durville's proximity
/// zones and intermediate geometries, ContactDetector on the broad phase).
template<
    beam::BeamElement Element,
    NormalLaw NL = RegularizedPenalty,
    FrictionLaw FL = RegularizedCoulomb,
    search::BroadPhase Broad = search::CellSweep,
    class Detect = ContactDetector<Broad>>
    requires Detector<Detect, Element>
class FibreContact : public ContactTerm<Element, NL, FL, ContactElementState> {
    using Base = ContactTerm<Element, NL, FL, ContactElementState>;
    using Base::account_friction;
    using Base::m_blocks;
    using Base::m_elements;
    using Base::m_fibres;
    using Base::m_friction;
    using Base::m_friction_dissipation;
    using Base::m_has_commit;
    using Base::m_lambda_n;
    using Base::m_normal;
    using Base::m_pattern_dirty;
    using Base::m_penalty_work;
    using Base::m_q_n;
    using Base::m_settings;

  public:
    using Base::symmetric;

    static constexpr assembly::Roles roles =
        assembly::Role::history | assembly::Role::dynamic_pattern | assembly::Role::configuration
        | assembly::Role::force_scale | assembly::Role::contact_levels
        | assembly::Role::contact_motion;

    using CellFunction = std::function<geometry::PeriodicCell(double)>;
    static constexpr int nodes = Element::order + 1;
    static constexpr int n3 = 3 * nodes;           ///< coefficients per particle
    static constexpr int dofs = 2 * Element::dofs; ///< DOFs of one contact element
    using ElementVector = Eigen::Matrix<double, dofs, 1>;
    using ElementMatrix = Eigen::Matrix<double, dofs, dofs>;

    /// @param cell the periodic cell as a function of the load factor (its lengths may change
    ///        during loading: each contact element's image translation follows them).
    FibreContact(
        assembly::ElasticFibres<Element> fibres,
        CellFunction cell,
        NL normal_law,
        FL friction_law,
        ContactSettings settings,
        DetectionSettings detection = {})
        : Base(
            "FibreContact",
            std::move(fibres),
            std::move(normal_law),
            std::move(friction_law),
            settings),
          m_cell(std::move(cell)), m_detector(detection) {
        require(static_cast<bool>(m_cell), "FibreContact: cell function", "empty", "a callable");
        require(
            settings.adapt_goal > 0 && settings.adapt_goal < 1, "FibreContact: adaptation goal",
            settings.adapt_goal, "in (0, 1)");
        require(
            settings.max_penalty_factor >= 1, "FibreContact: largest penalty factor",
            settings.max_penalty_factor, ">= 1");
        require(
            settings.point_angle_deg >= 0 && settings.point_angle_deg < 90,
            "FibreContact: point-contact angle (degrees)", settings.point_angle_deg, "in [0, 90)");
        require(
            settings.point_angle_blend_deg >= 0
                && settings.point_angle_blend_deg <= settings.point_angle_deg
                && settings.point_angle_deg + settings.point_angle_blend_deg < 90,
            "FibreContact: point/line blend half-width (degrees)", settings.point_angle_blend_deg,
            "in [0, point_angle_deg], its sum with point_angle_deg below 90");
        require(
            settings.line_resolution >= 0, "FibreContact: line-contact resolution",
            settings.line_resolution, ">= 0 (0: the contact step)");
        require(
            settings.history_reach > 0, "FibreContact: history reach (contact steps)",
            settings.history_reach, "> 0");
        require(
            !settings.moving_points || detection.anchor_crossings,
            "FibreContact: moving contact points with DetectionSettings::anchor_crossings",
            detection.anchor_crossings ? "on" : "off",
            "on (a crossing zone is then one element at its closest approach)");
        m_starts.resize(m_fibres.fibres());
        for (std::size_t f = 0; f < m_fibres.fibres(); ++f) {
            const auto& fib = m_fibres.fibre(f);
            m_starts[f].assign(static_cast<std::size_t>(fib.elements()) + 1, 0.0);
            for (int e = 0; e < fib.elements(); ++e) {
                m_starts[f][static_cast<std::size_t>(e) + 1] =
                    m_starts[f][static_cast<std::size_t>(e)] + fib.element(e).length();
            }
        }
        if constexpr (requires { m_normal.regularization(); }) {
            double rmin = std::numeric_limits<double>::infinity();
            for (std::size_t f = 0; f < m_fibres.fibres(); ++f) {
                rmin = std::min(rmin, m_fibres.fibre(f).radius());
            }
            require(
                m_normal.regularization() >= 1e-6 * rmin,
                "FibreContact: regularisation depth of the normal law", m_normal.regularization(),
                "at least 1e-6 of the smallest fibre radius");
        }
    }

    FibreContact(
        assembly::ElasticFibres<Element> fibres,
        const geometry::PeriodicCell& cell,
        NL normal_law,
        FL friction_law,
        ContactSettings settings,
        DetectionSettings detection = {})
        : FibreContact(
            std::move(fibres),
            [cell](double) { return cell; },
            std::move(normal_law),
            std::move(friction_law),
            settings,
            detection) {}

    // ---- AssemblyTerm ----

    void declare(assembly::SparseSystem& sys) {
        m_blocks.clear();
        std::array<Index, dofs> d{};
        for (const auto& c : m_elements) {
            const Index l0 = m_fibres.dof(c.fibre_l, Element::order * c.element_l, 0);
            const Index m0 = m_fibres.dof(c.fibre_m, Element::order * c.element_m, 0);
            std::iota(d.begin(), d.begin() + Element::dofs, l0);
            std::iota(d.begin() + Element::dofs, d.end(), m0);
            m_blocks.push_back(sys.add_block(d));
        }
        m_pattern_dirty = false;
    }

    /// Residual and tangent of the elements as placed by the last prepare() (at the same q);
    /// the term itself is left untouched but for its work space: the elements are computed on
    /// the threads (parallel::for_each) and added to the system in their order afterwards, the
    /// same sums for any number of threads. One assembly at a time per object.
    void add_to(const Vector& q, double lambda, assembly::SparseSystem& sys) const;

    /// Potential of the normal reactions, sum of w kc energy(p); friction is dissipative and
    /// not included.
    double energy(const Vector& q, double lambda) const;

    // ---- DynamicPatternTerm ----

    // ---- HistoryTerm ----

    /// Stores the converged state: the elastic slip of every loaded element against the material
    /// abscissae of both fibres, the zones' penalties, and the configuration the next increment's
    /// slips are measured from.
    void commit(const Vector& q, double lambda);

    /// Writes the committed history (friction records, zones and their penalties, the committed
    /// configuration) to a checkpoint, every number exact (hexadecimal floating point).
    void save_state(std::ostream& out) const;

    /// Restores what save_state() wrote: the term is then as right after that commit (its
    /// contact elements are rebuilt by the next refresh_elements()).
    void load_state(std::istream& in);

    /// Back to the last commit: the zones' penalties; contact elements are rebuilt by the next
    /// refresh_elements() (after a failed attempt none is kept: keeping the committed ones made
    /// the retries of the frictionless two-ply rope fail again, 1339 increments instead of 53).
    void revert();

    /// Counts and wall times of the contact loop's refreshes since construction.
    struct Timings {
        Index element_refreshes = 0;         ///< loop A: detections and new contact elements
        double refresh_elements_seconds = 0; ///< of which the detector's share is detect_seconds
        double detect_seconds = 0;
        Index normal_refreshes = 0; ///< loop B
        double refresh_normals_seconds = 0;
    };
    const Timings& timings() const noexcept { return m_timings; }

    /// The narrow phase, as the last detection left it.
    const Detect& detector() const noexcept { return m_detector; }

    // ---- Levels of the solution loop ----

    /// Loop A: new proximity zones and contact elements from configuration q. Zones inherit the
    /// penalty of the zones they overlap (same fibres and image, overlapping abscissa ranges),
    /// elements recover the friction history of the nearest committed material pair.
    void refresh_elements(const Vector& q, double lambda);

    /// Loop B: normal directions recomputed at configuration q for the same particles (the
    /// crossing / centre rule of the detection on the section directors, sign kept). Returns the
    /// largest change of direction, in radians.
    double refresh_normals(const Vector& q, double lambda);

    // ---- ConfigurationTerm ----

    /// The state of the elements at configuration q, before an assembly at q (the model calls
    /// it before every assembly): place_points(), then the response of every element (relative
    /// position, penetration, normal force, friction traction and slip), which the observers
    /// below report as the response at the last assembly.
    void prepare(const Vector& q, double lambda) {
        place_points(q, lambda);
        update_responses(q, lambda);
    }

    /// Places the particles of the moving contact elements (ContactSettings::moving_points) at
    /// configuration q: the closest approach of a crossing, the projection of a lattice point of
    /// a contact along a length, the support points along the normals. A point that moves into
    /// another element changes the pattern.
    void place_points(const Vector& q, double lambda);

    /// Per-zone adaptation of the penalty: a zone whose largest penetration at q exceeds its
    /// target gets kc' = kc phi(p_max) / phi(goal target), which keeps its largest reaction and
    /// brings its largest penetration to the goal. Returns the number of zones raised.
    int adapt_penalty(const Vector& q, double lambda);

    /// The detector's memory of its last detection (ContactDetector::save_history), for a
    /// checkpoint beside save_state(): a run resumed from both detects as the uninterrupted
    /// run does (grids and normal orientations of the zones that continue).
    void save_detection_history(std::ostream& out) const { m_detector.save_history(out); }
    void load_detection_history(std::istream& in) {
        m_detector.load_history(in);
        m_committed_detection = m_detector.history();
    }

    /// Fibres that are parts of longer lines (see ContactDetector::set_chains).
    void set_chains(std::vector<std::pair<int, double>> chains) {
        m_detector.set_chains(std::move(chains));
    }

    // ---- Observers ----

    const std::vector<ZoneState>& zones() const noexcept { return m_zones; }
    const Detection& detection() const noexcept { return m_detection; }
    geometry::PeriodicCell cell(double lambda) const { return m_cell(lambda); }

    /// Contact elements carrying a normal reaction at the last assembly.

    /// How the contact moved over the increment, from the last commit to the last assembly
    /// (solver::SteppingOptions::max_slide, max_contact_change):
    ///  - slide: the largest tangential motion |P_N (d - d_n)| of the particles of a loaded
    ///    element relative to each other since the commit, in contact steps of its zone (the
    ///    friction history is carried from one set of elements to the next within
    ///    ContactSettings::history_reach contact steps);
    ///  - changed: the share of the normal contact force carried by the pairs of fibres (with
    ///    their image) that are loaded now and were not at the commit, or were and are not now,
    ///    each counted at the state where it is loaded, over the larger of the two totals.
    ContactMotion contact_motion() const;

    /// Zones with at least one loaded element at the last assembly.
    std::size_t active_zones() const {
        std::vector<char> on(m_zones.size(), 0);
        for (const auto& c : m_elements) {
            if (c.normal_force > 0) {
                on[static_cast<std::size_t>(c.zone)] = 1;
            }
        }
        return static_cast<std::size_t>(std::count(on.begin(), on.end(), 1));
    }
    /// Largest penetration of the last assembly over its zone's target (<= 1 when respected).
    double penetration_ratio() const {
        double r = 0;
        for (const auto& c : m_elements) {
            if (!c.beyond) {
                r = std::max(r, c.penetration / m_zones[static_cast<std::size_t>(c.zone)].target);
            }
        }
        return r;
    }

    /// Particle positions of a contact element at q (x_l, and x_m through the image).
    std::pair<Vec3<double>, Vec3<double>>
    particles(const ContactElementState& c, const Vector& q, double lambda) const {
        const auto ql = m_fibres.element_vector(q, c.fibre_l, c.element_l);
        const auto qm = m_fibres.element_vector(q, c.fibre_m, c.element_m);
        const geometry::PeriodicCell cell = m_cell(lambda);
        return {
            position(ql, coefficients(c.zeta_l, c.xi_l)),
            position(qm, coefficients(c.zeta_m, c.xi_m)) + cell.translation(c.shift)};
    }

  private:
    using Coefficients = typename Particle<Element>::Coefficients;
    /// Elements below which add_to() stays on the calling thread.
    static constexpr Index parallel_items = 4;

    /// The normal of an element at q for its sections (the detection's rule on the section
    /// directors), oriented like its present normal.
    void set_normal(ContactElementState& c, const Vector& q, const geometry::PeriodicCell& cell) {
        set_normal(
            c, q, cell,
            std::sin(m_detector.settings().crossing_angle_deg * std::numbers::pi / 180));
    }
    void set_normal(
        ContactElementState& c,
        const Vector& q,
        const geometry::PeriodicCell& cell,
        double sin_switch) {
        const auto ql = m_fibres.element_vector(q, c.fibre_l, c.element_l);
        const auto qm = m_fibres.element_vector(q, c.fibre_m, c.element_m);
        const auto& el = m_fibres.fibre(c.fibre_l).element(c.element_l);
        const auto& em = m_fibres.fibre(c.fibre_m).element(c.element_m);
        const Vec3<double> old = c.normal;
        const Vec3<double> xm = em.centreline(qm, c.zeta_m) + cell.translation(c.shift);
        std::tie(c.normal, c.rule) = normal_direction(
            el.centreline(ql, c.zeta_l), director(el, ql, c.zeta_l), xm, director(em, qm, c.zeta_m),
            sin_switch, &old);
    }

    /// How a zone of the last detection is treated: the motion of its line elements (fixed:
    /// Durville's fixed particles, every element of the zone) and the share of the contact its
    /// point elements carry (ContactSettings::point_angle_blend_deg).
    struct ZoneTreatment {
        PointMotion line = PointMotion::fixed;
        double point_share = 0;
        int substeps = 1; ///< the line lattice's spacing: the contact step over this
    };

    /// The treatment of each zone of the last detection (moving_points; fixed otherwise). A
    /// zone that is not `along` is a crossing by the isolation of its closest approach at its
    /// anchor, measured like the angle of straight fibres crossing (crossing_conditioning(), sin^2
    /// of an angle: the crossing angle of the section directors, and the curvature that makes a
    /// fibre wrapped around another a contact along a length): a point contact above
    /// point_angle_deg + point_angle_blend_deg, a line contact below point_angle_deg -
    /// point_angle_blend_deg, both in between with the point share a smoothstep of that angle.
    /// The line elements pair fixed material points on one fibre with their projections on the
    /// other: onto m, unless the projection onto m is less than half as well isolated as onto l
    /// (projection_conditioning(): m is the arc wrapped around l). After the first refresh of
    /// an attempt, a zone that overlaps one of the current elements' zones (the same fibres and
    /// image, abscissae on both fibres within a step) keeps its point share.
    std::vector<ZoneTreatment>
    zone_treatments(const Vector& q, const geometry::PeriodicCell& cell) const;

    /// The elements of a line contact (a zone whose points move as projections): fixed
    /// material points of the fibre whose points are fixed (l for projection, m for
    /// projection_on_l) at the zone's two ends and at the middle of every contact step h of
    /// its abscissa between them ((j + 1/2) h: with h half an element, as the detection makes
    /// it, never a node, where the tangent of C0 elements is one-sided; on the nodes, Newton
    /// took up to 14 iterations per increment of the capstan test, 5 between them), each
    /// paired with its projection on the other centre line
    /// (placed by move_point()). The points are material and the lattice does not depend on
    /// the zone: when the distance threshold moves the zone's ends, points appear or vanish
    /// at the ends, where the fibres are a margin apart, and the inner ones stay. Each point
    /// stands for the arc of its fibre between the midpoints to its neighbours (the
    /// Gauss-point-to-segment integral of Meier, Popp and Wall over the fibre whose points are
    /// fixed, by the midpoint rule on the reference arc length): the weights sum to the
    /// zone's extent on that fibre, or to two steps in a zone at a fibre tip shorter than
    /// that (see ContactDetector::build_elements). Durville's grid on the intermediate
    /// geometry, cut by the plane normal to it, moves every inner point when a zone's end moves
    /// on the other fibre, and loop A can alternate for ever between two such grids a step
    /// apart (the paper sample, seed 3, at 48 %).
    void add_line_elements(
        const ProximityZone& z,
        int zone,
        const ZoneTreatment& treatment,
        std::vector<ContactElementState>& out) const;

    double abscissa(std::size_t f, int e, double zeta) const {
        const auto& st = m_starts[f];
        const auto k = static_cast<std::size_t>(e);
        return st[k] + 0.5 * (zeta + 1) * (st[k + 1] - st[k]);
    }

    /// The contact point of a moving element at q (solve_contact_point from its last place),
    /// its abscissae and the support points along its normal. A crossing whose centre lines
    /// have turned parallel is placed as a projection for this configuration. Returns whether
    /// a particle moved into another element (the pattern changes).
    bool move_point(ContactElementState& c, const Vector& q, const Vec3<double>& translation) const;

    /// Residual fe (and tangent ke when @p matrix) of element i at q; false when it
    /// contributes nothing.
    bool element_response(
        const Vector& q,
        const geometry::PeriodicCell& cell,
        const geometry::PeriodicCell& cell_n,
        std::size_t i,
        bool matrix,
        ElementVector& fe,
        ElementMatrix& ke) const;

    /// Residual and tangent of a moving element: the force C(p)^T f3 on the particles now in
    /// contact, f3 from the kernel with d_n the relative position of the same material points at
    /// the last commit, and the tangent C^T k3 C + C^T (k3 D - k3_slip D_n) P + H P, with P the
    /// derivatives of the contact point and support points in the DOFs (point_sensitivity), D,
    /// D_n those of d and d_n in the parameters, H those of the coefficients.
    bool moving_response(
        const Vector& q,
        const geometry::PeriodicCell& cell,
        const geometry::PeriodicCell& cell_n,
        std::size_t i,
        bool matrix,
        ElementVector& fe,
        ElementMatrix& ke) const;

    /// The sections of a moving element at q and at the last commit, and the relative
    /// positions d and d_n of its particles there.
    struct MovingJets {
        SectionJet<Element> a, b, an, bn;
        Vec3<double> d, d_n;
    };
    MovingJets moving_jets(
        const Vector& q,
        const geometry::PeriodicCell& cell,
        const geometry::PeriodicCell& cell_n,
        const ContactElementState& c) const {
        MovingJets j{
            SectionJet<Element>(m_fibres.element_vector(q, c.fibre_l, c.element_l), c.zeta_l),
            SectionJet<Element>(m_fibres.element_vector(q, c.fibre_m, c.element_m), c.zeta_m),
            SectionJet<Element>(m_fibres.element_vector(m_q_n, c.fibre_l, c.element_l), c.zeta_l),
            SectionJet<Element>(m_fibres.element_vector(m_q_n, c.fibre_m, c.element_m), c.zeta_m),
            Vec3<double>::Zero(),
            Vec3<double>::Zero()};
        j.d = j.a.particle(c.xi_l) - j.b.particle(c.xi_m) - cell.translation(c.shift);
        j.d_n = j.an.particle(c.xi_l) - j.bn.particle(c.xi_m) - cell_n.translation(c.shift);
        return j;
    }

    /// The response of every element at q (prepare()): relative positions, and for moving
    /// elements the relative position d_n of the same material points at the last commit.
    void update_responses(const Vector& q, double lambda);

    struct HistoryRecord {
        std::size_t fl, fm;
        geometry::Shift shift;
        double s_l, s_m;
        Vec3<double> e;
        Vec3<double> t; ///< the traction there
    };

    static Coefficients coefficients(double zeta, const Eigen::Vector2d& xi) {
        return Particle<Element>::coefficients(zeta, xi);
    }
    template<class V>
    static Vec3<double> position(const V& qe, const Coefficients& c) {
        return Particle<Element>::position(qe, c);
    }

    /// Section director g1 x g2 at zeta: the fibre direction of the normal rule.
    template<class V>
    static Vec3<double> director(const Element& e, const V& qe, double zeta) {
        return e.section_vector(qe, zeta, 1).cross(e.section_vector(qe, zeta, 2));
    }

    Vec3<double> relative_position(
        const Vector& q,
        const geometry::PeriodicCell& cell,
        const ContactElementState& c,
        const Coefficients& cl,
        const Coefficients& cm) const {
        return position(m_fibres.element_vector(q, c.fibre_l, c.element_l), cl)
               - position(m_fibres.element_vector(q, c.fibre_m, c.element_m), cm)
               - cell.translation(c.shift);
    }

    /// For each new element, the index of the previous element whose particles it keeps (see
    /// ContactSettings::keep_reach), or m_elements.size(). Each previous element is kept at most
    /// once. The candidate pairs (within reach, outline points within keep_angle) are matched
    /// in order of distance plus difference of weights, nearest first, whatever the order of
    /// the elements. Matched in detection order, each new element taking the nearest free
    /// previous one, two elements at the clamped end of a zone, nearly equidistant from two
    /// previous particles, took them in turn from one refresh to the next, and loop A cycled
    /// for ever (paper sample, seed 2, 82 %: residual 2.8e-6 / 2.4e-6 with the new elements).
    /// The weights tell apart elements that coincide: the end of a zone shorter than a step
    /// and its crossing point a round-off away, one weighing nothing and the other the whole
    /// zone, swapped two particles on round-off (seed 5, 88 %: 1.50e-7 / 1.52e-7).
    std::vector<std::size_t> kept_elements(const std::vector<ContactElementState>& news) const;

    // The steps of refresh_elements() (their definitions say what each does).
    void refresh_zones();
    void index_previous_elements();
    std::vector<ContactElementState>
    detected_elements(const Vector& q, const geometry::PeriodicCell& cell) const;
    void place_elements(
        std::vector<ContactElementState>& elements,
        const Vector& q,
        const geometry::PeriodicCell& cell,
        const geometry::PeriodicCell& cell_n,
        std::vector<std::pair<Coefficients, Coefficients>>& placed);
    void merge_coincident(std::vector<ContactElementState>& elements);
    void add_patch_elements(
        std::vector<ContactElementState>& elements,
        const Vector& q,
        const geometry::PeriodicCell& cell,
        const geometry::PeriodicCell& cell_n);
    /// Two closest approaches of one zone closer than this many contact steps are one root.
    static constexpr double coincident_roots = 0.01;

    static double angle(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
        return std::atan2(std::abs(a[0] * b[1] - a[1] * b[0]), a.dot(b));
    }

    /// The penalty of a new zone (and the one it counts its raises from, ZoneState::kc_n):
    /// the largest of the overlapping zones of the last detection, or the default.
    void inherit_penalty(ZoneState& z) const;

    /// The reversible slip and the traction of the history record nearest to c's material
    /// points within history_reach contact steps (zero beyond).
    std::pair<Vec3<double>, Vec3<double>> recovered_slip(const ContactElementState& c) const;

    CellFunction m_cell;
    Detect m_detector;
    std::vector<std::vector<double>> m_starts; ///< per fibre, the abscissae of element starts

    Detection m_detection;
    std::vector<std::size_t> m_keep_index;
    Detection m_committed_detection; ///< the detector's memory at the last commit
    /// Particle coefficients of each contact element (l, m): fixed while the element lives.
    std::vector<std::pair<Coefficients, Coefficients>> m_coefficients;
    std::vector<ZoneState> m_zones;
    std::vector<ZoneState> m_committed_zones;
    std::vector<ContactElementState> m_committed_elements;
    std::vector<HistoryRecord> m_history;
    /// No refresh since the last commit or revert: the next one decides each zone's treatment
    /// (point or line) afresh; the later ones of the attempt keep it (zone_motions()).
    bool m_fresh = true;

    // Work space of add_to() on threads: the response of each element.
    struct ElementWork {
        ElementVector fe;
        ElementMatrix ke;
        bool contributes = false;
    };
    mutable std::vector<ElementWork> m_work;
    std::vector<char> m_moved; ///< place_points(): per element, moved into another element
    Timings m_timings;
};

} // namespace tangle::contact

// The definitions of the larger member functions.
#include <tangle/contact/detail/fibre_contact_levels.hpp>
#include <tangle/contact/detail/fibre_contact_patch.hpp>
#include <tangle/contact/detail/fibre_contact_points.hpp>
#include <tangle/contact/detail/fibre_contact_state.hpp>
