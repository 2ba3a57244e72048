#pragma once
/// @file
/// @brief The quasi-static driver of a random periodic sample under a LoadCase: the fibres,
/// their contact with one another and with the case's rigid planes, the load stepped from 0 to
/// 1 by the contact-aware stepper, with its files (curves, ParaView series, checkpoints, summary)
/// written as it goes, exact resume, and the independent audit of every converged increment.

#include <tangle/assembly/elastic_fibres.hpp>
#include <tangle/assembly/model.hpp>
#include <tangle/assembly/viscous_regularization.hpp>
#include <tangle/beam/two_law_kirchhoff.hpp>
#include <tangle/contact/closest_approach.hpp>
#include <tangle/contact/fibre_contact.hpp>
#include <tangle/contact/plane_contact.hpp>
#include <tangle/core/error.hpp>
#include <tangle/core/parallel.hpp>
#include <tangle/core/serialize.hpp>
#include <tangle/experiment/load_case.hpp>
#include <tangle/experiment/results.hpp>
#include <tangle/experiment/settings.hpp>
#include <tangle/io/vtk_writer.hpp>
#include <tangle/sample/periodic_sample.hpp>
#include <tangle/sample/random_sample.hpp>
#include <tangle/search/concepts.hpp>
#include <tangle/solver/contact_loop.hpp>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

namespace tangle::experiment {

/// What the caller of run_quasi_static() can do while it runs.
struct RunHooks {
    /// Set (a signal handler, another thread) to end the run after the next converged
    /// increment, with a checkpoint there (CompressionResult::interrupted). Null: never.
    const std::atomic<bool>* stop = nullptr;
    /// Called after each periodic checkpoint (CompressionSettings::checkpoint_every, and the
    /// end of a --stop-after slice) is written: summary.json and curves.csv then hold the run
    /// so far (plots refreshed, results copied). Not called at the end of the run.
    std::function<void()> checkpoint;
};

/// One quasi-static run of a random periodic sample under the load case @p Case, composed at
/// compile time from the beam element, the contact laws (normal and friction, shared by the
/// fibre-fibre and the fibre-plane contact), the broad phase of the detection and the sparse
/// solver of Newton's steps. run() does the whole run; run_quasi_static() is the one-call form.
template<
    class Case,
    beam::BeamElement Element,
    contact::NormalLaw Normal,
    contact::FrictionLaw Friction,
    search::BroadPhase Broad,
    solver::LinearSolver Linear>
    requires LoadCase<Case, Element>
class QuasiStaticRun {
  public:
    using Fibres = contact::FibreContact<Element, Normal, Friction, Broad>;
    using Faces = contact::PlaneContact<Element, Normal, Friction>;
    using Viscous = assembly::ViscousRegularization;
    using Model = assembly::Model<assembly::ElasticFibres<Element>, Fibres, Faces, Viscous>;

    /// Checks every value and tries the output folder (and, with @p resume, opens its
    /// checkpoint) before any work; then builds the sample and the model.
    QuasiStaticRun(
        Case load_case,
        const Normal& normal,
        const Friction& friction,
        const CompressionSettings& s,
        std::ostream* progress = nullptr,
        bool resume = false,
        RunHooks hooks = {})
        : m_s(s), m_progress(progress), m_resume(resume), m_hooks(std::move(hooks)),
          m_t0(prepare()), m_sample(sample::generate_sample(s.sample)),
          m_fibres(sample::mesh_sample<Element>(
              m_sample, s.element_length, beam::TwoLawKirchhoff<double>(s.young, s.poisson))),
          m_ref(m_fibres.reference()), m_case(std::move(load_case)), m_chains(chains()),
          m_model(make_model(normal, friction)) {
        m_res.seed = s.sample.seed;
        m_res.fibres = m_fibres.fibres();
        m_res.nodes = m_fibres.nodes();
        m_res.links = m_sample.links.size();
        m_res.initial_volume_fraction = m_sample.volume_fraction;
        m_res.dofs = m_model.size();
        // The contact set changes the pattern about every other factorisation (loop A, contact
        // points that move into another element, contacts that open and close), mostly among
        // pairs of elements met before: a pattern inside the analysed one, or whose union with
        // it has at most 10 % more entries, reuses or widens the analysis. Seed 1 to 90 %: 401
        // analyses for 2403 factorisations instead of 1065 for 2396, 118.7 s instead of 139.8
        // (0.25: 350 analyses, 124.9 s; 0.5: 355, 128.6 s, the zeros' fill costing more than
        // the analyses saved).
        m_lin.set_pattern_slack(0.1);
        m_q = m_model.initial_guess();
    }
    QuasiStaticRun(const QuasiStaticRun&) = delete;
    QuasiStaticRun& operator=(const QuasiStaticRun&) = delete;

