#pragma once
/// @file
/// @brief What a quasi-static run records: one row per converged increment, the power laws
/// fitted to them, the run's result, and the files that hold them (curves.csv, summary.json,
/// the rows of a checkpoint).

#include <tangle/core/error.hpp>
#include <tangle/core/types.hpp>
#include <tangle/experiment/settings.hpp>
#include <tangle/io/checkpoint.hpp>
#include <tangle/solver/linear_solvers.hpp>
#include <tangle/solver/load_stepping.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <ostream>
#include <sstream>
#include <string>
#include <variant>
#include <vector>

namespace tangle::experiment {

/// One converged increment.
struct IncrementRow {
    int increment = 0;
    double lambda = 0; ///< the load factor (0 to 1 over the whole path)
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
    /// closest_approach over the overlaps with no loaded contact element within one element
    /// length of them on both fibres (contact::Approach::missed): the deeper overlaps beside a
    /// loaded element are the dent its point load leaves in the sections next to it, or the
    /// other side of a node of C0 elements; far below 1 - target here, a missed contact.
    double closest_missed = 1;
    double seconds = 0; ///< wall time since the start of the run
    /// Shear (Shear): the top face's displacement along x over the sample's height, and the
    /// forces along x of the top face on the fibres and of the fibres on the bottom face
    /// (they balance at equilibrium); 0 for the compression.
    double shear = 0;
    double shear_load = 0;
    double shear_load_bottom = 0;
    /// Tension (Tension): the stretch of the cell along x (its length over the initial one,
    /// minus 1); 0 otherwise.
    double stretch = 0;
    /// Compression between rigid lateral walls (Lateral::walls): the outward normal forces of
    /// the fibres on the walls x = 0, x = Lx, y = 0 and y = Ly, through contact and through
    /// the fibre ends held on them; 0 with periodic lateral conditions.
    double wall_x0 = 0, wall_x1 = 0, wall_y0 = 0, wall_y1 = 0;
    int cycle = 1;          ///< the loading cycle (1 for a monotonic path)
    bool unloading = false; ///< on the way back of its cycle
    /// The energy balance since the start (the relaxed sample): the changes of the strain
    /// energy of the fibres and of the penalty potentials (fibre-fibre and fibre-face
    /// contact), the work the friction forces took (contact::ContactTerm::
    /// friction_dissipation(), fibre-fibre and fibre-face), the energy the raises of the
    /// zones' penalties put into the potentials (contact::ContactTerm::penalty_work()), and
    /// what is left of the external work, external_work + penalty_work - elastic_energy -
    /// contact_energy - friction_dissipation - viscous_work: the error of integrating the works
    /// over the increments (trapezoidal for the faces, backward Euler for the friction), and the
    /// work of the contact forces that derive from no potential (docs/compression.md, "Energy
    /// balance").
    double elastic_energy = 0;
    double contact_energy = 0;
    double friction_dissipation = 0;
    double penalty_work = 0;
    double energy_balance = 0;
};

/// The energies of a state, the reference of the balance (IncrementRow::elastic_energy, ...).
struct EnergyState {
    double elastic = 0;     ///< strain energy of the fibres
    double contact = 0;     ///< penalty potentials
    double dissipation = 0; ///< friction dissipation so far
    double penalty = 0;     ///< penalty raises' work so far
};

/// One loading cycle of a run (Compression with cycles), from its rows.
struct CycleSummary {
    int cycle = 0;
    double peak_compression = 0;
    double peak_load = 0; ///< the load at the turn
    std::size_t peak_elements = 0, peak_zones = 0;
    /// Where the load first vanished on the way back up (interpolated between the rows on
    /// either side), NaN if it stayed positive until the face returned.
    double residual_compression = std::numeric_limits<double>::quiet_NaN();
    double dissipation = 0;                      ///< friction dissipation over the cycle
    double external_work = 0;                    ///< work of the faces over the cycle
    double penalty_work = 0;                     ///< of the penalty raises over the cycle
    std::size_t end_elements = 0, end_zones = 0; ///< at the end of the way back
    bool complete = false;                       ///< the face returned
};

/// The cycles of @p rows (those that began).
inline std::vector<CycleSummary> cycle_summaries(const std::vector<IncrementRow>& rows) {
    std::vector<CycleSummary> out;
    double d0 = 0;
    double w0 = 0;
    double p0 = 0;
    const IncrementRow* previous = nullptr;
    for (const IncrementRow& r : rows) {
        if (out.empty() || r.cycle != out.back().cycle) {
            if (previous != nullptr) {
                d0 = previous->friction_dissipation;
                w0 = previous->external_work;
                p0 = previous->penalty_work;
            }
            out.push_back({});
            out.back().cycle = r.cycle;
        }
        CycleSummary& c = out.back();
        if (!r.unloading) {
            c.peak_compression = r.compression;
            c.peak_load = r.load;
            c.peak_elements = r.active_elements;
            c.peak_zones = r.active_zones;
        } else {
            const bool first_zero = std::isnan(c.residual_compression) && r.load <= 0
                                    && previous != nullptr && previous->load > 0;
            if (first_zero) {
                const double t = previous->load / (previous->load - r.load);
                c.residual_compression =
                    previous->compression + t * (r.compression - previous->compression);
            }
            c.complete = r.compression <= 1e-12;
        }
        c.dissipation = r.friction_dissipation - d0;
        c.external_work = r.external_work - w0;
        c.penalty_work = r.penalty_work - p0;
        c.end_elements = r.active_elements;
        c.end_zones = r.active_zones;
        previous = &r;
    }
    return out;
}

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
    EnergyState energy_start; ///< the relaxed sample's, the reference of the balance
    int iterations = 0;
    double seconds = 0;
    bool resumed = false;
    /// The linear solver's work in this process (from the start, or from the resume).
    solver::LinearStats linear;
    /// Where the rest of the time went in this process: the assemblies (wall seconds of each
    /// term's forces and tangents, of placing the contact points, of building patterns) and the
    /// contact loop's refreshes (loop A's detections, loop B's normals).
    struct Phases {
        Index tangents = 0, residuals = 0, patterns = 0, patterns_kept = 0, detections = 0;
        Index normal_refreshes = 0;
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
            if (r.cycle != 1 || r.unloading) {
                break; // the first loading only
            }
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

/// "41.2 % of the target, about 6 min left": the share of the load path (the load factor)
/// reached at the last row ("of the path" for @p cycles), and the time left at the rate (load
/// factor per second of wall time) of the last quarter of the run's time, over at least its
/// last five increments. The cost of an increment grows with the compression (the contacts
/// multiply, the steps shorten), so the estimate is a lower bound early and sharpens as the
/// run goes.
inline std::string progress_share(const std::vector<IncrementRow>& rows, bool cycles = false) {
    if (rows.empty()) {
        return {};
    }
    const IncrementRow& last = rows.back();
    std::ostringstream out;
    out.setf(std::ios::fixed);
    out.precision(1);
    out << 100 * last.lambda << " % of the " << (cycles ? "path" : "target");
    std::size_t j = rows.size() >= 6 ? rows.size() - 6 : 0;
    while (j > 0 && rows[j].seconds > 0.75 * last.seconds) {
        --j;
    }
    const double dl = last.lambda - rows[j].lambda;
    const double dt = last.seconds - rows[j].seconds;
    if (rows.size() < 3 || !(dl > 0) || !(dt > 0)) {
        return out.str();
    }
    const double left = std::max(0.0, 1 - last.lambda) / (dl / dt);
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
           "contact_slide,contact_change,closest_approach,closest_approach_nominal,"
           "closest_approach_missed,shear,"
           "shear_load,shear_load_bottom,stretch,cycle,unloading,elastic_energy,contact_energy,"
           "friction_dissipation,penalty_work,energy_balance,wall_x0,wall_x1,wall_y0,wall_y1,"
           "wall_seconds\n";
}

inline void write_csv_row(std::ostream& out, const IncrementRow& r) {
    out << r.increment << ',' << r.compression << ',' << r.volume_fraction << ',' << r.load << ','
        << r.load_bottom << ',' << r.active_elements << ',' << r.active_zones << ',' << r.iterations
        << ',' << r.contact_sets << ',' << r.travel_updates << ',' << r.cuts << ','
        << r.max_penetration << ',' << r.external_work << ',' << r.viscous_work << ','
        << r.viscous_force << ',' << r.residual << ',' << r.force_scale << ',' << r.out_of_balance
        << ',' << r.contact_slide << ',' << r.contact_change << ',' << r.closest_approach << ','
        << r.closest_nominal << ',' << r.closest_missed << ',' << r.shear << ',' << r.shear_load
        << ',' << r.shear_load_bottom << ',' << r.stretch << ',' << r.cycle << ','
        << (r.unloading ? 1 : 0) << ',' << r.elastic_energy << ',' << r.contact_energy << ','
        << r.friction_dissipation << ',' << r.penalty_work << ',' << r.energy_balance << ','
        << r.wall_x0 << ',' << r.wall_x1 << ',' << r.wall_y0 << ',' << r.wall_y1 << ',' << r.seconds
        << '\n';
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
        << r.closest_approach << ' ' << r.closest_nominal << ' ' << r.lambda << ' '
        << r.elastic_energy << ' ' << r.contact_energy << ' ' << r.friction_dissipation << ' '
        << r.energy_balance << ' ' << r.shear << ' ' << r.shear_load << ' ' << r.shear_load_bottom
        << ' ' << r.stretch << ' ' << r.closest_missed << ' ' << r.penalty_work << ' ' << r.wall_x0
        << ' ' << r.wall_x1 << ' ' << r.wall_y0 << ' ' << r.wall_y1 << ' ' << std::dec << r.cycle
        << ' ' << (r.unloading ? 1 : 0) << '\n';
    out.flags(flags);
}

inline IncrementRow read_row_exact(std::istream& in) {
    IncrementRow r;
    in >> r.increment;
    r.compression = io::read_double(in);
    r.volume_fraction = io::read_double(in);
    r.load = io::read_double(in);
    r.load_bottom = io::read_double(in);
    in >> r.active_elements >> r.active_zones >> r.iterations >> r.contact_sets >> r.travel_updates
        >> r.cuts;
    r.max_penetration = io::read_double(in);
    r.external_work = io::read_double(in);
    r.viscous_work = io::read_double(in);
    r.viscous_force = io::read_double(in);
    r.residual = io::read_double(in);
    r.force_scale = io::read_double(in);
    r.out_of_balance = io::read_double(in);
    r.contact_slide = io::read_double(in);
    r.contact_change = io::read_double(in);
    r.seconds = io::read_double(in);
    r.closest_approach = io::read_double(in);
    r.closest_nominal = io::read_double(in);
    r.lambda = io::read_double(in);
    r.elastic_energy = io::read_double(in);
    r.contact_energy = io::read_double(in);
    r.friction_dissipation = io::read_double(in);
    r.energy_balance = io::read_double(in);
    r.shear = io::read_double(in);
    r.shear_load = io::read_double(in);
    r.shear_load_bottom = io::read_double(in);
    r.stretch = io::read_double(in);
    r.closest_missed = io::read_double(in);
    r.penalty_work = io::read_double(in);
    r.wall_x0 = io::read_double(in);
    r.wall_x1 = io::read_double(in);
    r.wall_y0 = io::read_double(in);
    r.wall_y1 = io::read_double(in);
    int unloading = 0;
    in >> r.cycle >> unloading;
    r.unloading = unloading != 0;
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

/// Writes summary.json: the sample, the final state, the fitted exponents, the cost.
inline void
write_summary(std::ostream& out, const CompressionSettings& s, const CompressionResult& r) {
    using detail::json_number;
    const IncrementRow last = r.rows.empty() ? IncrementRow{} : r.rows.back();
    double worst_balance = 0;
    int travel_updates = 0;
    double closest = 1;
    double nominal = 1;
    double missed = 1;
    for (const auto& row : r.rows) {
        if (row.closest_missed < missed) {
            missed = row.closest_missed;
        }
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
        << ",\n  \"final_load_bottom\": " << json_number(last.load_bottom) << ",\n  \"lateral\": \""
        << (s.lateral_walls ? "walls" : "periodic") << '"' << ",\n  \"final_wall_loads\": ["
        << json_number(last.wall_x0) << ", " << json_number(last.wall_x1) << ", "
        << json_number(last.wall_y0) << ", " << json_number(last.wall_y1) << ']'
        << ",\n  \"final_contact_elements\": " << last.active_elements
        << ",\n  \"final_contact_zones\": " << last.active_zones
        << ",\n  \"closest_approach\": " << json_number(closest)
        << ",\n  \"closest_approach_nominal\": " << json_number(nominal)
        << ",\n  \"closest_approach_missed\": " << json_number(missed)
        << ",\n  \"increments\": " << r.rows.size()
        << ",\n  \"external_work\": " << json_number(last.external_work)
        << ",\n  \"viscous_work\": " << json_number(last.viscous_work)
        << ",\n  \"elastic_energy\": " << json_number(last.elastic_energy)
        << ",\n  \"contact_energy\": " << json_number(last.contact_energy)
        << ",\n  \"friction_dissipation\": " << json_number(last.friction_dissipation)
        << ",\n  \"penalty_work\": " << json_number(last.penalty_work)
        << ",\n  \"energy_balance\": " << json_number(last.energy_balance)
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
        << ", \"patterns_kept\": " << ph.patterns_kept << ", \"detections\": " << ph.detections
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
    out << "\n  },\n  \"cycles\": [";
    const char* csep = "";
    for (const CycleSummary& c : cycle_summaries(r.rows)) {
        out << csep << "\n    {\"cycle\": " << c.cycle
            << ", \"peak_compression\": " << json_number(c.peak_compression)
            << ", \"peak_load\": " << json_number(c.peak_load)
            << ", \"peak_contact_elements\": " << c.peak_elements
            << ", \"peak_contact_zones\": " << c.peak_zones
            << ", \"residual_compression\": " << json_number(c.residual_compression)
            << ", \"friction_dissipation\": " << json_number(c.dissipation)
            << ", \"external_work\": " << json_number(c.external_work)
            << ", \"penalty_work\": " << json_number(c.penalty_work)
            << ", \"end_contact_elements\": " << c.end_elements
            << ", \"end_contact_zones\": " << c.end_zones
            << ", \"complete\": " << (c.complete ? "true" : "false") << "}";
        csep = ",";
    }
    out << "\n  ],\n  \"parameters\": {";
    const char* sep = "";
    for (const Parameter& p : parameters()) {
        if (!p.stored) {
            continue;
        }
        out << sep << '"' << p.key << "\": ";
        p.read(s, [&](const auto& v) {
            using T = std::decay_t<decltype(v)>;
            if constexpr (std::is_same_v<T, double>) {
                out << json_number(v);
            } else if constexpr (std::is_same_v<T, bool>) {
                out << (v ? "true" : "false");
            } else {
                out << v;
            }
        });
        sep = ", ";
    }
    out << "}\n}\n";
}

} // namespace tangle::experiment
