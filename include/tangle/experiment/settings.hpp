#pragma once
/// @file
/// @brief The parameters of a quasi-static run of a random periodic sample (the sample, the
/// material, the contact, the stepping, the output), their checks and their settings file.

#include <tangle/core/error.hpp>
#include <tangle/io/checkpoint.hpp>
#include <tangle/sample/random_sample.hpp>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <exception>
#include <filesystem>
#include <istream>
#include <limits>
#include <ostream>
#include <sstream>
#include <string>
#include <string_view>
#include <system_error>
#include <type_traits>
#include <utility>
#include <variant>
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
    /// to 70 %, the load curves within 3 % of each other.
    bool normals_in_newton = true;
    /// Contact points that follow the configuration inside Newton
    /// (contact::ContactSettings::moving_points): a crossing is one contact element at the
    /// closest approach of the centre lines, a contact along a length pairs its lattice points
    /// on one fibre with their projections on the other, the normals following the points.
    /// false: Durville's fixed particles.
    bool moving_points = true;
    /// Patch elements beside each loaded crossing (contact::ContactSettings::crossing_patch).
    bool crossing_patch = true;
    /// Loop A keeps a contact element's particles while the new detection moves them by less
    /// than keep_reach contact steps and turns them by less than keep_angle radians
    /// (contact::ContactSettings::keep_reach, keep_angle, whose defaults these are).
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
    double compression = 0.9; ///< final 1 - height / initial height
    /// Compression-unloading cycles (0: one monotonic compression to `compression`): the top
    /// face down to each peak and back up to its start, the peaks evenly spaced from
    /// first_peak to compression (one cycle: to compression).
    int cycles = 0;
    double first_peak = 0.5;
    /// Simple shear after the compression (0: none; experiment::Shear): the top face, held at
    /// the compression reached, moved along x by shear x its height.
    double shear = 0;
    /// Rigid lateral walls (experiment::Lateral::walls): the sample is the part of the periodic
    /// line inside the box, held by four fixed walls x = 0, Lx and y = 0, Ly; false: the
    /// periodic lateral conditions of the paper.
    bool lateral_walls = false;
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

    /// Throws InvalidArgument naming the first value out of range (the ranges of parameters()
    /// and sample::detail::check()).
    void check() const;

    /// The peak compressions of the cycles (empty: monotonic).
    std::vector<double> peaks() const {
        std::vector<double> p;
        p.reserve(static_cast<std::size_t>(std::max(cycles, 0)));
        for (int k = 0; k < cycles; ++k) {
            p.push_back(
                cycles == 1 ? compression
                            : first_peak + (compression - first_peak) * k / (cycles - 1));
        }
        return p;
    }
};

/// A number written in full by the user (a command-line value): throws InvalidArgument naming
/// @p who unless all of @p text is one.
inline double parse_number(const std::string& who, const std::string& text) {
    std::size_t used = 0;
    double v = 0;
    try {
        v = std::stod(text, &used);
    } catch (const std::exception&) {
        used = 0;
    }
    if (used != text.size()) {
        throw InvalidArgument("option " + who + ": '" + text + "' is not a number");
    }
    return v;
}

/// An int written by the user: a number without fraction, in the range of int.
inline int parse_integer(const std::string& who, const std::string& text) {
    const double v = parse_number(who, text);
    if (v != std::floor(v)) {
        throw InvalidArgument("option " + who + ": '" + text + "' is not an integer");
    }
    if (!(v >= std::numeric_limits<int>::min() && v <= std::numeric_limits<int>::max())) {
        throw InvalidArgument(tangle::detail::concat(
            "option ", who, ": '", text, "' is out of range: expected an integer from ",
            std::numeric_limits<int>::min(), " to ", std::numeric_limits<int>::max()));
    }
    return static_cast<int>(v);
}

/// The help groups of the parameters (compress_sample --help lists them in this order; the
/// numerical ones only with --help-all).
enum class ParameterGroup : unsigned char { sample, material, contact, loading, output, numerics };

constexpr std::string_view group_name(ParameterGroup g) noexcept {
    switch (g) {
    case ParameterGroup::sample:
        return "sample";
    case ParameterGroup::material:
        return "material";
    case ParameterGroup::contact:
        return "contact";
    case ParameterGroup::loading:
        return "loading";
    case ParameterGroup::output:
        return "output";
    case ParameterGroup::numerics:
        return "numerics";
    }
    return "?";
}

