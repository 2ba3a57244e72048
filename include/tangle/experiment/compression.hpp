#pragma once
/// @file
/// @brief The compression of a random periodic sample of entangled fibres (Durville 2004,
/// "Simulation of the compression of a sample"): sample, periodic and face conditions, contact
/// between fibres and with the top and bottom faces, the top face lowered step by step.

#include <tangle/assembly/elastic_fibres.hpp>
#include <tangle/assembly/model.hpp>
#include <tangle/beam/enriched_beam.hpp>
#include <tangle/beam/two_law_kirchhoff.hpp>
#include <tangle/contact/fibre_contact.hpp>
#include <tangle/contact/plane_contact.hpp>
#include <tangle/core/error.hpp>
#include <tangle/io/vtk_writer.hpp>
#include <tangle/sample/periodic_sample.hpp>
#include <tangle/sample/random_sample.hpp>
#include <tangle/solver/contact_loop.hpp>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <ostream>
#include <string>
#include <vector>

namespace tangle::experiment {

/// Every parameter of a compression run. Defaults: the paper's sample (unit box, r = 0.0166,
/// mean radius of curvature 0.27, volume fraction 0.02, friction 0.2, quadratic elements,
/// compression to 0.9); and ours where the paper says nothing: E = 1 (loads are in units of
/// E x length^2), nu = 0.3, elements of 0.025 (about the paper's 1800 nodes), largest
/// penetration 0.1 r, regularisation a quarter of it, initial penalty kc = E, reversible slip
/// 0.02 r, compression increments of 0.01 growing to 0.02.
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
    double compression = 0.9;        ///< final 1 - height / initial height
    double initial_step = 0.01;      ///< in compression
    double max_step = 0.02;
    double min_step = 1e-5;
    int output_every = 5;         ///< a ParaView frame every k increments (0: none)
    std::filesystem::path output; ///< results folder (empty: no files)

    void check() const {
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
            std::isfinite(compression) && compression > 0 && compression < 1,
            "compression: target compression", compression, "in (0, 1)");
        require(
            initial_step > 0 && max_step >= min_step && min_step > 0,
            "compression: steps (initial, max, min)", initial_step, "all > 0, max >= min");
        require(output_every >= 0, "compression: output period", output_every, ">= 0");
    }
};

/// One converged increment.
struct IncrementRow {
    int increment = 0;
    double compression = 0;
    double volume_fraction = 0;
    double load = 0;        ///< force of the fibres on the top face, along -z
    double load_bottom = 0; ///< force of the fibres on the bottom face, along +z... (balance)
    std::size_t active_elements = 0;
    std::size_t active_zones = 0;
    int iterations = 0;
    double seconds = 0; ///< wall time since the start of the run
};

/// What a run did.
struct CompressionResult {
    bool completed = false;
    std::string message;
    std::size_t fibres = 0;
    Index nodes = 0;
    Index dofs = 0;
    std::size_t links = 0;
    double initial_volume_fraction = 0;
    std::vector<IncrementRow> rows;
    int iterations = 0;
    double seconds = 0;
};

namespace detail {

inline void write_csv_header(std::ostream& out) {
    out << "increment,compression,volume_fraction,load,load_bottom,active_contact_elements,"
           "active_zones,iterations,wall_seconds\n";
}

inline void write_csv_row(std::ostream& out, const IncrementRow& r) {
    out << r.increment << ',' << r.compression << ',' << r.volume_fraction << ',' << r.load << ','
        << r.load_bottom << ',' << r.active_elements << ',' << r.active_zones << ',' << r.iterations
        << ',' << r.seconds << '\n';
    out.flush();
}

} // namespace detail