    /// Runs the load from 0 (or the checkpoint) to 1. Non-convergence ends the run at its last
    /// converged increment with completed = false and the reason; every file is kept.
    CompressionResult run() {
        if (m_resume) {
            read_checkpoint();
        }
        open_files();
        configure();
        if (!m_resume) {
            if (!relax()) {
                return m_res;
            }
        } else if (m_progress != nullptr) {
            *m_progress << "sample " << m_s.sample.seed << ": resumed at increment "
                        << m_state.increments << ", " << m_case.name() << ' '
                        << m_case.target() * m_lambda0 << std::endl;
        }
        if (!m_resume) {
            save_checkpoint(m_q, 0.0);
        }
        solver::SteppingOptions run_opt = m_so;
        if (m_s.stop_after > 0) {
            run_opt.max_increments = m_s.stop_after;
        }
        run_opt.stop = m_hooks.stop;
        const auto rep = solver::solve_incremental_with(
            m_model, m_q, m_lambda0, run_opt,
            [this](auto& p, Vector& x, double l) { return contact_step(p, x, l); },
            [this](const solver::IncrementRecord& rec, const Vector& qr) { record(rec, qr); },
            m_state);
        finish(rep);
        return m_res;
    }

    const Model& model() const noexcept { return m_model; }
    const Case& load_case() const noexcept { return m_case; }

  private:
    using clock = std::chrono::steady_clock;

    /// The checks, the output folder's probe and the checkpoint's opening; the start time.
    clock::time_point prepare() {
        m_s.check();
        m_files = !m_s.output.empty();
        require(
            !m_resume || m_files, "compression: resume without an output folder", "", "a folder");
        if (m_files) {
            std::error_code ec;
            std::filesystem::create_directories(m_s.output, ec);
            const std::filesystem::path probe = m_s.output / ".tangle-write-test";
            {
                std::ofstream t(probe);
                require(
                    static_cast<bool>(t), "compression: output folder", m_s.output.string(),
                    "a folder that can be created and written");
            }
            std::filesystem::remove(probe, ec);
            if (m_resume) {
                m_checkpoint_in.open(m_s.output / "checkpoint.txt");
                require(
                    static_cast<bool>(m_checkpoint_in), "compression: checkpoint",
                    (m_s.output / "checkpoint.txt").string(),
                    "an existing checkpoint to resume from");
            }
        }
        return clock::now();
    }

    /// All fibres are parts of one line: no contact across the junctions of the line.
    std::vector<std::pair<int, double>> chains() const {
        std::vector<std::pair<int, double>> c;
        for (const auto& f : m_sample.fibres) {
            c.emplace_back(0, f.line_offset);
        }
        return c;
    }

    Model make_model(const Normal& normal, const Friction& friction) {
        assembly::DofMap dofs(m_fibres.dofs());
        m_case.prescribe(dofs, m_fibres, m_ref, m_sample);
        contact::ContactSettings cs;
        cs.penalty = m_s.penalty > 0 ? m_s.penalty : m_s.young;
        cs.penetration_target = m_s.penetration_target;
        cs.keep_reach = m_s.keep_reach;
        cs.keep_angle = m_s.keep_angle;
        cs.moving_points = m_s.moving_points;
        m_detection.anchor_crossings = true;
        Fibres between(
            m_fibres, [lc = m_case](double lambda) { return lc.cell(lambda); }, normal, friction,
            cs, m_detection);
        between.set_chains(m_chains);
        // Every fibre point has contact with every plane; the ends held on a face and the parts
        // near them start closer than r to it, and that initial penetration is left unresisted.
        contact::PlaneContactSettings where;
        where.initial_penetration_free = true;
        Faces faces(m_fibres, m_case.planes(), normal, friction, cs, where);
        // The viscous forces resist the motion relative to the case's affine motion, not the
        // mean flow: the planes then see no systematic viscous force.
        Viscous viscous(
            m_fibres.lumped_mass(), m_s.viscosity * m_s.young, m_case.target(),
            [lc = m_case](const Vector& qn, double ln, double l, Vector& qref) {
                lc.affine(qn, ln, l, qref);
            });
        return Model(
            std::move(dofs), m_ref, m_fibres, std::move(between), std::move(faces),
            std::move(viscous));
    }