/// One parameter of a run, declared once (parameters()): its key (settings.txt, summary.json),
/// its command-line flag, its help group and text (unit included), its range and the words of
/// its error. Its default is CompressionSettings's member initialiser. The checks
/// (CompressionSettings::check()), the settings file (write_settings(), read_settings()),
/// summary.json's "parameters" and compress_sample's options are derived from the table.
struct Parameter {
    using Real = double& (*)(CompressionSettings&);
    using Integer = int& (*)(CompressionSettings&);
    using Flag = bool& (*)(CompressionSettings&);
    using Seed = std::uint64_t& (*)(CompressionSettings&);
    using Value = std::variant<Real, Integer, Flag, Seed>;

    Parameter(
        std::string_view key_,
        std::string_view flag_,
        ParameterGroup group_,
        std::string_view name_,
        std::string_view help_,
        Value value_,
        double lo_ = -std::numeric_limits<double>::infinity(),
        double hi_ = std::numeric_limits<double>::infinity(),
        bool closed_lo_ = true,
        bool closed_hi_ = true,
        std::string_view expected_ = {},
        bool stored_ = true)
        : key(key_), flag(flag_), group(group_), name(name_), help(help_), value(value_), lo(lo_),
          hi(hi_), closed_lo(closed_lo_), closed_hi(closed_hi_), expected(expected_),
          stored(stored_) {}

    std::string_view key;
    std::string_view flag; ///< "--friction"; empty: not on the command line
    ParameterGroup group;
    std::string_view name; ///< in messages: "compression: <name>"
    std::string_view help;
    Value value;
    /// The range (finite values only): lo < v (lo <= v when closed_lo), v < hi (v <= hi when
    /// closed_hi); infinite bounds: none. A parameter of the sample is checked by
    /// sample::detail::check() instead (no range here).
    double lo;
    double hi;
    bool closed_lo;
    bool closed_hi;
    std::string_view expected; ///< the error's "expected" words
    bool stored;               ///< in settings.txt and summary.json (false: run control)

    /// Calls f with the value of the parameter in @p s, as its type (double, int, bool,
    /// std::uint64_t), read only.
    template<class F>
    decltype(auto) read(const CompressionSettings& s, F&& f) const {
        auto& m = const_cast<CompressionSettings&>(s); // the accessors only read here
        return std::visit(
            [&](auto get) -> decltype(auto) { return f(std::as_const(get(m))); }, value);
    }

    /// The value as a double (a flag 0 or 1).
    double number(const CompressionSettings& s) const {
        return read(s, [](const auto& v) { return static_cast<double>(v); });
    }

    /// The value as the user writes it: shortest decimal of doubles, 0 or 1 for flags.
    std::string show(const CompressionSettings& s) const {
        std::ostringstream o;
        read(s, [&](const auto& v) {
            if constexpr (std::is_same_v<std::decay_t<decltype(v)>, bool>) {
                o << (v ? 1 : 0);
            } else {
                o << v;
            }
        });
        return o.str();
    }

    /// Sets the value from the user's text (the command line), checking its form: a number, an
    /// integer, 0 or 1, a seed from 0 to 2^64 - 1. The range is check()'s.
    void set(CompressionSettings& s, const std::string& text) const {
        const std::string who = flag.empty() ? std::string(key) : std::string(flag);
        std::visit(
            [&](auto f) {
                using T = std::remove_reference_t<decltype(f(s))>;
                if constexpr (std::is_same_v<T, std::uint64_t>) {
                    std::uint64_t v = 0;
                    const char* end = text.data() + text.size();
                    const auto [ptr, error] = std::from_chars(text.data(), end, v);
                    if (text.empty() || ptr != end || error != std::errc{}) {
                        throw InvalidArgument(tangle::detail::concat(
                            "option ", who, ": '", text, "': expected an integer from 0 to ",
                            std::numeric_limits<std::uint64_t>::max()));
                    }
                    f(s) = v;
                } else if constexpr (std::is_same_v<T, double>) {
                    f(s) = parse_number(who, text);
                } else if constexpr (std::is_same_v<T, bool>) {
                    const int v = parse_integer(who, text);
                    require(v == 0 || v == 1, "option " + who, text, "0 or 1");
                    f(s) = v == 1;
                } else {
                    f(s) = parse_integer(who, text);
                }
            },
            value);
    }