/// Runs the compression of one sample. Progress: one line per converged increment on
/// @p progress (if not null). Files (if settings.output is set), written as the run goes:
/// curves.csv (one row per increment, flushed), fibres.pvd (fibres with radius and section
/// vectors) and contacts.pvd (each loaded contact element as a segment between its particles,
/// with its normal reaction and friction force) every output_every increments and at the end.
/// Non-convergence ends the run at its last converged increment with completed = false and the
/// reason; every file is kept.
template<beam::BeamElement Element = beam::QuadraticBeam>
CompressionResult run_compression(const CompressionSettings& s, std::ostream* progress = nullptr) {
    using clock = std::chrono::steady_clock;
    s.check();
    const auto t0 = clock::now();
    CompressionResult res;
    const sample::RandomSample smp = sample::generate_sample(s.sample);
    const beam::TwoLawKirchhoff<double> mat(s.young, s.poisson);
    assembly::ElasticFibres<Element> fibres(
        sample::mesh_sample<Element>(smp, s.element_length, mat));
    const Vector ref = fibres.reference();
    assembly::DofMap dofs(fibres.dofs());
    sample::apply_sample_conditions(dofs, fibres, ref, smp, s.compression);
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
    const contact::RegularizedPenalty law(s.regularization * s.penetration_target * r);
    const contact::RegularizedCoulomb coulomb(s.friction, s.slip * r);
    using Fibres =
        contact::FibreContact<Element, contact::RegularizedPenalty, contact::RegularizedCoulomb>;
    using Faces =
        contact::PlaneContact<Element, contact::RegularizedPenalty, contact::RegularizedCoulomb>;
    Fibres between(fibres, cell, law, coulomb, cs);
    {
        std::vector<std::pair<int, double>> chains;
        for (const auto& f : smp.fibres) {
            chains.emplace_back(0, f.line_offset);
        }
        between.set_chains(std::move(chains));
    }
    const contact::RigidPlane bottom{{0, 0, 0}, {0, 0, 1}, {0, 0, 0}};
    const contact::RigidPlane top{{0, 0, h0}, {0, 0, -1}, {0, 0, -c * h0}};
    Faces faces(fibres, {bottom, top}, law, coulomb, cs);
    // Fibre parts whose centre starts within r (1 + margin) of the top or bottom face (the ends
    // held on a face, and parts that graze it) are held by the face conditions, not by contact.
    for (std::size_t f = 0; f < fibres.fibres(); ++f) {
        const auto& fb = fibres.fibre(f);
        const int nn = fb.nodes();
        std::vector<double> arc(static_cast<std::size_t>(nn), 0.0);
        for (int e = 0; e < fb.elements(); ++e) {
            for (int k = 1; k <= Element::order; ++k) {
                arc[static_cast<std::size_t>(e * Element::order + k)] =
                    arc[static_cast<std::size_t>(e * Element::order)] + fb.element(e).length() * k / Element::order;
            }
        }
        for (int plane = 0; plane < 2; ++plane) {
            const double zf = plane == 0 ? 0.0 : h0;
            int start = -1;
            for (int n = 0; n <= nn; ++n) {
                const bool near = n < nn && std::abs(ref[fibres.dof(f, n, 2)] - zf) < 1.5 * r;
                if (near && start < 0) {
                    start = n;
                }
                if (!near && start >= 0) {
                    const double s0 = arc[static_cast<std::size_t>(std::max(start - 1, 0))] - 1e-9;
                    const double s1 = arc[static_cast<std::size_t>(std::min(n, nn - 1))] + 1e-9;
                    faces.exclude_range(static_cast<std::size_t>(plane), f, s0, s1);
                    start = -1;
                }
            }
        }
    }
    assembly::Model<assembly::ElasticFibres<Element>, Fibres, Faces> model(
        std::move(dofs), ref, fibres, between, faces);
    res.dofs = model.size();

    std::ofstream csv;
    std::unique_ptr<io::PvdSeries> fibre_series;
    std::unique_ptr<io::PvdSeries> contact_series;
    if (!s.output.empty()) {
        std::error_code ec;
        std::filesystem::create_directories(s.output, ec);
        csv.open(s.output / "curves.csv", std::ios::out | std::ios::trunc);
        require(
            static_cast<bool>(csv), "compression: output folder", s.output.string(),
            "a writable folder");
        csv.precision(12);
        detail::write_csv_header(csv);
        fibre_series = std::make_unique<io::PvdSeries>(s.output / "fibres.pvd");
        contact_series = std::make_unique<io::PvdSeries>(s.output / "contacts.pvd");
    }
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
    solver::Factorization<solver::Lu> lin;
    solver::SteppingOptions so;
    so.initial_step = s.initial_step / c;
    so.max_step = s.max_step / c;
    so.min_step = s.min_step / c;
    so.extrapolate = false;
    solver::NewtonOptions no;
    no.max_iterations = 25;
    no.max_increment = r; // no node moves by more than a radius per Newton step
    solver::ContactLoopOptions loop;
    // Relaxation at lambda = 0: the random line crosses itself, so fibres start interpenetrating;
    // the contact loop pushes them apart (raising each zone's penalty until its largest
    // penetration is within the target) before any compression.
    {
        solver::NewtonOptions relax = no;
        relax.max_iterations = 200;
        solver::ContactLoopOptions rl = loop;
        rl.max_element_updates = 50;
        rl.max_normal_updates = 40;
        rl.verbose = progress != nullptr;
        relax.verbose = false;
        const auto rr = solver::solve_contact_step(model, q, 0.0, lin, relax, rl);
        if (progress != nullptr) {
            *progress << "relaxation of the initial overlaps: " << (rr.converged ? "converged" : "FAILED")
                      << " in " << rr.iterations << " Newton iterations, " << rr.contact_sets
                      << " contact sets, " << rr.penalty_updates << " penalties raised" << std::endl;
        }
        if (!rr.converged) {
            res.message = "relaxation of the initial overlaps failed: " + rr.message;
            return res;
        }
        model.commit(q, 0.0);
    }
    frame(q, 0.0);
    const double vf0 = smp.volume_fraction;
    const auto rep = solver::solve_contact_incremental(
        model, q, 0.0, lin, so, no, loop,
        [&](const solver::IncrementRecord& rec, const Vector& qr) {
            IncrementRow row;
            row.increment = rec.index;
            row.compression = c * rec.lambda;
            row.volume_fraction = vf0 / (1 - row.compression);
            model.full_residual(qr, rec.lambda); // the forces of the converged state
            const auto& f = model.template term<Faces>();
            row.load = -f.force_on_plane(1).z();
            row.load_bottom = f.force_on_plane(0).z();
            const auto& t = model.template term<Fibres>();
            row.active_elements = t.active_elements();
            row.active_zones = t.active_zones();
            row.iterations = rec.iterations;
            row.seconds = std::chrono::duration<double>(clock::now() - t0).count();
            res.rows.push_back(row);
            if (csv.is_open()) {
                detail::write_csv_row(csv, row);
            }
            if (progress != nullptr) {
                *progress << "increment " << row.increment << ": compression " << row.compression
                          << ", volume fraction " << row.volume_fraction << ", load " << row.load
                          << ", contact elements " << row.active_elements << " (zones "
                          << row.active_zones << "), Newton " << row.iterations << ", "
                          << row.seconds << " s" << std::endl;
            }
            if (s.output_every > 0 && rec.index % s.output_every == 0) {
                frame(qr, rec.lambda);
            }
        });
    if (s.output_every > 0 && !res.rows.empty()
        && res.rows.back().increment % s.output_every != 0) {
        frame(q, rep.lambda);
    }
    res.completed = rep.completed;
    res.message = rep.message;
    res.iterations = rep.total_iterations;
    res.seconds = std::chrono::duration<double>(clock::now() - t0).count();
    return res;
}

} // namespace tangle::experiment