    /// The stepper's, Newton's and the contact loop's options.
    void configure() {
        const double r = m_s.sample.radius;
        const double target = m_case.target();
        m_so.initial_step = m_s.initial_step / target;
        m_so.max_step = m_s.max_step / target;
        m_so.min_step = m_s.min_step / target;
        m_so.extrapolate = true; // the sample keeps moving the way it moved
        // An increment of the contact loop takes one Newton solve per pass of loop B (four to
        // six passes, two to four iterations each): up to 30 iterations is an easy one.
        m_so.easy_iterations = 30;
        m_no.max_iterations = 30;
        // Equilibrium is measured against the forces present (the fibre-fibre and the plane
        // contact forces), with a floor of 1e-3 E r^2 (the face loads at 0.5 % compression).
        m_no.force_scale = 1e-3 * m_s.young * r * r;
        m_no.residual_tolerance = 1e-8;
        m_no.damping = m_s.damping;
        // A Newton solve stops once a point of a section outline has travelled half the
        // detection's margin, by the centre line's motion or the section's turn (the contact
        // set is rebuilt there and Newton goes on): two fibres out of the detection's reach
        // then cannot come into contact unseen within one solve, and the particles of a
        // contact element stay near where the detection placed them.
        m_no.max_travel = m_detection.margin * r;
        {
            auto w = m_fibres.surface_travel(m_model.dofs());
            m_no.travel = solver::MaxAbsOver{std::move(w.indices), std::move(w.weights)};
        }
        // The levels of the loop accept a state whose residual with refreshed contact elements
        // is below loop_tolerance (by default 1e-4) times that force scale, the stepper none
        // out of balance by more than 1e-4 of it.
        m_loop.tolerance = m_s.loop_tolerance;
        m_loop.normals_in_newton = m_s.normals_in_newton;
        m_loop.verbose = m_s.solver_verbose;
        m_no.verbose = m_s.solver_verbose;
    }

    void read_checkpoint() {
        std::istream& in = m_checkpoint_in;
        std::string tag;
        int version = 0;
        std::uint64_t seed = 0;
        Index n = 0;
        in >> tag >> version >> seed >> n;
        require(
            static_cast<bool>(in) && tag == "tangle_compression_checkpoint" && version == 14,
            "compression: checkpoint header", tangle::detail::concat(tag, ' ', version),
            "tangle_compression_checkpoint 14 (older versions: runs of an earlier release, whose "
            "solver differs; start them afresh)");
        require(
            seed == m_s.sample.seed && n == m_model.size(), "compression: checkpoint of seed", seed,
            "the seed and size of the sample of these settings");
        m_lambda0 = read_double(in);
        m_state.step = read_double(in);
        m_state.lambda_previous = read_double(in);
        int have = 0;
        in >> have >> m_state.increments >> m_res.iterations;
        m_state.have_previous = have != 0;
        const double seconds_before = read_double(in);
        m_q = read_vector(in);
        m_state.q_previous = read_vector(in);
        std::size_t rows = 0;
        in >> rows;
        for (std::size_t i = 0; i < rows && in; ++i) {
            m_res.rows.push_back(detail::read_row_exact(in));
        }
        const Vector frames = read_vector(in);
        m_frame_times.assign(frames.begin(), frames.end());
        m_model.template term<Fibres>().load_state(in);
        m_model.template term<Faces>().load_state(in);
        m_model.template term<Fibres>().load_detection_history(in);
        m_lin.restore_analysis(in);
        require(
            static_cast<bool>(in) && m_q.size() == m_model.size()
                && m_state.q_previous.size() == m_model.size(),
            "compression: checkpoint", (m_s.output / "checkpoint.txt").string(),
            "complete (it is truncated or corrupt)");
        m_state.commit_start = false;
        m_res.resumed = true;
        // The viscous term's reference is the checkpoint's state (its only history), and its
        // work so far the last row's.
        {
            Vector qf;
            m_model.expand(m_q, m_lambda0, qf);
            auto& v = m_model.template term<Viscous>();
            v.commit(qf, m_lambda0);
            v.set_dissipated_work(m_res.rows.empty() ? 0.0 : m_res.rows.back().viscous_work);
        }
        m_t0 -= std::chrono::duration_cast<clock::duration>(
            std::chrono::duration<double>(seconds_before));
    }