    /// Whether v is in the range.
    bool in_range(double v) const noexcept {
        if (!std::isfinite(v)) {
            return false;
        }
        const bool above = closed_lo ? v >= lo : v > lo;
        const bool below = closed_hi ? v <= hi : v < hi;
        return above && below;
    }
};

/// Every parameter of a run, in the order of the settings file.
inline const std::vector<Parameter>& parameters() {
    using G = ParameterGroup;
    using S = CompressionSettings;
    constexpr double inf = std::numeric_limits<double>::infinity();
    static const std::vector<Parameter> table = {
        {"seed", "--seed", G::sample, "seed",
         "seed of the first sample (samples use seed, seed + 1, ...)",
         +[](S& s) -> std::uint64_t& { return s.sample.seed; }},
        {"box_x", "", G::sample, "box length x", "box length along x",
         +[](S& s) -> double& { return s.sample.box.x(); }},
        {"box_y", "", G::sample, "box length y", "box length along y",
         +[](S& s) -> double& { return s.sample.box.y(); }},
        {"box_z", "", G::sample, "box height", "box height (along z, the compression)",
         +[](S& s) -> double& { return s.sample.box.z(); }},
        {"radius", "--radius", G::sample, "fibre radius", "fibre radius r",
         +[](S& s) -> double& { return s.sample.radius; }},
        {"curvature_radius", "--curvature-radius", G::sample, "mean radius of curvature",
         "mean radius of curvature of the random line",
         +[](S& s) -> double& { return s.sample.curvature_radius; }},
        {"volume_fraction", "--volume-fraction", G::sample, "volume fraction",
         "initial volume fraction of fibres",
         +[](S& s) -> double& { return s.sample.volume_fraction; }},
        {"torsion_length", "", G::sample, "torsion length",
         "length over which the random line's binormal decorrelates (0: the radius of "
         "curvature)",
         +[](S& s) -> double& { return s.sample.torsion_length; }},
        {"walk_step", "--walk-step", G::sample, "walk step",
         "step of the random walk generating the line",
         +[](S& s) -> double& { return s.sample.walk_step; }},
        {"clearance", "--clearance", G::sample, "clearance",
         "initial gap kept between fibres, fraction of 2r (< 0: no steering)",
         +[](S& s) -> double& { return s.sample.clearance; }},
        {"look_ahead", "", G::sample, "look-ahead",
         "steering look-ahead of the walk (0: its default)",
         +[](S& s) -> double& { return s.sample.look_ahead; }},
        {"young", "--young", G::material, "Young modulus",
         "Young modulus E (loads are in units of E length^2)",
         +[](S& s) -> double& { return s.young; }, 0, inf, false, true, "> 0"},
        {"poisson", "--poisson", G::material, "Poisson ratio", "Poisson ratio",
         +[](S& s) -> double& { return s.poisson; }, -1, 0.5, false, false, "in (-1, 0.5)"},
        {"element_length", "--element-length", G::material, "element length",
         "target length of the beam elements", +[](S& s) -> double& { return s.element_length; }, 0,
         inf, false, true, "> 0"},
        {"friction", "--friction", G::contact, "friction coefficient",
         "Coulomb friction coefficient", +[](S& s) -> double& { return s.friction; }, 0, inf, true,
         true, ">= 0"},
        {"slip", "--slip", G::contact, "reversible slip",
         "reversible slip of the regularised Coulomb law, fraction of r",
         +[](S& s) -> double& { return s.slip; }, 0, inf, false, true, "> 0"},
        {"penetration_target", "--penetration", G::contact,
         "penetration target (fraction of the radius)",
         "largest penetration allowed, fraction of r (adaptive penalty)",
         +[](S& s) -> double& { return s.penetration_target; }, 0, 1, false, false, "in (0, 1)"},
        {"regularization", "--regularization", G::numerics,
         "regularisation (fraction of the penetration target)",
         "penalty regularisation, fraction of the penetration target",
         +[](S& s) -> double& { return s.regularization; }, 0, 1, false, true, "in (0, 1]"},
        {"penalty", "--penalty", G::numerics, "initial penalty",
         "initial penalty coefficient kc (0: E)", +[](S& s) -> double& { return s.penalty; }, 0,
         inf, true, true, ">= 0 (0: the Young modulus)"},
        {"damping", "--damping", G::numerics, "Newton damping",
         "Levenberg-Marquardt damping of Newton (0: plain Newton)",
         +[](S& s) -> double& { return s.damping; }, 0, inf, true, true, ">= 0"},
        {"loop_tolerance", "--loop-tolerance", G::numerics, "contact loop tolerance",
         "tolerance of the contact loop's levels, times the contact forces present (at least E "
         "r^2 / 1000)",
         +[](S& s) -> double& { return s.loop_tolerance; }, 0, 1, false, false, "in (0, 1)"},
        {"keep_reach", "--keep-reach", G::numerics, "keep reach (contact steps)",
         "loop A keeps a contact element's particles while the detection moves them by less "
         "than this, in contact steps (0: always new particles)",
         +[](S& s) -> double& { return s.keep_reach; }, 0, 2, true, true, "in [0, 2]"},
        {"keep_angle", "--keep-angle", G::numerics, "keep angle (radians)",
         "... and turns them by less than this on the outlines (radians)",
         +[](S& s) -> double& { return s.keep_angle; }, 0, 1, true, true, "in [0, 1]"},
        {"viscosity", "--viscosity", G::numerics, "viscosity",
         "opt-in viscous dashpot, times E: forces viscosity E m (q - q_affine) / dc on the free "
         "DOFs, m the lumped length (0: none, every increment a static equilibrium)",
         +[](S& s) -> double& { return s.viscosity; }, 0, inf, true, true, ">= 0 (0: none)"},
        {"compression", "--compression", G::loading, "target compression",
         "final compression 1 - h/h0", +[](S& s) -> double& { return s.compression; }, 0, 1, false,
         false, "in (0, 1)"},
        {"cycles", "--cycles", G::loading, "cycles",
         "compression-unloading cycles (0: one compression): the top face down to each peak and "
         "back to its start, the peaks evenly spaced from --first-peak to --compression",
         +[](S& s) -> int& { return s.cycles; }, 0, 1000, true, true, "from 0 to 1000"},
        {"first_peak", "--first-peak", G::loading, "first peak compression",
         "compression of the first of several cycles",
         +[](S& s) -> double& { return s.first_peak; }, 0, 1, false, false, "in (0, 1)"},
        {"shear", "--shear", G::loading, "shear",
         "simple shear after the compression (0: none): the top face moved along x by this "
         "times the sample's height, the fibre ends held on both faces",
         +[](S& s) -> double& { return s.shear; }, 0, 10, true, true, "in [0, 10]"},
        {"lateral_walls", "--walls", G::loading, "rigid lateral walls",
         "1: four fixed rigid walls x = 0, Lx and y = 0, Ly hold the sample (no periodic ties; "
         "the fibre ends on a wall held in its normal coordinate; contact with friction); 0: "
         "periodic lateral conditions",
         +[](S& s) -> bool& { return s.lateral_walls; }},
        {"initial_step", "--step", G::loading, "first step", "first compression increment",
         +[](S& s) -> double& { return s.initial_step; }, 0, inf, false, true,
         "> 0 (a share of the height)"},
        {"max_step", "--max-step", G::loading, "largest step", "largest compression increment",
         +[](S& s) -> double& { return s.max_step; }, 0, inf, false, true,
         "> 0 (a share of the height)"},
        {"min_step", "--min-step", G::loading, "smallest step",
         "smallest compression increment before giving up",
         +[](S& s) -> double& { return s.min_step; }, 0, inf, false, true,
         "> 0 (a share of the height)"},
        {"output_every", "--output-every", G::output, "output period",
         "a ParaView frame every k increments (0: none)",
         +[](S& s) -> int& { return s.output_every; }, 0, inf, true, true, ">= 0"},
        {"checkpoint_every", "--checkpoint-every", G::output, "checkpoint period",
         "a checkpoint every k increments (0: none)",
         +[](S& s) -> int& { return s.checkpoint_every; }, 0, inf, true, true, ">= 0"},
        {"normals_in_newton", "--normals-in-newton", G::numerics, "normals in Newton",
         "1: the contact normals are recomputed after every Newton step (loop B inside Newton); "
         "0: once per converged Newton solve (Durville's loop B)",
         +[](S& s) -> bool& { return s.normals_in_newton; }},
        {"moving_points", "--moving-points", G::numerics, "moving points",
         "1: contact points follow the configuration inside Newton (crossings at the closest "
         "approach of the centre lines, contacts along a length by projection); 0: Durville's "
         "fixed particles",
         +[](S& s) -> bool& { return s.moving_points; }},
        {"crossing_patch", "--crossing-patch", G::numerics, "crossing patch",
         "1: beside each crossing's point, elements one, two, ... contact steps from it on both "
         "fibres carry the overlap of a patch the crossing presses the fibres into; 0: the "
         "point alone",
         +[](S& s) -> bool& { return s.crossing_patch; }},
        {"stop_after", "--stop-after", G::output, "stop after",
         "stop cleanly after k increments, leaving a checkpoint (0: never)",
         +[](S& s) -> int& { return s.stop_after; }, 0, inf, true, true, ">= 0", false},
        {"solver_verbose", "--verbose-solver", G::numerics, "verbose solver",
         "1: also print the contact loop's levels and Newton's iterations",
         +[](S& s) -> bool& { return s.solver_verbose; }, -inf, inf, true, true, "", false},
    };
    return table;
}

