#pragma once
/// @file
/// @brief The quasi-static driver of a random periodic sample under a LoadCase: the fibres,
/// their contact with one another and with the case's rigid planes, the load stepped from 0 to
/// 1 by the contact-aware stepper, with its files (curves, ParaView series, checkpoints, summary)
/// written as it goes, exact resume, and the independent audit of every converged increment.

#include <tangle/assembly/elastic_fibres.hpp>
#include <tangle/assembly/model.hpp>
#include <tangle/assembly/viscous_regularization.hpp>
#include <tangle/bc/held_end_friction.hpp>
#include <tangle/beam/two_law_kirchhoff.hpp>
#include <tangle/contact/closest_approach.hpp>
#include <tangle/contact/fibre_contact.hpp>
#include <tangle/contact/laws/coulomb.hpp>
#include <tangle/contact/laws/penalty.hpp>
#include <tangle/contact/plane_contact.hpp>
#include <tangle/core/error.hpp>
#include <tangle/core/parallel.hpp>
#include <tangle/experiment/load_case.hpp>
#include <tangle/experiment/results.hpp>
#include <tangle/experiment/settings.hpp>
#include <tangle/io/checkpoint.hpp>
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
    /// Called after each converged increment with its row (as curves.csv writes it) and the
    /// tangent of the increment's last Newton step (reduced unknowns, the matrix the linear
    /// solver factorised): to follow a run live, or to keep tangents for other solvers
    /// (io::write_matrix_market()). Null: never.
    std::function<void(const IncrementRow&, const solver::SparseMatrix&)> increment;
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
    /// Last of the terms: it reads the reactions the others put at the held DOFs.
    using HeldEnds = bc::HeldEndFriction<Friction>;
    using Model =
        assembly::Model<assembly::ElasticFibres<Element>, Fibres, Faces, Viscous, HeldEnds>;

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
          m_t0(prepare()), m_sample(load_case.loaded_sample(sample::generate_sample(s.sample))),
          m_fibres(sample::mesh_sample<Element>(
              m_sample, s.element_length, beam::TwoLawKirchhoff<double>(s.young, s.poisson))),
          m_ref(m_fibres.reference()), m_case(std::move(load_case)),
          m_model(make_model(normal, friction)) {
        m_res.seed = s.sample.seed;
        m_res.fibres = m_fibres.fibres();
        m_res.nodes = m_fibres.nodes();
        m_res.links = m_sample.links.size();
        m_res.initial_volume_fraction = m_sample.volume_fraction;
        m_res.dofs = m_model.size();
        // The contact set changes the pattern about every other factorisation (loop A, contact
        // points that move into another element, contacts that open and close), mostly among
        // pairs of elements met before. The assembly keeps its pattern for a contact set inside
        // it, or widens a new one to the union with it, within 10 % more entries than the
        // exact pattern (SparseSystem::set_pattern_slack()); the factorisation analyses each
        // new pattern it is given, so that an unchanged one costs neither a new pattern nor a
        // comparison. Seed 1 to 90 %: 422 analyses for 2870 factorisations, 976 of 1414
        // patterns kept (with no slack, about one analysis per two factorisations; slacks of
        // 0.25 and 0.5 saved few analyses more, and the zeros' fill cost more than they saved).
        m_model.set_pattern_slack(0.1);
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
                        << case_value(m_case, m_lambda0) << std::endl;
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

    Model make_model(const Normal& normal, const Friction& friction) {
        assembly::DofMap dofs(m_fibres.dofs());
        m_case.prescribe(dofs, m_fibres, m_ref, m_sample);
        m_chains = sample::line_chains(m_sample, m_fibres, dofs);
        contact::ContactSettings cs;
        cs.penalty = m_s.penalty > 0 ? m_s.penalty : m_s.young;
        cs.penetration_target = m_s.penetration_target;
        cs.keep_reach = m_s.keep_reach;
        cs.keep_angle = m_s.keep_angle;
        cs.moving_points = m_s.moving_points;
        cs.crossing_patch = m_s.crossing_patch;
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
        // The junctions of a chain are no fibre ends: their end sections are no contact points
        // of the planes.
        for (const auto& link : m_sample.links) {
            if (m_chains[link.next].first == m_chains[link.previous].first) {
                faces.join_ends(link.previous, link.next);
            }
        }
        // The viscous forces resist the motion relative to the case's affine motion, not the
        // mean flow: the planes then see no systematic viscous force.
        Viscous viscous(
            m_fibres.lumped_mass(), m_s.viscosity * m_s.young, m_case.target(),
            [lc = m_case](const Vector& qn, double ln, double l, Vector& qref) {
                lc.affine(qn, ln, l, qref);
            });
        // The held ends that slide on their plane with friction.
        HeldEnds held(m_case.friction_holds(), friction, m_ref);
        return Model(
            std::move(dofs), m_ref, m_fibres, std::move(between), std::move(faces),
            std::move(viscous), std::move(held));
    }

    /// The stepper's, Newton's and the contact loop's options.
    void configure();

    void read_checkpoint();

    void save_checkpoint(const Vector& qr, double lambda);

    /// settings.txt, curves.csv (rewritten up to the checkpoint's rows) and the ParaView series.
    void open_files();

    /// Relaxation at lambda = 0: a sample generated without steering starts with
    /// interpenetrating fibres; the contact loop pushes them apart (raising each zone's penalty
    /// until its largest penetration is within the target) before any load. A steered sample
    /// has none and this takes no Newton iteration.
    bool relax();

    /// The result's fits, cost and phases so far, and summary.json.
    void write_progress_files();

    /// A ParaView frame: the fibres, and each loaded contact element as a segment between its
    /// particles with its normal reaction and friction force.
    void frame(const Vector& qr, double lambda);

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
            std::vector<contact::Carrier> carriers;
            for (const auto& e : t.elements()) {
                if (e.normal_force > 0 && !e.beyond) {
                    carriers.push_back({e.fibre_l, e.fibre_m, e.s_l, e.s_m});
                }
            }
            m_audit = contact::closest_approach(
                t.fibres(), full, t.cell(l), m_chains,
                m_detection.self_exclusion_radii * m_s.sample.radius, 8, std::move(carriers));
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

    /// An overlap of twice the target that no loaded contact element stands beside (Approach::
    /// missed): a contact the detection missed. Said once per episode, with what the detection
    /// holds for that pair (each zone's intervals, penetration and elements); curves.csv has
    /// the value of every increment.
    void report_missed(const contact::Approach& a);

    /// The row of a converged increment: the case's loads, the contact counts, the audit, the
    /// work, the solver's figures; then the CSV, the progress line, frames and checkpoints.
    void record(const solver::IncrementRecord& rec, const Vector& qr);

    /// The last frame and checkpoint, the result's message, summary.json, the closing lines.
    void finish(const solver::SteppingReport& rep);

    /// The energies of the committed state @p qr at @p lambda (IncrementRow's balance).
    EnergyState energies(const Vector& qr, double lambda);

    /// Whether the case's path turns (Compression with cycles).
    bool cycling() const {
        if constexpr (requires { m_case.cycling(); }) {
            return m_case.cycling();
        } else {
            return false;
        }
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

/// Runs @p load_case with Durville's laws of @p s (run_quasi_static()): the regularised
/// penalty with the regularisation s.regularization x s.penetration_target x r, the
/// regularised Coulomb friction with s.friction and the reversible slip s.slip x r. What
/// run_compression(), run_shear() and run_tension() share.
template<
    beam::BeamElement Element,
    solver::LinearSolver Linear,
    search::BroadPhase Broad,
    class Case>
    requires LoadCase<Case, Element>
CompressionResult run_with_durville_laws(
    Case load_case,
    const CompressionSettings& s,
    std::ostream* progress,
    bool resume,
    const RunHooks& hooks) {
    s.check();
    const double r = s.sample.radius;
    const contact::RegularizedPenalty law(s.regularization * s.penetration_target * r);
    const contact::RegularizedCoulomb coulomb(s.friction, s.slip * r);
    return run_quasi_static<
        Element, contact::RegularizedPenalty, contact::RegularizedCoulomb, Broad, Linear>(
        std::move(load_case), law, coulomb, s, progress, resume, hooks);
}

} // namespace tangle::experiment

// The definitions of the larger member functions.
#include <tangle/experiment/detail/quasi_static_files.hpp>
#include <tangle/experiment/detail/quasi_static_steps.hpp>
