#pragma once
/// @file
/// @brief The parameters of a quasi-static run of a random periodic sample (the sample, the
/// material, the contact, the stepping, the output), their checks and their settings file.

#include <tangle/core/error.hpp>
#include <tangle/core/serialize.hpp>
#include <tangle/sample/random_sample.hpp>

#include <cmath>
#include <filesystem>
#include <istream>
#include <map>
#include <ostream>
#include <string>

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

} // namespace tangle::experiment