    void save_checkpoint(const Vector& qr, double lambda) {
        if (!m_files) {
            return;
        }
        detail::write_atomically(m_s.output / "checkpoint.txt", [&](std::ostream& o) {
            o << "tangle_compression_checkpoint 14 " << m_s.sample.seed << ' ' << qr.size() << '\n';
            o << std::hexfloat << lambda << ' ' << m_state.step << ' ' << m_state.lambda_previous
              << '\n';
            o << std::dec << (m_state.have_previous ? 1 : 0) << ' ' << m_state.increments << ' '
              << m_res.iterations << '\n';
            o << std::hexfloat << std::chrono::duration<double>(clock::now() - m_t0).count()
              << '\n';
            o << std::dec;
            write_vector(o, qr);
            write_vector(o, m_state.have_previous ? m_state.q_previous : qr);
            o << m_res.rows.size() << '\n';
            for (const auto& row : m_res.rows) {
                detail::write_row_exact(o, row);
            }
            write_vector(
                o, Eigen::Map<const Vector>(
                       m_frame_times.data(), static_cast<Index>(m_frame_times.size())));
            m_model.template term<Fibres>().save_state(o);
            m_model.template term<Faces>().save_state(o);
            m_model.template term<Fibres>().save_detection_history(o);
            m_lin.save_analysis(o);
        });
    }

    /// settings.txt, curves.csv (rewritten up to the checkpoint's rows) and the ParaView series.
    void open_files() {
        if (!m_files) {
            return;
        }
        detail::write_atomically(
            m_s.output / "settings.txt", [&](std::ostream& o) { write_settings(o, m_s); });
        m_csv.open(m_s.output / "curves.csv", std::ios::out | std::ios::trunc);
        require(
            static_cast<bool>(m_csv), "compression: output file",
            (m_s.output / "curves.csv").string(), "writable");
        m_csv.precision(12);
        detail::write_csv_header(m_csv);
        for (const auto& row : m_res.rows) {
            detail::write_csv_row(m_csv, row);
        }
        m_csv.flush();
        if (m_s.output_every > 0) {
            m_fibre_series = std::make_unique<io::PvdSeries>(m_s.output / "fibres.pvd");
            m_contact_series = std::make_unique<io::PvdSeries>(m_s.output / "contacts.pvd");
            for (const double t : m_frame_times) {
                m_fibre_series->adopt(t);
                m_contact_series->adopt(t);
            }
        }
    }

    /// Relaxation at lambda = 0: a sample generated without steering starts with
    /// interpenetrating fibres; the contact loop pushes them apart (raising each zone's penalty
    /// until its largest penetration is within the target) before any load. A steered sample
    /// has none and this takes no Newton iteration.
    bool relax() {
        solver::NewtonOptions relax = m_no;
        relax.max_travel = 0;
        relax.max_iterations = 200;
        solver::ContactLoopOptions rl = m_loop;
        rl.max_element_updates = 50;
        rl.max_normal_updates = 40;
        const auto rr = solver::solve_contact_step(m_model, m_q, 0.0, m_lin, relax, rl);
        if (m_progress != nullptr) {
            *m_progress << "sample " << m_s.sample.seed << ": " << m_res.fibres << " fibres, "
                        << m_res.nodes << " nodes, " << m_res.dofs << " free DOFs, volume fraction "
                        << m_sample.volume_fraction << "; initial overlaps relaxed "
                        << (rr.converged ? "" : "NOT ") << "in " << rr.iterations
                        << " Newton iterations" << std::endl;
        }
        if (!rr.converged) {
            m_res.message = "relaxation of the initial overlaps failed: " + rr.message;
            write_progress_files();
            return false;
        }
        m_model.commit(m_q, 0.0);
        if (m_s.output_every > 0) {
            frame(m_q, 0.0);
            m_frame_times.push_back(0.0);
        }
        return true;
    }

    /// The result's fits, cost and phases so far, and summary.json.
    void write_progress_files() {
        m_res.fit();
        m_res.seconds = std::chrono::duration<double>(clock::now() - m_t0).count();
        m_res.linear = m_lin.stats();
        const auto& as = m_model.assembly_stats();
        const auto& ct = m_model.template term<Fibres>().timings();
        auto& ph = m_res.phases;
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
        if (!m_files) {
            return;
        }
        detail::write_atomically(
            m_s.output / "summary.json", [&](std::ostream& o) { write_summary(o, m_s, m_res); });
    }

