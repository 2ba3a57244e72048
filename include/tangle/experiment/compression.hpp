#pragma once
/// @file
/// @brief The compression of a random periodic sample of entangled fibres (Durville 2004,
/// "Simulation of the compression of a sample"): sample, periodic and face conditions, contact
/// between fibres and with the top and bottom faces, the top face lowered step by step.

#include <tangle/assembly/elastic_fibres.hpp>
#include <tangle/assembly/model.hpp>
#include <tangle/assembly/viscous_regularization.hpp>
#include <tangle/beam/enriched_beam.hpp>
#include <tangle/beam/two_law_kirchhoff.hpp>
#include <tangle/contact/closest_approach.hpp>
#include <tangle/contact/fibre_contact.hpp>
#include <tangle/contact/plane_contact.hpp>
#include <tangle/core/error.hpp>
#include <tangle/core/parallel.hpp>
#include <tangle/core/serialize.hpp>
#include <tangle/io/vtk_writer.hpp>
#include <tangle/sample/periodic_sample.hpp>
#include <tangle/sample/random_sample.hpp>
#include <tangle/search/cell_sweep.hpp>
#include <tangle/search/concepts.hpp>
#include <tangle/solver/contact_loop.hpp>
#include <tangle/solver/symmetric_pattern_lu.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <ostream>
#include <sstream>
#include <string>
#include <vector>

namespace tangle::experiment {

/// Every parameter of a compression run. Defaults: the paper's sample (unit box, r = 0.0166,
/// mean radius of curvature 0.27, volume fraction 0.02, friction 0.2, quadratic elements,
/// compression to 0.9); and ours where the paper says nothing: E = 1 (loads are in units of
/// E x length^2), nu = 0.3, elements of 0.025 (about the paper's 1800 nodes), largest
/// penetration 0.1 r, regularisation a quarter of it, initial penalty kc = E, reversible slip
/// 0.02 r, compression increments of 0.01 at most (adaptive: cut on failure, grown when easy),
/// no viscous regularisation.
struct CompressionSettings {
    sample::SampleParameters sample;
    double young = 1.0;
    double poisson = 0.3;
    double element_length = 0.025;
    double friction = 0.2;
    double slip = 0.02;              ///< reversible slip, fraction of the radius
    double penetration_target = 0.1; ///< fraction of the radius
    double regularization = 0.25;    ///< fraction of the penetration target
    double penalty = 0;              ///< initial kc; 0: the Young modulus
    /// Levenberg-Marquardt damping of Newton (solver::NewtonOptions::damping): the sample
    /// without contacts is held by bending alone and its twist modes are about 1e-8 of its
    /// stretching stiffness, so plain Newton steps fly off along them.
    double damping = 1e-3;
    /// Tolerance of the contact loop's levels (solver::ContactLoopOptions::tolerance), times
    /// the force scale of the state (the contact forces present, at least E r^2 / 1000).
    double loop_tolerance = 1e-4;
    /// Loop B inside Newton (solver::ContactLoopOptions::normals_in_newton): the normals are
    /// recomputed after every Newton step instead of once per converged solve (Durville's loop
    /// B, false). On the paper sample (seed 5) it reached 80 % in the time the classic loop took
    /// to 70 %, the load curves within 3 % of each other. A settings file without the key (runs
    /// started before it existed) reads as false.
    bool normals_in_newton = true;
    /// Contact points that follow the configuration inside Newton
    /// (contact::ContactSettings::moving_points): a crossing is one contact element at the
    /// closest approach of the centre lines, a contact along a length pairs its lattice points
    /// on one fibre with their projections on the other, the normals following the points.
    /// false: Durville's fixed particles.
    bool moving_points = true;
    /// Loop A keeps a contact element's particles while the new detection moves them by less
    /// than keep_reach contact steps and turns them by less than keep_angle radians
    /// (contact::ContactSettings::keep_reach, keep_angle, whose defaults these are). On the five
    /// paper samples 0.75 and 0.25 do no better: the same three reach 90 % (seeds 1, 3, 4),
    /// seed 2 goes to 89.5 % instead of 88.8 %, seed 5 to 89.2 % instead of 89.3 %, the CPU
    /// time of the five within 5 %.
    double keep_reach = 0.25;
    double keep_angle = 0.1;
    /// Viscous regularisation (assembly::ViscousRegularization), an opt-in dashpot, times E:
    /// forces viscosity E m (q - q_aff) / dc on the free DOFs, m the lumped length (times r^2 / 4
    /// on the section vectors), q_aff the last converged state carried by the affine
    /// compression of the increment, dc its compression increment. curves.csv reports the work
    /// it dissipates beside the external work. 0 (the default): none, every increment a static
    /// equilibrium; Newton follows the snaps of the sample itself (solver::NewtonOptions::
    /// damping and max_travel).
    double viscosity = 0;
    double compression = 0.9;     ///< final 1 - height / initial height
    double initial_step = 0.0025; ///< in compression
    double max_step = 0.01;
    double min_step = 1e-5;
    int output_every = 5;     ///< a ParaView frame every k increments (0: none)
    int checkpoint_every = 5; ///< a checkpoint every k increments (0: none)
    /// Stop (cleanly, with a checkpoint) after this many increments of this invocation
    /// (0: never): long runs in slices, and the resume tests.
    int stop_after = 0;
    /// Also print the contact loop's levels and Newton's iterations (std::clog).
    bool solver_verbose = false;
    std::filesystem::path output; ///< results folder (empty: no files)