inline void CompressionSettings::check() const {
    sample::detail::check(sample);
    for (const Parameter& p : parameters()) {
        if (p.expected.empty()) {
            continue; // a parameter of the sample (checked above) or a flag
        }
        const double v = p.number(*this);
        require(p.in_range(v), tangle::detail::concat("compression: ", p.name), v, p.expected);
    }
    require(
        max_step >= min_step, "compression: largest step", max_step,
        tangle::detail::concat("at least the smallest step, ", min_step));
    require(
        shear == 0 || cycles == 0, "compression: shear", shear,
        "0 with cycles (cycles and shear are two load cases)");
    require(
        shear == 0 || !lateral_walls, "compression: shear", shear,
        "0 with rigid lateral walls (the shear needs the periodic cell)");
    require(
        cycles < 2 || first_peak <= compression, "compression: first peak compression", first_peak,
        tangle::detail::concat("at most the target compression, ", compression));
}

/// Writes the stored parameters as "key value" lines (doubles exact), read back by
/// read_settings(): a results folder says how it was made, and --resume needs nothing else.
inline void write_settings(std::ostream& out, const CompressionSettings& s) {
    const auto flags = out.flags();
    out << "tangle_compression_settings 2\n";
    for (const Parameter& p : parameters()) {
        if (!p.stored) {
            continue;
        }
        out << p.key << ' ';
        p.read(s, [&](const auto& v) {
            using T = std::decay_t<decltype(v)>;
            if constexpr (std::is_same_v<T, double>) {
                out << std::hexfloat << v << std::defaultfloat;
            } else if constexpr (std::is_same_v<T, bool>) {
                out << (v ? 1 : 0);
            } else {
                out << v;
            }
        });
        out << '\n';
    }
    out.flags(flags);
}

/// Reads what write_settings() wrote (output and the run control are not stored). Every key
/// must be a parameter's; a key left out keeps its default.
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
    while (in >> key) {
        const auto& table = parameters();
        const auto it = std::find_if(table.begin(), table.end(), [&](const Parameter& p) {
            return p.stored && p.key == key;
        });
        if (it == table.end()) {
            throw InvalidArgument(
                tangle::detail::concat("compression: settings file: unknown key '", key, "'"));
        }
        std::visit(
            [&](auto f) {
                using T = std::remove_reference_t<decltype(f(s))>;
                if constexpr (std::is_same_v<T, double>) {
                    f(s) = io::read_double(in);
                } else if constexpr (std::is_same_v<T, bool>) {
                    int flag = -1;
                    in >> flag;
                    require(
                        !in || flag == 0 || flag == 1, "compression: settings file, " + key, flag,
                        "0 or 1");
                    f(s) = flag == 1;
                } else {
                    in >> f(s);
                }
            },
            it->value);
        require(static_cast<bool>(in), "compression: settings file, value of", key, "a number");
    }
    s.check();
    return s;
}

} // namespace tangle::experiment