    /// A ParaView frame: the fibres, and each loaded contact element as a segment between its
    /// particles with its normal reaction and friction force.
    void frame(const Vector& qr, double lambda) {
        if (!m_fibre_series) {
            return;
        }
        const double time = m_case.target() * lambda;
        Vector qf;
        m_model.expand(qr, lambda, qf);
        m_fibre_series->add(time, io::fibres_polydata(m_fibres, qf, m_ref));
        io::PolyData cd;
        io::PointArray rn{"normal_reaction", 1, {}};
        io::PointArray ft{"force_on_l", 3, {}};
        const auto& t = m_model.template term<Fibres>();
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
        m_contact_series->add(time, cd);
    }

    /// One increment: the contact loop, then the audit of the converged state. A state with two
    /// fibres closer than one radius between their centre lines (the audit's ratio below 1/2:
    /// one passed into the other, which no contact element of the set resists) is not an
    /// equilibrium of the sample: it is refused, and the stepper cuts the step.
    template<class Problem>
    solver::NewtonReport contact_step(Problem& p, Vector& x, double l) {
        solver::NewtonReport nr = solver::solve_contact_step(p, x, l, m_lin, m_no, m_loop);
        if (nr.converged) {
            Vector full;
            p.expand(x, l, full);
            const auto& t = p.template term<Fibres>();
            m_audit = contact::closest_approach(
                t.fibres(), full, t.cell(l), m_chains,
                m_detection.self_exclusion_radii * m_s.sample.radius);
            const contact::Approach& a = m_audit;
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
    }

    /// Twice the target between two centre lines: a contact the detection missed (the penalty
    /// keeps every detected one within the target). Said once per episode, with what the
    /// detection holds for that pair (each zone's intervals, penetration and elements);
    /// curves.csv has the value of every increment.
    void report_missed(const contact::Approach& a) {
        const bool missed = a.ratio < 1 - m_s.penetration_target;
        if (missed && !m_overlap_reported && m_progress != nullptr) {
            std::ostream& out = *m_progress;
            out << "sample " << m_s.sample.seed << ": warning: fibres " << a.fibre_a
                << " (s = " << a.s_a << ") and " << a.fibre_b << " (s = " << a.s_b
                << ") overlap by " << 2 * (1 - a.ratio)
                << " r, more than twice the penetration target: a contact the detection "
                   "missed\n";
            const auto& t = m_model.template term<Fibres>();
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
                out << "  zone " << z << ": fibre " << zs.fibre_l << " on [" << zs.a_l << ", "
                    << zs.b_l << "], fibre " << zs.fibre_m << " on [" << zs.a_m << ", " << zs.b_m
                    << "], image (" << zs.shift[0] << ", " << zs.shift[1] << ", " << zs.shift[2]
                    << "), largest penetration " << zs.max_penetration / m_s.sample.radius << " r, "
                    << count << " elements (" << loaded << " loaded)";
                if (count > 0) {
                    out << " at s_l in [" << lo_l << ", " << hi_l << "], s_m in [" << lo_m << ", "
                        << hi_m << "]";
                }
                out << '\n';
                ++listed;
            }
            if (listed == 0) {
                out << "  no proximity zone holds that pair\n";
            }
        }
        m_overlap_reported = missed;
    }