    /// Throws InvalidArgument naming the first value out of range.
    void check() const {
        sample::detail::check(sample);
        require(std::isfinite(young) && young > 0, "compression: Young modulus", young, "> 0");
        require(
            std::isfinite(poisson) && poisson > -1 && poisson < 0.5, "compression: Poisson ratio",
            poisson, "in (-1, 0.5)");
        require(
            std::isfinite(element_length) && element_length > 0, "compression: element length",
            element_length, "> 0");
        require(
            std::isfinite(friction) && friction >= 0, "compression: friction coefficient", friction,
            ">= 0");
        require(std::isfinite(slip) && slip > 0, "compression: reversible slip", slip, "> 0");
        require(
            std::isfinite(penetration_target) && penetration_target > 0 && penetration_target < 1,
            "compression: penetration target (fraction of the radius)", penetration_target,
            "in (0, 1)");
        require(
            std::isfinite(regularization) && regularization > 0 && regularization <= 1,
            "compression: regularisation (fraction of the penetration target)", regularization,
            "in (0, 1]");
        require(
            std::isfinite(penalty) && penalty >= 0, "compression: initial penalty", penalty,
            ">= 0 (0: the Young modulus)");
        require(
            std::isfinite(damping) && damping >= 0, "compression: Newton damping", damping, ">= 0");
        require(
            std::isfinite(loop_tolerance) && loop_tolerance > 0 && loop_tolerance < 1,
            "compression: contact loop tolerance", loop_tolerance, "in (0, 1)");
        require(
            std::isfinite(keep_reach) && keep_reach >= 0 && keep_reach <= 2,
            "compression: keep reach (contact steps)", keep_reach, "in [0, 2]");
        require(
            std::isfinite(keep_angle) && keep_angle >= 0 && keep_angle <= 1,
            "compression: keep angle (radians)", keep_angle, "in [0, 1]");
        require(
            std::isfinite(viscosity) && viscosity >= 0, "compression: viscosity", viscosity,
            ">= 0 (0: none)");
        require(
            std::isfinite(compression) && compression > 0 && compression < 1,
            "compression: target compression", compression, "in (0, 1)");
        require(
            std::isfinite(initial_step) && initial_step > 0, "compression: first step",
            initial_step, "> 0 (a share of the height)");
        require(
            std::isfinite(min_step) && min_step > 0, "compression: smallest step", min_step,
            "> 0 (a share of the height)");
        require(
            std::isfinite(max_step) && max_step >= min_step, "compression: largest step", max_step,
            detail::concat("at least the smallest step, ", min_step));
        require(output_every >= 0, "compression: output period", output_every, ">= 0");
        require(checkpoint_every >= 0, "compression: checkpoint period", checkpoint_every, ">= 0");
        require(stop_after >= 0, "compression: stop after", stop_after, ">= 0");
    }
};

/// One converged increment.
struct IncrementRow {
    int increment = 0;
    double compression = 0;
    double volume_fraction = 0;
    double load = 0;        ///< force of the fibres on the top face (upwards), ends + contact
    double load_bottom = 0; ///< force of the fibres on the bottom face (downwards)
    std::size_t active_elements = 0;
    std::size_t active_zones = 0;
    int iterations = 0;         ///< Newton iterations of the increment (all levels of the loop)
    int contact_sets = 0;       ///< loop A passes
    int cuts = 0;               ///< failed attempts before it converged
    double max_penetration = 0; ///< largest penetration / radius, fibre-fibre contact
    double external_work = 0;   ///< work of the top face on the fibres since the start
    double viscous_work = 0;    ///< work dissipated by the viscous regularisation since the start
    /// Net z force of the viscous regularisation (as a residual, resisting): the faces balance
    /// as load - load_bottom + viscous_force = 0.
    double viscous_force = 0;
    double residual = 0; ///< out-of-balance |r| the increment converged to
    /// The force scale of the state (solver::NewtonOptions): the larger of the total
    /// magnitudes of the fibre-fibre and of the fibre-face contact forces, at least E r^2 / 1000.
    double force_scale = 0;
    /// residual / force_scale: the out-of-balance left, relative to the forces present.
    double out_of_balance = 0;
    /// How the contact moved over the increment (solver::IncrementRecord): the largest slide of
    /// a loaded contact in contact steps, the share of the contact force in pairs of fibres
    /// that opened or closed.
    double contact_slide = 0;
    double contact_change = 0;
    int travel_updates = 0; ///< contact sets rebuilt where Newton travelled half the margin
    /// Closest approach of two centre lines over the sum of their sections' extents along it
    /// (the deformed sections), found on samples independently of the contact detection
    /// (contact::closest_approach(), 8 samples per element, parts of the line within the
    /// detector's self-exclusion length not paired): 1 when no two fibres overlap,
    /// 1 - p / 2r for a deepest penetration p; far below 1 - penetration target, a contact the
    /// detection missed.
    double closest_approach = 1;
    /// The same over the sum of the nominal radii (the sections as undeformed disks): below
    /// closest_approach by the flattening of the sections where fibres press on one another.
    double closest_nominal = 1;
    double seconds = 0; ///< wall time since the start of the run
};

/// A power law y = a x^b fitted by least squares on log y against log x.
struct PowerLaw {
    double exponent = std::numeric_limits<double>::quiet_NaN();
    double prefactor = std::numeric_limits<double>::quiet_NaN();
    int points = 0;
    double from = 0; ///< range of x the fit covers
    double to = 0;
};

/// Fits y = a x^b over the rows with x in [from, to] and y > 0 (NaN below three points).
inline PowerLaw
fit_power_law(const std::vector<double>& x, const std::vector<double>& y, double from, double to) {
    PowerLaw p;
    p.from = from;
    p.to = to;
    double sx = 0;
    double sy = 0;
    double sxx = 0;
    double sxy = 0;
    for (std::size_t i = 0; i < x.size() && i < y.size(); ++i) {
        if (!(x[i] >= from && x[i] <= to && y[i] > 0 && x[i] > 0)) {
            continue;
        }
        const double lx = std::log(x[i]);
        const double ly = std::log(y[i]);
        sx += lx;
        sy += ly;
        sxx += lx * lx;
        sxy += lx * ly;
        ++p.points;
    }
    const double n = p.points;
    const double det = n * sxx - sx * sx;
    if (p.points >= 3 && det > 1e-12 * n * n) {
        p.exponent = (n * sxy - sx * sy) / det;
        p.prefactor = std::exp((sy - p.exponent * sx) / n);
    }
    return p;
}

/// What a run did.
struct CompressionResult {
    bool completed = false;
    bool interrupted = false; ///< ended on request (run_compression's stop), checkpoint written
    /// Why the increment that ended an incomplete run failed (none otherwise).
    solver::Failure failure = solver::Failure::none;
    std::string message;
    std::uint64_t seed = 0;
    std::size_t fibres = 0;
    Index nodes = 0;
    Index dofs = 0;
    std::size_t links = 0;
    double initial_volume_fraction = 0;
    std::vector<IncrementRow> rows;
    int iterations = 0;
    double seconds = 0;
    bool resumed = false;
    /// The linear solver's work in this process (from the start, or from the resume).
    solver::LinearStats linear;
    /// Where the rest of the time went in this process: the assemblies (wall seconds of each
    /// term's forces and tangents, of placing the contact points, of building patterns) and the
    /// contact loop's refreshes (loop A's detections, loop B's normals).
    struct Phases {
        Index tangents = 0, residuals = 0, patterns = 0, detections = 0, normal_refreshes = 0;
        double fibres_seconds = 0, contact_seconds = 0, faces_seconds = 0, viscous_seconds = 0;
        double prepare_seconds = 0, pattern_seconds = 0, zero_seconds = 0;
        double detect_seconds = 0, refresh_elements_seconds = 0, refresh_normals_seconds = 0;
        int threads = 1;
    } phases;
    /// Full configuration (every node's 9 coordinates) at the last converged increment, and its
    /// compression: what the checks of a finished run need (ties, faces, ParaView).
    Vector configuration;
    double final_lambda = 0;
    /// Load and active contact elements against the volume fraction: 0.05-0.15 and above 0.15.
    PowerLaw load_mid, load_high, contacts_mid, contacts_high;