    /// The row of a converged increment: the case's loads, the contact counts, the audit, the
    /// work, the solver's figures; then the CSV, the progress line, frames and checkpoints.
    void record(const solver::IncrementRecord& rec, const Vector& qr) {
        IncrementRow row;
        row.increment = rec.index;
        const IncrementRow before = m_res.rows.empty() ? IncrementRow{} : m_res.rows.back();
        {
            LoadProbe probe;
            probe.lambda = rec.lambda;
            probe.full_residual = &m_model.full_residual(qr, rec.lambda);
            const auto& f = m_model.template term<Faces>();
            for (std::size_t i = 0; i < f.planes().size(); ++i) {
                probe.plane_forces.push_back(f.force_on_plane(i));
            }
            probe.before = &before;
            probe.initial_volume_fraction = m_sample.volume_fraction;
            m_case.measure(probe, row);
        }
        const auto& t = m_model.template term<Fibres>();
        row.active_elements = t.active_elements();
        row.active_zones = t.active_zones();
        row.max_penetration = t.penetration_ratio() * m_s.penetration_target;
        row.closest_approach = m_audit.ratio; // of this converged state (contact_step)
        row.closest_nominal = m_audit.nominal;
        report_missed(m_audit);
        const auto& visc = m_model.template term<Viscous>();
        row.viscous_work = visc.dissipated_work();
        for (Index i = 2; i < visc.last_forces().size(); i += 9) {
            row.viscous_force += visc.last_forces()[i];
        }
        row.residual = rec.residual;
        // The forces present at the accepted state (NewtonOptions: the largest of the contact
        // terms' total force and the floor), and the out-of-balance against them.
        row.force_scale = rec.force_scale;
        row.out_of_balance = rec.out_of_balance;
        row.contact_slide = rec.contact_slide;
        row.contact_change = rec.contact_change;
        row.travel_updates = rec.travel_updates;
        row.iterations = rec.iterations;
        row.contact_sets = rec.contact_sets;
        row.cuts = rec.cuts;
        row.seconds = std::chrono::duration<double>(clock::now() - m_t0).count();
        m_res.rows.push_back(row);
        m_res.iterations += rec.iterations;
        ++m_this_run;
        if (m_csv.is_open()) {
            detail::write_csv_row(m_csv, row);
            m_csv.flush();
        }
        if (m_progress != nullptr) {
            *m_progress << "increment " << row.increment << ": " << m_case.name() << ' '
                        << row.compression << ", volume fraction " << row.volume_fraction
                        << ", load " << row.load << " (bottom " << row.load_bottom
                        << "), contact elements " << row.active_elements << " (zones "
                        << row.active_zones << "), Newton " << row.iterations << ", " << row.seconds
                        << " s, " << detail::progress_share(m_res.rows, m_case.target());
            if (m_s.viscosity > 0) {
                *m_progress << ", viscous work " << row.viscous_work << " (external "
                            << row.external_work << ")";
            }
            *m_progress << std::endl;
        }
        if (m_s.output_every > 0 && rec.index % m_s.output_every == 0) {
            frame(qr, rec.lambda);
            m_frame_times.push_back(m_case.target() * rec.lambda);
        }
        const bool end_of_slice = m_s.stop_after > 0 && m_this_run >= m_s.stop_after;
        if (end_of_slice || (m_s.checkpoint_every > 0 && rec.index % m_s.checkpoint_every == 0)) {
            save_checkpoint(qr, rec.lambda);
            write_progress_files();
            if (m_files && m_hooks.checkpoint) {
                m_hooks.checkpoint();
            }
        }
    }

    /// The last frame and checkpoint, the result's message, summary.json, the closing lines.
    void finish(const solver::SteppingReport& rep) {
        const double target = m_case.target();
        const bool stopped = (m_s.stop_after > 0 && m_this_run >= m_s.stop_after && !rep.completed)
                             || rep.interrupted;
        // The last state's frame, unless it has one (a frame period that divides the last
        // increment, or a finished run resumed: its last frame is already this state).
        const bool last_framed =
            !m_frame_times.empty() && m_frame_times.back() == target * rep.lambda;
        if (m_s.output_every > 0 && !stopped && !m_res.rows.empty() && !last_framed
            && m_res.rows.back().increment % m_s.output_every != 0) {
            frame(m_q, rep.lambda);
            m_frame_times.push_back(target * rep.lambda);
        }
        m_model.expand(m_q, rep.lambda, m_res.configuration);
        m_res.final_lambda = rep.lambda;
        m_res.completed = rep.completed;
        if (rep.completed) {
            m_res.message = tangle::detail::concat("target ", m_case.name(), " reached");
        } else if (rep.interrupted) {
            m_res.interrupted = true;
            m_res.message = tangle::detail::concat(
                "interrupted after increment ", m_state.increments,
                " (a checkpoint written there); --resume continues");
        } else if (stopped) {
            m_res.message = tangle::detail::concat(
                "stopped after ", m_this_run, " increments as asked; --resume continues");
        } else if (!rep.failed_reason.empty()) {
            // In the user's terms: the case's quantity rather than the load factor.
            m_res.message = tangle::detail::concat(
                "the increment to ", m_case.name(), ' ', target * rep.failed_target, " failed (",
                rep.failed_reason, ") with a step of ", target * rep.failed_step,
                "; a smaller step would be below the smallest, ", m_s.min_step);
            m_res.failure = rep.failure;
        } else {
            m_res.message = rep.message;
            m_res.failure = rep.failure;
        }
        if (!stopped || rep.interrupted) {
            save_checkpoint(m_q, rep.lambda);
        }
        write_progress_files();
        if (m_progress == nullptr) {
            return;
        }
        std::ostream& out = *m_progress;
        out << "sample " << m_s.sample.seed << ": " << m_res.message << "; " << m_case.name() << ' '
            << (m_res.rows.empty() ? 0.0 : m_res.rows.back().compression) << " in "
            << m_res.rows.size() << " increments, " << m_res.iterations << " Newton iterations, "
            << m_res.seconds << " s" << std::endl;
        const solver::LinearStats& ls = m_res.linear;
        out << "sample " << m_s.sample.seed << ": linear solver: " << ls.factorizations
            << " factorisations (" << ls.factorization_seconds << " s), " << ls.analyses
            << " symbolic analyses (" << ls.analysis_seconds << " s; " << ls.embedded << " of "
            << ls.new_patterns << " new patterns on an analysed superset), " << ls.solves
            << " solves (" << ls.solve_seconds << " s)" << std::endl;
        const auto& ph = m_res.phases;
        out << "sample " << m_s.sample.seed << ": assembly on " << ph.threads
            << " thread(s): " << ph.tangents << " tangents and " << ph.residuals
            << " residuals (fibres " << ph.fibres_seconds << " s, contact " << ph.contact_seconds
            << " s, points " << ph.prepare_seconds << " s, patterns " << ph.pattern_seconds
            << " s); " << ph.detections << " detections (" << ph.detect_seconds << " s of "
            << ph.refresh_elements_seconds << " s)" << std::endl;
    }