    void fit() {
        std::vector<double> vf;
        std::vector<double> load;
        std::vector<double> contacts;
        for (const auto& r : rows) {
            vf.push_back(r.volume_fraction);
            load.push_back(r.load);
            contacts.push_back(static_cast<double>(r.active_elements));
        }
        load_mid = fit_power_law(vf, load, 0.05, 0.15);
        load_high = fit_power_law(vf, load, 0.15, 1.0);
        contacts_mid = fit_power_law(vf, contacts, 0.05, 0.15);
        contacts_high = fit_power_law(vf, contacts, 0.15, 1.0);
    }
};

namespace detail {

/// "41.2 % of the target, about 6 min left": the share of the target compression reached at
/// the last row, and the time left at the rate (compression per second of wall time) of the
/// last quarter of the run's time, over at least its last five increments. The cost of an
/// increment grows with the compression (the contacts multiply, the steps shorten), so the
/// estimate is a lower bound early and sharpens as the run goes.
inline std::string progress_share(const std::vector<IncrementRow>& rows, double target) {
    if (rows.empty() || !(target > 0)) {
        return {};
    }
    const IncrementRow& last = rows.back();
    std::ostringstream out;
    out.setf(std::ios::fixed);
    out.precision(1);
    out << 100 * last.compression / target << " % of the target";
    std::size_t j = rows.size() >= 6 ? rows.size() - 6 : 0;
    while (j > 0 && rows[j].seconds > 0.75 * last.seconds) {
        --j;
    }
    const double dc = last.compression - rows[j].compression;
    const double dt = last.seconds - rows[j].seconds;
    if (rows.size() < 3 || !(dc > 0) || !(dt > 0)) {
        return out.str();
    }
    const double left = std::max(0.0, target - last.compression) / (dc / dt);
    out << (left < 60 ? ", " : ", about ");
    if (left < 60) {
        out << "under 1 min";
    } else if (left < 3600) {
        out << static_cast<long>(std::lround(left / 60)) << " min";
    } else {
        const long m = std::lround(left / 60);
        out << m / 60 << " h " << m % 60 << " min";
    }
    out << " left";
    return out.str();
}

inline void write_csv_header(std::ostream& out) {
    out << "increment,compression,volume_fraction,load,load_bottom,active_contact_elements,"
           "active_zones,iterations,contact_sets,travel_updates,cuts,max_penetration,"
           "external_work,viscous_work,viscous_force,residual,force_scale,out_of_balance,"
           "contact_slide,contact_change,closest_approach,closest_approach_nominal,wall_seconds\n";
}

inline void write_csv_row(std::ostream& out, const IncrementRow& r) {
    out << r.increment << ',' << r.compression << ',' << r.volume_fraction << ',' << r.load << ','
        << r.load_bottom << ',' << r.active_elements << ',' << r.active_zones << ',' << r.iterations
        << ',' << r.contact_sets << ',' << r.travel_updates << ',' << r.cuts << ','
        << r.max_penetration << ',' << r.external_work << ',' << r.viscous_work << ','
        << r.viscous_force << ',' << r.residual << ',' << r.force_scale << ',' << r.out_of_balance
        << ',' << r.contact_slide << ',' << r.contact_change << ',' << r.closest_approach << ','
        << r.closest_nominal << ',' << r.seconds << '\n';
}

/// A row in a checkpoint, every number exact; read back by read_row_exact().
inline void write_row_exact(std::ostream& out, const IncrementRow& r) {
    const auto flags = out.flags();
    out << std::dec << r.increment << ' ' << std::hexfloat << r.compression << ' '
        << r.volume_fraction << ' ' << r.load << ' ' << r.load_bottom << ' ' << std::dec
        << r.active_elements << ' ' << r.active_zones << ' ' << r.iterations << ' '
        << r.contact_sets << ' ' << r.travel_updates << ' ' << r.cuts << ' ' << std::hexfloat
        << r.max_penetration << ' ' << r.external_work << ' ' << r.viscous_work << ' '
        << r.viscous_force << ' ' << r.residual << ' ' << r.force_scale << ' ' << r.out_of_balance
        << ' ' << r.contact_slide << ' ' << r.contact_change << ' ' << r.seconds << ' '
        << r.closest_approach << ' ' << r.closest_nominal << '\n';
    out.flags(flags);
}

inline IncrementRow read_row_exact(std::istream& in) {
    IncrementRow r;
    in >> r.increment;
    r.compression = read_double(in);
    r.volume_fraction = read_double(in);
    r.load = read_double(in);
    r.load_bottom = read_double(in);
    in >> r.active_elements >> r.active_zones >> r.iterations >> r.contact_sets >> r.travel_updates
        >> r.cuts;
    r.max_penetration = read_double(in);
    r.external_work = read_double(in);
    r.viscous_work = read_double(in);
    r.viscous_force = read_double(in);
    r.residual = read_double(in);
    r.force_scale = read_double(in);
    r.out_of_balance = read_double(in);
    r.contact_slide = read_double(in);
    r.contact_change = read_double(in);
    r.seconds = read_double(in);
    r.closest_approach = read_double(in);
    r.closest_nominal = read_double(in);
    return r;
}

/// Writes through a temporary file renamed into place, so a run killed while writing leaves the
/// previous version whole.
template<class F>
void write_atomically(const std::filesystem::path& path, F&& fill) {
    const std::filesystem::path tmp = path.string() + ".tmp";
    {
        std::ofstream out(tmp, std::ios::out | std::ios::trunc);
        require(static_cast<bool>(out), "compression: output file", tmp.string(), "writable");
        fill(out);
        out.flush();
        require(static_cast<bool>(out), "compression: writing", tmp.string(), "no write error");
    }
    std::filesystem::rename(tmp, path);
}

inline std::string json_number(double v) {
    if (!std::isfinite(v)) {
        return "null";
    }
    std::ostringstream o;
    o.precision(10);
    o << v;
    return o.str();
}

inline void write_power_law(std::ostream& out, const char* name, const PowerLaw& p) {
    out << "    \"" << name << "\": {\"exponent\": " << json_number(p.exponent)
        << ", \"prefactor\": " << json_number(p.prefactor) << ", \"points\": " << p.points
        << ", \"volume_fraction_from\": " << json_number(p.from)
        << ", \"volume_fraction_to\": " << json_number(p.to) << "}";
}

} // namespace detail

/// Writes the settings as "key value" lines (doubles exact), read back by read_settings():
/// a results folder says how it was made, and --resume needs nothing else.
inline void write_settings(std::ostream& out, const CompressionSettings& s) {
    const auto flags = out.flags();
    out << std::hexfloat;
    out << "tangle_compression_settings 2\n";
    out << "box_x " << s.sample.box.x() << "\nbox_y " << s.sample.box.y() << "\nbox_z "
        << s.sample.box.z() << "\nradius " << s.sample.radius << "\ncurvature_radius "
        << s.sample.curvature_radius << "\nvolume_fraction " << s.sample.volume_fraction
        << "\ntorsion_length " << s.sample.torsion_length << "\nwalk_step " << s.sample.walk_step
        << "\nclearance " << s.sample.clearance << "\nlook_ahead " << s.sample.look_ahead
        << "\nseed " << std::dec << s.sample.seed << std::hexfloat << "\nyoung " << s.young
        << "\npoisson " << s.poisson << "\nelement_length " << s.element_length << "\nfriction "
        << s.friction << "\nslip " << s.slip << "\npenetration_target " << s.penetration_target
        << "\nregularization " << s.regularization << "\npenalty " << s.penalty << "\ndamping "
        << s.damping << "\nloop_tolerance " << s.loop_tolerance << "\nkeep_reach " << s.keep_reach
        << "\nkeep_angle " << s.keep_angle << "\nviscosity " << s.viscosity << "\ncompression "
        << s.compression << "\ninitial_step " << s.initial_step << "\nmax_step " << s.max_step
        << "\nmin_step " << s.min_step << std::dec << "\noutput_every " << s.output_every
        << "\ncheckpoint_every " << s.checkpoint_every << "\nnormals_in_newton "
        << (s.normals_in_newton ? 1 : 0) << "\nmoving_points " << (s.moving_points ? 1 : 0) << '\n';
    out.flags(flags);
}

/// Reads what write_settings() wrote (output and stop_after are not stored).
inline CompressionSettings read_settings(std::istream& in) {
    CompressionSettings s;
    std::string key;
    int version = 0;
    in >> key >> version;
    require(
        static_cast<bool>(in) && key == "tangle_compression_settings" && version == 2,
        "compression: settings file header", tangle::detail::concat(key, ' ', version),
        "tangle_compression_settings 2 (version 1: a run of an earlier release, whose solver "
        "differs; start it afresh)");
    std::map<std::string, double*> doubles{
        {"box_x", &s.sample.box.x()},
        {"box_y", &s.sample.box.y()},
        {"box_z", &s.sample.box.z()},
        {"radius", &s.sample.radius},
        {"curvature_radius", &s.sample.curvature_radius},
        {"volume_fraction", &s.sample.volume_fraction},
        {"torsion_length", &s.sample.torsion_length},
        {"walk_step", &s.sample.walk_step},
        {"clearance", &s.sample.clearance},
        {"look_ahead", &s.sample.look_ahead},
        {"young", &s.young},
        {"poisson", &s.poisson},
        {"element_length", &s.element_length},
        {"friction", &s.friction},
        {"slip", &s.slip},
        {"penetration_target", &s.penetration_target},
        {"regularization", &s.regularization},
        {"penalty", &s.penalty},
        {"damping", &s.damping},
        {"loop_tolerance", &s.loop_tolerance},
        {"keep_reach", &s.keep_reach},
        {"keep_angle", &s.keep_angle},
        {"viscosity", &s.viscosity},
        {"compression", &s.compression},
        {"initial_step", &s.initial_step},
        {"max_step", &s.max_step},
        {"min_step", &s.min_step}};
    while (in >> key) {
        if (auto it = doubles.find(key); it != doubles.end()) {
            *it->second = read_double(in);
        } else if (key == "seed") {
            in >> s.sample.seed;
        } else if (key == "output_every") {
            in >> s.output_every;
        } else if (key == "checkpoint_every") {
            in >> s.checkpoint_every;
        } else if (key == "normals_in_newton" || key == "moving_points") {
            int flag = -1;
            in >> flag;
            require(
                !in || flag == 0 || flag == 1, "compression: settings file, " + key, flag,
                "0 or 1");
            (key == "normals_in_newton" ? s.normals_in_newton : s.moving_points) = flag == 1;
        } else {
            throw InvalidArgument(
                tangle::detail::concat("compression: settings file: unknown key '", key, "'"));
        }
        require(static_cast<bool>(in), "compression: settings file, value of", key, "a number");
    }
    s.check();
    return s;
}

/// Writes summary.json: the sample, the final state, the fitted exponents, the cost.
inline void
write_summary(std::ostream& out, const CompressionSettings& s, const CompressionResult& r) {
    using detail::json_number;
    const IncrementRow last = r.rows.empty() ? IncrementRow{} : r.rows.back();
    double worst_balance = 0;
    int travel_updates = 0;
    double closest = 1;
    double nominal = 1;
    for (const auto& row : r.rows) {
        if (row.closest_approach < closest) { // NaN: not measured (rows of old checkpoints)
            closest = row.closest_approach;
        }
        if (row.closest_nominal < nominal) {
            nominal = row.closest_nominal;
        }
        worst_balance = std::max(worst_balance, row.out_of_balance);
        travel_updates += row.travel_updates;
    }
    std::string msg;
    for (const char ch : r.message) {
        if (ch == '"' || ch == '\\') {
            msg += '\\';
        }
        msg += ch == '\n' ? ' ' : ch;
    }
    out << "{\n  \"seed\": " << s.sample.seed
        << ",\n  \"completed\": " << (r.completed ? "true" : "false") << ",\n  \"failure\": \""
        << solver::failure_name(r.failure) << "\",\n  \"message\": \"" << msg
        << "\",\n  \"fibres\": " << r.fibres << ",\n  \"nodes\": " << r.nodes
        << ",\n  \"dofs\": " << r.dofs << ",\n  \"periodic_links\": " << r.links
        << ",\n  \"initial_volume_fraction\": " << json_number(r.initial_volume_fraction)
        << ",\n  \"target_compression\": " << json_number(s.compression)
        << ",\n  \"final_compression\": " << json_number(last.compression)
        << ",\n  \"final_volume_fraction\": " << json_number(last.volume_fraction)
        << ",\n  \"final_load\": " << json_number(last.load)
        << ",\n  \"final_load_bottom\": " << json_number(last.load_bottom)
        << ",\n  \"final_contact_elements\": " << last.active_elements
        << ",\n  \"final_contact_zones\": " << last.active_zones
        << ",\n  \"closest_approach\": " << json_number(closest)
        << ",\n  \"closest_approach_nominal\": " << json_number(nominal)
        << ",\n  \"increments\": " << r.rows.size()
        << ",\n  \"external_work\": " << json_number(last.external_work)
        << ",\n  \"viscous_work\": " << json_number(last.viscous_work)
        << ",\n  \"largest_out_of_balance\": " << json_number(worst_balance)
        << ",\n  \"travel_updates\": " << travel_updates
        << ",\n  \"newton_iterations\": " << r.iterations
        << ",\n  \"wall_seconds\": " << json_number(r.seconds)
        << ",\n  \"resumed\": " << (r.resumed ? "true" : "false")
        << ",\n  \"linear_solver\": {\"factorizations\": " << r.linear.factorizations
        << ", \"analyses\": " << r.linear.analyses
        << ", \"new_patterns\": " << r.linear.new_patterns
        << ", \"embedded\": " << r.linear.embedded << ", \"solves\": " << r.linear.solves
        << ", \"analysis_seconds\": " << json_number(r.linear.analysis_seconds)
        << ", \"factorization_seconds\": " << json_number(r.linear.factorization_seconds)
        << ", \"solve_seconds\": " << json_number(r.linear.solve_seconds)
        << ", \"analysed_entries\": " << r.linear.analysed_entries
        << ", \"matrix_entries\": " << r.linear.matrix_entries << "}";
    const auto& ph = r.phases;
    out << ",\n  \"phases\": {\"threads\": " << ph.threads << ", \"tangents\": " << ph.tangents
        << ", \"residuals\": " << ph.residuals << ", \"patterns\": " << ph.patterns
        << ", \"detections\": " << ph.detections
        << ", \"normal_refreshes\": " << ph.normal_refreshes
        << ", \"fibres_seconds\": " << json_number(ph.fibres_seconds)
        << ", \"contact_seconds\": " << json_number(ph.contact_seconds)
        << ", \"faces_seconds\": " << json_number(ph.faces_seconds)
        << ", \"viscous_seconds\": " << json_number(ph.viscous_seconds)
        << ", \"prepare_seconds\": " << json_number(ph.prepare_seconds)
        << ", \"pattern_seconds\": " << json_number(ph.pattern_seconds)
        << ", \"zero_seconds\": " << json_number(ph.zero_seconds)
        << ", \"detect_seconds\": " << json_number(ph.detect_seconds)
        << ", \"refresh_elements_seconds\": " << json_number(ph.refresh_elements_seconds)
        << ", \"refresh_normals_seconds\": " << json_number(ph.refresh_normals_seconds)
        << "},\n  \"fits\": {\n";
    detail::write_power_law(out, "load_5_15", r.load_mid);
    out << ",\n";
    detail::write_power_law(out, "load_above_15", r.load_high);
    out << ",\n";
    detail::write_power_law(out, "contacts_5_15", r.contacts_mid);
    out << ",\n";
    detail::write_power_law(out, "contacts_above_15", r.contacts_high);
    out << "\n  },\n  \"parameters\": {\"box\": [" << json_number(s.sample.box.x()) << ", "
        << json_number(s.sample.box.y()) << ", " << json_number(s.sample.box.z())
        << "], \"radius\": " << json_number(s.sample.radius)
        << ", \"curvature_radius\": " << json_number(s.sample.curvature_radius)
        << ", \"volume_fraction\": " << json_number(s.sample.volume_fraction)
        << ", \"young\": " << json_number(s.young) << ", \"poisson\": " << json_number(s.poisson)
        << ", \"element_length\": " << json_number(s.element_length)
        << ", \"friction\": " << json_number(s.friction)
        << ", \"penetration_target\": " << json_number(s.penetration_target)
        << ", \"damping\": " << json_number(s.damping)
        << ", \"loop_tolerance\": " << json_number(s.loop_tolerance)
        << ", \"keep_reach\": " << json_number(s.keep_reach)
        << ", \"keep_angle\": " << json_number(s.keep_angle)
        << ", \"moving_points\": " << (s.moving_points ? "true" : "false")
        << ", \"viscosity\": " << json_number(s.viscosity)
        << ", \"normals_in_newton\": " << (s.normals_in_newton ? "true" : "false") << "}\n}\n";
}

/// What the caller of run_compression() can do while it runs.
struct RunHooks {
    /// Set (a signal handler, another thread) to end the run after the next converged
    /// increment, with a checkpoint there (CompressionResult::interrupted). Null: never.
    const std::atomic<bool>* stop = nullptr;
    /// Called after each periodic checkpoint (CompressionSettings::checkpoint_every, and the
    /// end of a --stop-after slice) is written: summary.json and curves.csv then hold the run
    /// so far (plots refreshed, results copied). Not called at the end of the run.
    std::function<void()> checkpoint;
};

/// Runs the compression of one sample. Progress: one line per converged increment on
/// @p progress (if not null). Files (if settings.output is set), written as the run goes:
/// settings.txt; curves.csv (one row per increment, flushed); fibres.pvd (fibres with radius and
/// section vectors) and contacts.pvd (each loaded contact element as a segment between its
/// particles, with its normal reaction and friction force) every output_every increments and at
/// the end; checkpoint.txt every checkpoint_every increments (and at a clean stop);
/// summary.json at the end. With @p resume the run continues from output/checkpoint.txt (same
/// settings, which the caller reads back with read_settings()), rewriting curves.csv up to
/// the checkpoint: the curve is the one of an uninterrupted run. Every value is checked and
/// the output folder tried before any work. Non-convergence ends the run at its last converged
/// increment with completed = false and the reason; every file is kept.
///
/// Linear: the sparse solver of Newton's steps (solver::LinearSolver; the default,
/// solver::SymmetricPatternLu, keeps the symmetric pattern of the tangent; solver::Lu pivots
/// by rows). Broad: the broad phase of the contact detection (its default, the CellSweep of
/// the instruction set the translation unit is built for, also keeps the instantiations of
/// units built with different flags apart).
template<
    beam::BeamElement Element = beam::QuadraticBeam,
    solver::LinearSolver Linear = solver::SymmetricPatternLu,
    search::BroadPhase Broad = search::CellSweep>
CompressionResult run_compression(
    const CompressionSettings& s,
    std::ostream* progress = nullptr,
    bool resume = false,
    const RunHooks& hooks = {}) {
    using clock = std::chrono::steady_clock;
    s.check();
    const bool files = !s.output.empty();
    require(!resume || files, "compression: resume without an output folder", "", "a folder");
    std::ifstream checkpoint_in;
    if (files) {
        std::error_code ec;
        std::filesystem::create_directories(s.output, ec);
        const std::filesystem::path probe = s.output / ".tangle-write-test";
        {
            std::ofstream t(probe);
            require(
                static_cast<bool>(t), "compression: output folder", s.output.string(),
                "a folder that can be created and written");
        }
        std::filesystem::remove(probe, ec);
        if (resume) {
            checkpoint_in.open(s.output / "checkpoint.txt");
            require(
                static_cast<bool>(checkpoint_in), "compression: checkpoint",
                (s.output / "checkpoint.txt").string(), "an existing checkpoint to resume from");
        }
    }
    auto t0 = clock::now();
    CompressionResult res;
    res.seed = s.sample.seed;
    const sample::RandomSample smp = sample::generate_sample(s.sample);
    const beam::TwoLawKirchhoff<double> mat(s.young, s.poisson);
    assembly::ElasticFibres<Element> fibres(
        sample::mesh_sample<Element>(smp, s.element_length, mat));
    const Vector ref = fibres.reference();
    assembly::DofMap dofs(fibres.dofs());
    sample::apply_sample_conditions(dofs, fibres, ref, smp, s.compression);
    // The z DOFs of the fibre ends held on the bottom and top faces: their reactions are the
    // part of the face loads that does not go through fibre-face contact.
    std::vector<Index> bottom_ends;
    std::vector<Index> top_ends;
    for (std::size_t f = 0; f < smp.fibres.size(); ++f) {
        const auto& path = smp.fibres[f];
        const int last = fibres.fibre(f).nodes() - 1;
        for (const auto& [face, node] :
             {std::pair{path.start_face, 0}, std::pair{path.end_face, last}}) {
            if (face.axis == 2) {
                (face.side == 0 ? bottom_ends : top_ends).push_back(fibres.dof(f, node, 2));
            }
        }
    }
    res.fibres = fibres.fibres();
    res.nodes = fibres.nodes();
    res.links = smp.links.size();
    res.initial_volume_fraction = smp.volume_fraction;

    const double r = s.sample.radius;
    const Vec3<double> box = s.sample.box;
    const double h0 = box.z();
    const double c = s.compression;
    auto cell = [box, h0, c](double lambda) {
        Vec3<double> l = box;
        l.z() = h0 * (1 - c * lambda);
        return geometry::PeriodicCell(l, {true, true, false});
    };
    contact::ContactSettings cs;
    cs.penalty = s.penalty > 0 ? s.penalty : s.young;
    cs.penetration_target = s.penetration_target;
    cs.keep_reach = s.keep_reach;
    cs.keep_angle = s.keep_angle;
    cs.moving_points = s.moving_points;
    const contact::RegularizedPenalty law(s.regularization * s.penetration_target * r);
    const contact::RegularizedCoulomb coulomb(s.friction, s.slip * r);
    using Fibres = contact::FibreContact<
        Element, contact::RegularizedPenalty, contact::RegularizedCoulomb, Broad>;
    using Faces =
        contact::PlaneContact<Element, contact::RegularizedPenalty, contact::RegularizedCoulomb>;
    contact::DetectionSettings ds;
    ds.anchor_crossings = true;
    Fibres between(fibres, cell, law, coulomb, cs, ds);
    std::vector<std::pair<int, double>> chains;
    bool overlap_reported = false; // a missed contact was reported and is still there
    {
        // All fibres are parts of one line: no contact across the junctions of the line.
        for (const auto& f : smp.fibres) {
            chains.emplace_back(0, f.line_offset);
        }
        between.set_chains(chains);
    }
    const contact::RigidPlane bottom{{0, 0, 0}, {0, 0, 1}, {0, 0, 0}};
    const contact::RigidPlane top{{0, 0, h0}, {0, 0, -1}, {0, 0, -c * h0}};
    // Every fibre point has contact with both faces; the ends held on a face and the parts near
    // them start closer than r to it, and that initial penetration is left unresisted.
    contact::PlaneContactSettings where;
    where.initial_penetration_free = true;
    Faces faces(fibres, {bottom, top}, law, coulomb, cs, where);
    // The viscous forces resist the motion relative to the affine compression of the box (z
    // scaled by the height's ratio), not the mean flow: the faces then see no systematic
    // viscous force.
    auto affine = [c](const Vector& qn, double ln, double l, Vector& qref) {
        qref = qn;
        const double ratio = (1 - c * l) / (1 - c * ln);
        for (Index i = 2; i < qref.size(); i += 9) {
            qref[i] *= ratio;
        }
    };
    assembly::ViscousRegularization viscous(fibres.lumped_mass(), s.viscosity * s.young, c, affine);
    using Viscous = assembly::ViscousRegularization;
    assembly::Model<assembly::ElasticFibres<Element>, Fibres, Faces, Viscous> model(
        std::move(dofs), ref, fibres, between, faces, std::move(viscous));
    res.dofs = model.size();

    // The tangent has a symmetric pattern and a skew part of about 1e-3 (slipping contacts):
    // LU on that pattern without row exchanges, half the factorisation time of SparseLU's.
    solver::Factorization<Linear> lin;
    // The contact set changes the pattern about every other factorisation (loop A, contact
    // points that move into another element, contacts that open and close), mostly among pairs
    // of elements met before: a pattern inside the analysed one, or whose union with it has at
    // most 10 % more entries, reuses or widens the analysis. Seed 1 to 90 %: 401 analyses for
    // 2403 factorisations instead of 1065 for 2396, 118.7 s instead of 139.8 (0.25: 350
    // analyses, 124.9 s; 0.5: 355, 128.6 s, the zeros' fill costing more than the analyses
    // saved).
    lin.set_pattern_slack(0.1);

    std::ofstream csv;
    std::unique_ptr<io::PvdSeries> fibre_series;
    std::unique_ptr<io::PvdSeries> contact_series;
    auto write_progress_files = [&]() {
        res.fit();
        res.seconds = std::chrono::duration<double>(clock::now() - t0).count();
        res.linear = lin.stats();
        const auto& as = model.assembly_stats();
        const auto& ct = model.template term<Fibres>().timings();
        auto& ph = res.phases;
        ph.tangents = as.tangents;
        ph.residuals = as.residuals;
        ph.patterns = as.patterns;
        ph.detections = ct.element_refreshes;
        ph.normal_refreshes = ct.normal_refreshes;
        ph.fibres_seconds = as.term_seconds[0];
        ph.contact_seconds = as.term_seconds[1];
        ph.faces_seconds = as.term_seconds[2];
        ph.viscous_seconds = as.term_seconds[3];
        ph.prepare_seconds = as.prepare_seconds;
        ph.pattern_seconds = as.pattern_seconds;
        ph.zero_seconds = as.zero_seconds;
        ph.detect_seconds = ct.detect_seconds;
        ph.refresh_elements_seconds = ct.refresh_elements_seconds;
        ph.refresh_normals_seconds = ct.refresh_normals_seconds;
        ph.threads = parallel::threads();
        if (!files) {
            return;
        }
        detail::write_atomically(
            s.output / "summary.json", [&](std::ostream& o) { write_summary(o, s, res); });
    };
    auto frame = [&](const Vector& qr, double lambda) {
        if (!fibre_series) {
            return;
        }
        Vector qf;
        model.expand(qr, lambda, qf);
        fibre_series->add(c * lambda, io::fibres_polydata(fibres, qf, ref));
        io::PolyData cd;
        io::PointArray rn{"normal_reaction", 1, {}};
        io::PointArray ft{"force_on_l", 3, {}};
        const auto& t = model.template term<Fibres>();
        for (const auto& e : t.elements()) {
            if (!(e.normal_force > 0)) {
                continue;
            }
            const auto [xl, xm] = t.particles(e, qf, lambda);
            const Index a = static_cast<Index>(cd.points.size());
            cd.points.push_back(xl);
            cd.points.push_back(xm);
            cd.lines.push_back({a, a + 1});
            const Vec3<double> f = e.force_on_l();
            for (int k = 0; k < 2; ++k) {
                rn.values.push_back(e.weight * e.normal_force);
                for (int j = 0; j < 3; ++j) {
                    ft.values.push_back(k == 0 ? f[j] : -f[j]);
                }
            }
        }
        cd.point_data = {std::move(rn), std::move(ft)};
        contact_series->add(c * lambda, cd);
    };

    Vector q = model.initial_guess();
    double lambda0 = 0;
    solver::SteppingState state;
    std::vector<double> frame_times;
    if (resume) {
        std::string tag;
        int version = 0;
        std::uint64_t seed = 0;
        Index n = 0;
        checkpoint_in >> tag >> version >> seed >> n;
        require(
            static_cast<bool>(checkpoint_in) && tag == "tangle_compression_checkpoint"
                && version == 14,
            "compression: checkpoint header", tangle::detail::concat(tag, ' ', version),
            "tangle_compression_checkpoint 14 (older versions: runs of an earlier release, whose "
            "solver differs; start them afresh)");
        require(
            seed == s.sample.seed && n == model.size(), "compression: checkpoint of seed", seed,
            "the seed and size of the sample of these settings");
        lambda0 = read_double(checkpoint_in);
        state.step = read_double(checkpoint_in);
        state.lambda_previous = read_double(checkpoint_in);
        int have = 0;
        checkpoint_in >> have >> state.increments >> res.iterations;
        state.have_previous = have != 0;
        const double seconds_before = read_double(checkpoint_in);
        q = read_vector(checkpoint_in);
        state.q_previous = read_vector(checkpoint_in);
        std::size_t rows = 0;
        checkpoint_in >> rows;
        for (std::size_t i = 0; i < rows && checkpoint_in; ++i) {
            res.rows.push_back(detail::read_row_exact(checkpoint_in));
        }
        const Vector frames = read_vector(checkpoint_in);
        frame_times.assign(frames.begin(), frames.end());
        model.template term<Fibres>().load_state(checkpoint_in);
        model.template term<Faces>().load_state(checkpoint_in);
        model.template term<Fibres>().load_detection_history(checkpoint_in);
        lin.restore_analysis(checkpoint_in);
        require(
            static_cast<bool>(checkpoint_in) && q.size() == model.size()
                && state.q_previous.size() == model.size(),
            "compression: checkpoint", (s.output / "checkpoint.txt").string(),
            "complete (it is truncated or corrupt)");
        state.commit_start = false;
        res.resumed = true;
        // The viscous term's reference is the checkpoint's state (its only history), and its
        // work so far the last row's.
        {
            Vector qf;
            model.expand(q, lambda0, qf);
            auto& v = model.template term<Viscous>();
            v.commit(qf, lambda0);
            v.set_dissipated_work(res.rows.empty() ? 0.0 : res.rows.back().viscous_work);
        }
        t0 -= std::chrono::duration_cast<clock::duration>(
            std::chrono::duration<double>(seconds_before));
    }
    if (files) {
        detail::write_atomically(
            s.output / "settings.txt", [&](std::ostream& o) { write_settings(o, s); });
        csv.open(s.output / "curves.csv", std::ios::out | std::ios::trunc);
        require(
            static_cast<bool>(csv), "compression: output file", (s.output / "curves.csv").string(),
            "writable");
        csv.precision(12);
        detail::write_csv_header(csv);
        for (const auto& row : res.rows) {
            detail::write_csv_row(csv, row);
        }
        csv.flush();
        if (s.output_every > 0) {
            fibre_series = std::make_unique<io::PvdSeries>(s.output / "fibres.pvd");
            contact_series = std::make_unique<io::PvdSeries>(s.output / "contacts.pvd");
            for (const double t : frame_times) {
                fibre_series->adopt(t);
                contact_series->adopt(t);
            }
        }
    }

    solver::SteppingOptions so;
    so.initial_step = s.initial_step / c;
    so.max_step = s.max_step / c;
    so.min_step = s.min_step / c;
    so.extrapolate = true; // the sample keeps moving the way it moved
    // An increment of the contact loop takes one Newton solve per pass of loop B (four to six
    // passes, two to four iterations each): up to 30 iterations is an easy one.
    so.easy_iterations = 30;
    solver::NewtonOptions no;
    no.max_iterations = 30;
    // Equilibrium is measured against the forces present (the fibre-fibre and the face
    // contact forces), with a floor of 1e-3 E r^2 (the face loads at 0.5 % compression).
    no.force_scale = 1e-3 * s.young * r * r;
    no.residual_tolerance = 1e-8;
    no.damping = s.damping;
    // A Newton solve stops once a point of a section outline has travelled half the
    // detection's margin, by the centre line's motion or the section's turn (the contact set is
    // rebuilt there and Newton goes on): two fibres out of the detection's reach then cannot
    // come into contact unseen within one solve, and the particles of a contact element stay
    // near where the detection placed them.
    no.max_travel = ds.margin * r;
    {
        auto w = fibres.surface_travel(model.dofs());
        no.travel = solver::MaxAbsOver{std::move(w.indices), std::move(w.weights)};
    }
    solver::ContactLoopOptions loop;
    // The levels of the loop accept a state whose residual with refreshed contact elements is
    // below loop_tolerance (by default 1e-4) times that force scale, the stepper none out of
    // balance by more than 1e-4 of it.
    loop.tolerance = s.loop_tolerance;
    loop.normals_in_newton = s.normals_in_newton;
    loop.verbose = s.solver_verbose;
    no.verbose = s.solver_verbose;

    if (!resume) {
        // Relaxation at lambda = 0: a sample generated without steering starts with
        // interpenetrating fibres; the contact loop pushes them apart (raising each zone's
        // penalty until its largest penetration is within the target) before any compression.
        // A steered sample has none and this takes no Newton iteration.
        solver::NewtonOptions relax = no;
        relax.max_travel = 0;
        relax.max_iterations = 200;
        solver::ContactLoopOptions rl = loop;
        rl.max_element_updates = 50;
        rl.max_normal_updates = 40;
        const auto rr = solver::solve_contact_step(model, q, 0.0, lin, relax, rl);
        if (progress != nullptr) {
            *progress << "sample " << s.sample.seed << ": " << res.fibres << " fibres, "
                      << res.nodes << " nodes, " << res.dofs << " free DOFs, volume fraction "
                      << smp.volume_fraction << "; initial overlaps relaxed "
                      << (rr.converged ? "" : "NOT ") << "in " << rr.iterations
                      << " Newton iterations" << std::endl;
        }
        if (!rr.converged) {
            res.message = "relaxation of the initial overlaps failed: " + rr.message;
            write_progress_files();
            return res;
        }
        model.commit(q, 0.0);
        if (s.output_every > 0) {
            frame(q, 0.0);
            frame_times.push_back(0.0);
        }
    } else if (progress != nullptr) {
        *progress << "sample " << s.sample.seed << ": resumed at increment " << state.increments
                  << ", compression " << c * lambda0 << std::endl;
    }
    const double vf0 = smp.volume_fraction;
    int this_run = 0;
    auto save_checkpoint = [&](const Vector& qr, double lambda) {
        if (!files) {
            return;
        }
        detail::write_atomically(s.output / "checkpoint.txt", [&](std::ostream& o) {
            o << "tangle_compression_checkpoint 14 " << s.sample.seed << ' ' << qr.size() << '\n';
            o << std::hexfloat << lambda << ' ' << state.step << ' ' << state.lambda_previous
              << '\n';
            o << std::dec << (state.have_previous ? 1 : 0) << ' ' << state.increments << ' '
              << res.iterations << '\n';
            o << std::hexfloat << std::chrono::duration<double>(clock::now() - t0).count() << '\n';
            o << std::dec;
            write_vector(o, qr);
            write_vector(o, state.have_previous ? state.q_previous : qr);
            o << res.rows.size() << '\n';
            for (const auto& row : res.rows) {
                detail::write_row_exact(o, row);
            }
            write_vector(
                o, Eigen::Map<const Vector>(
                       frame_times.data(), static_cast<Index>(frame_times.size())));
            model.template term<Fibres>().save_state(o);
            model.template term<Faces>().save_state(o);
            model.template term<Fibres>().save_detection_history(o);
            lin.save_analysis(o);
        });
    };
    if (!resume) {
        save_checkpoint(q, 0.0);
    }
    solver::SteppingOptions run_opt = so;
    if (s.stop_after > 0) {
        run_opt.max_increments = s.stop_after;
    }
    run_opt.stop = hooks.stop;
    // An increment whose converged state has two fibres closer than one radius between their
    // centre lines (the audit's ratio below 1/2: one passed into the other, which no contact
    // element of the set resists) is not an equilibrium of the sample: it is refused, and the
    // stepper cuts it.
    // The audit of the last converged attempt, which the increment's record reuses.
    contact::Approach audit;
    auto contact_step = [&](auto& p, Vector& x, double l) {
        solver::NewtonReport nr = solver::solve_contact_step(p, x, l, lin, no, loop);
        if (nr.converged) {
            Vector full;
            p.expand(x, l, full);
            const auto& t = p.template term<Fibres>();
            audit = contact::closest_approach(
                t.fibres(), full, t.cell(l), chains, ds.self_exclusion_radii * s.sample.radius);
            const contact::Approach& a = audit;
            if (a.ratio < 0.5) {
                nr.converged = false;
                nr.failure = solver::Failure::refused;
                nr.message = tangle::detail::concat(
                    "fibres ", a.fibre_a, " (s = ", a.s_a, ") and ", a.fibre_b, " (s = ", a.s_b,
                    ") passed into each other: their sections overlap by ", 2 * (1 - a.ratio),
                    " r");
            }
        }
        return nr;
    };
    const auto rep = solver::solve_incremental_with(
        model, q, lambda0, run_opt, contact_step,
        [&](const solver::IncrementRecord& rec, const Vector& qr) {
            IncrementRow row;
            row.increment = rec.index;
            row.compression = c * rec.lambda;
            row.volume_fraction = vf0 / (1 - row.compression);
            // Forces of the converged state: r_i at a prescribed DOF is the force the fibres
            // exert on their support there.
            const Vector& rf = model.full_residual(qr, rec.lambda);
            const auto& f = model.template term<Faces>();
            row.load = f.force_on_plane(1).z();
            row.load_bottom = -f.force_on_plane(0).z();
            for (const Index i : top_ends) {
                row.load -= rf[i];
            }
            for (const Index i : bottom_ends) {
                row.load_bottom += rf[i];
            }
            const auto& t = model.template term<Fibres>();
            row.active_elements = t.active_elements();
            row.active_zones = t.active_zones();
            row.max_penetration = t.penetration_ratio() * s.penetration_target;
            {
                const contact::Approach& a = audit; // of this converged state (contact_step)
                row.closest_approach = a.ratio;
                row.closest_nominal = a.nominal;
                // Twice the target between two centre lines: a contact the detection missed
                // (the penalty keeps every detected one within the target). Said once per
                // episode; curves.csv has the value of every increment.
                const double deep = 1 - s.penetration_target;
                const bool missed = a.ratio < deep;
                if (missed && !overlap_reported && progress != nullptr) {
                    *progress << "sample " << s.sample.seed << ": warning: fibres " << a.fibre_a
                              << " (s = " << a.s_a << ") and " << a.fibre_b << " (s = " << a.s_b
                              << ") overlap by " << 2 * (1 - a.ratio)
                              << " r, more than twice the penetration target: a contact the "
                                 "detection missed\n";
                    // What the detection holds for that pair, for the diagnosis: each zone's
                    // intervals, penetration and elements (the s range on both fibres).
                    const auto& zones = t.zones();
                    int listed = 0;
                    for (std::size_t z = 0; z < zones.size(); ++z) {
                        const auto& zs = zones[z];
                        const bool pair = (zs.fibre_l == a.fibre_a && zs.fibre_m == a.fibre_b)
                                          || (zs.fibre_l == a.fibre_b && zs.fibre_m == a.fibre_a);
                        if (!pair) {
                            continue;
                        }
                        int count = 0;
                        int loaded = 0;
                        double lo_l = 1e300, hi_l = -1e300, lo_m = 1e300, hi_m = -1e300;
                        for (const auto& e : t.elements()) {
                            if (e.zone != static_cast<int>(z)) {
                                continue;
                            }
                            ++count;
                            loaded += e.normal_force > 0 ? 1 : 0;
                            lo_l = std::min(lo_l, e.s_l);
                            hi_l = std::max(hi_l, e.s_l);
                            lo_m = std::min(lo_m, e.s_m);
                            hi_m = std::max(hi_m, e.s_m);
                        }
                        *progress << "  zone " << z << ": fibre " << zs.fibre_l << " on [" << zs.a_l
                                  << ", " << zs.b_l << "], fibre " << zs.fibre_m << " on ["
                                  << zs.a_m << ", " << zs.b_m << "], image (" << zs.shift[0] << ", "
                                  << zs.shift[1] << ", " << zs.shift[2] << "), largest penetration "
                                  << zs.max_penetration / s.sample.radius << " r, " << count
                                  << " elements (" << loaded << " loaded)";
                        if (count > 0) {
                            *progress << " at s_l in [" << lo_l << ", " << hi_l << "], s_m in ["
                                      << lo_m << ", " << hi_m << "]";
                        }
                        *progress << '\n';
                        ++listed;
                    }
                    if (listed == 0) {
                        *progress << "  no proximity zone holds that pair\n";
                    }
                }
                overlap_reported = missed;
            }
            // The top face moves down by h0 c dlambda: trapezoidal work of its load.
            const IncrementRow before = res.rows.empty() ? IncrementRow{} : res.rows.back();
            row.external_work =
                before.external_work
                + 0.5 * (before.load + row.load) * h0 * (row.compression - before.compression);
            const auto& visc = model.template term<Viscous>();
            row.viscous_work = visc.dissipated_work();
            for (Index i = 2; i < visc.last_forces().size(); i += 9) {
                row.viscous_force += visc.last_forces()[i];
            }
            row.residual = rec.residual;
            // The forces present at the accepted state (NewtonOptions: the largest of the
            // contact terms' total force and the floor), and the out-of-balance against them.
            row.force_scale = rec.force_scale;
            row.out_of_balance = rec.out_of_balance;
            row.contact_slide = rec.contact_slide;
            row.contact_change = rec.contact_change;
            row.travel_updates = rec.travel_updates;
            row.iterations = rec.iterations;
            row.contact_sets = rec.contact_sets;
            row.cuts = rec.cuts;
            row.seconds = std::chrono::duration<double>(clock::now() - t0).count();
            res.rows.push_back(row);
            res.iterations += rec.iterations;
            ++this_run;
            if (csv.is_open()) {
                detail::write_csv_row(csv, row);
                csv.flush();
            }
            if (progress != nullptr) {
                *progress << "increment " << row.increment << ": compression " << row.compression
                          << ", volume fraction " << row.volume_fraction << ", load " << row.load
                          << " (bottom " << row.load_bottom << "), contact elements "
                          << row.active_elements << " (zones " << row.active_zones << "), Newton "
                          << row.iterations << ", " << row.seconds << " s, "
                          << detail::progress_share(res.rows, s.compression);
                if (s.viscosity > 0) {
                    *progress << ", viscous work " << row.viscous_work << " (external "
                              << row.external_work << ")";
                }
                *progress << std::endl;
            }
            if (s.output_every > 0 && rec.index % s.output_every == 0) {
                frame(qr, rec.lambda);
                frame_times.push_back(c * rec.lambda);
            }
            const bool end_of_slice = s.stop_after > 0 && this_run >= s.stop_after;
            if (end_of_slice || (s.checkpoint_every > 0 && rec.index % s.checkpoint_every == 0)) {
                save_checkpoint(qr, rec.lambda);
                write_progress_files();
                if (files && hooks.checkpoint) {
                    hooks.checkpoint();
                }
            }
        },
        state);
    const bool stopped =
        (s.stop_after > 0 && this_run >= s.stop_after && !rep.completed) || rep.interrupted;
    // The last state's frame, unless it has one (a frame period that divides the last
    // increment, or a finished run resumed: its last frame is already this state).
    const bool last_framed = !frame_times.empty() && frame_times.back() == c * rep.lambda;
    if (s.output_every > 0 && !stopped && !res.rows.empty() && !last_framed
        && res.rows.back().increment % s.output_every != 0) {
        frame(q, rep.lambda);
        frame_times.push_back(c * rep.lambda);
    }
    model.expand(q, rep.lambda, res.configuration);
    res.final_lambda = rep.lambda;
    res.completed = rep.completed;
    if (rep.completed) {
        res.message = "target compression reached";
    } else if (rep.interrupted) {
        res.interrupted = true;
        res.message = tangle::detail::concat(
            "interrupted after increment ", state.increments,
            " (a checkpoint written there); "
            "--resume continues");
    } else if (stopped) {
        res.message = tangle::detail::concat(
            "stopped after ", this_run, " increments as asked; --resume continues");
    } else if (!rep.failed_reason.empty()) {
        // In the user's terms: compression (1 - h/h0) rather than the load factor.
        res.message = tangle::detail::concat(
            "the increment to compression ", c * rep.failed_target, " failed (", rep.failed_reason,
            ") with a step of ", c * rep.failed_step,
            "; a smaller step would be below the smallest, ", s.min_step);
        res.failure = rep.failure;
    } else {
        res.message = rep.message;
        res.failure = rep.failure;
    }
    if (!stopped || rep.interrupted) {
        save_checkpoint(q, rep.lambda);
    }
    write_progress_files();
    if (progress != nullptr) {
        *progress << "sample " << s.sample.seed << ": " << res.message << "; compression "
                  << (res.rows.empty() ? 0.0 : res.rows.back().compression) << " in "
                  << res.rows.size() << " increments, " << res.iterations << " Newton iterations, "
                  << res.seconds << " s" << std::endl;
        const solver::LinearStats& ls = res.linear;
        *progress << "sample " << s.sample.seed << ": linear solver: " << ls.factorizations
                  << " factorisations (" << ls.factorization_seconds << " s), " << ls.analyses
                  << " symbolic analyses (" << ls.analysis_seconds << " s; " << ls.embedded
                  << " of " << ls.new_patterns << " new patterns on an analysed superset), "
                  << ls.solves << " solves (" << ls.solve_seconds << " s)" << std::endl;
        const auto& ph = res.phases;
        *progress << "sample " << s.sample.seed << ": assembly on " << ph.threads
                  << " thread(s): " << ph.tangents << " tangents and " << ph.residuals
                  << " residuals (fibres " << ph.fibres_seconds << " s, contact "
                  << ph.contact_seconds << " s, points " << ph.prepare_seconds << " s, patterns "
                  << ph.pattern_seconds << " s); " << ph.detections << " detections ("
                  << ph.detect_seconds << " s of " << ph.refresh_elements_seconds << " s)"
                  << std::endl;
    }
    return res;
}

} // namespace tangle::experiment