    // Declared in the order of their construction.
    const CompressionSettings m_s;
    std::ostream* m_progress;
    bool m_resume;
    RunHooks m_hooks;
    bool m_files = false;
    std::ifstream m_checkpoint_in;
    clock::time_point m_t0;
    sample::RandomSample m_sample;
    assembly::ElasticFibres<Element> m_fibres;
    Vector m_ref;
    Case m_case;
    std::vector<std::pair<int, double>> m_chains;
    contact::DetectionSettings m_detection;
    Model m_model;
    solver::Factorization<Linear> m_lin;
    solver::SteppingOptions m_so;
    solver::NewtonOptions m_no;
    solver::ContactLoopOptions m_loop;
    solver::SteppingState m_state;
    CompressionResult m_res;
    Vector m_q;
    double m_lambda0 = 0;
    std::vector<double> m_frame_times;
    std::ofstream m_csv;
    std::unique_ptr<io::PvdSeries> m_fibre_series;
    std::unique_ptr<io::PvdSeries> m_contact_series;
    contact::Approach m_audit;       ///< of the last converged attempt, which its row reuses
    bool m_overlap_reported = false; ///< a missed contact was reported and is still there
    int m_this_run = 0;              ///< increments converged by this invocation
};

/// Runs @p load_case on the sample of @p s (QuasiStaticRun): progress, one line per converged
/// increment, on @p progress (if not null); files, if s.output is set, written as the run goes:
/// settings.txt; curves.csv (one row per increment, flushed); fibres.pvd (fibres with radius
/// and section vectors) and contacts.pvd (each loaded contact element as a segment between its
/// particles, with its normal reaction and friction force) every output_every increments and
/// at the end; checkpoint.txt every checkpoint_every increments (and at a clean stop);
/// summary.json at checkpoints and at the end. With @p resume the run continues exactly from
/// output/checkpoint.txt (same settings, which the caller reads back with read_settings()),
/// rewriting curves.csv up to the checkpoint: the curve is the one of an uninterrupted run.
template<
    beam::BeamElement Element,
    contact::NormalLaw Normal,
    contact::FrictionLaw Friction,
    search::BroadPhase Broad,
    solver::LinearSolver Linear,
    class Case>
    requires LoadCase<Case, Element>
CompressionResult run_quasi_static(
    Case load_case,
    const Normal& normal,
    const Friction& friction,
    const CompressionSettings& s,
    std::ostream* progress = nullptr,
    bool resume = false,
    const RunHooks& hooks = {}) {
    QuasiStaticRun<Case, Element, Normal, Friction, Broad, Linear> run(
        std::move(load_case), normal, friction, s, progress, resume, hooks);
    return run.run();
}

} // namespace tangle::experiment
