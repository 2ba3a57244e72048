#pragma once
/// @file
/// @brief QuasiStaticRun: the options of the solvers, the relaxation, the increments (the audit, the
/// row of each, the missed-overlap report) and the end of the run.

#include <tangle/experiment/quasi_static.hpp>

namespace tangle::experiment {

template<
    class Case,
    beam::BeamElement Element,
    contact::NormalLaw Normal,
    contact::FrictionLaw Friction,
    search::BroadPhase Broad,
    solver::LinearSolver Linear>
    requires LoadCase<Case, Element>
void QuasiStaticRun<Case, Element, Normal, Friction, Broad, Linear>::configure() {
    const double r = m_s.sample.radius;
    const double target = m_case.target();
    m_so.initial_step = m_s.initial_step / target;
    m_so.max_step = m_s.max_step / target;
    m_so.min_step = m_s.min_step / target;
    m_so.extrapolate = true; // the sample keeps moving the way it moved
    if constexpr (requires { m_case.breakpoints(); }) {
        m_so.breakpoints = m_case.breakpoints();
    }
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

template<
    class Case,
    beam::BeamElement Element,
    contact::NormalLaw Normal,
    contact::FrictionLaw Friction,
    search::BroadPhase Broad,
    solver::LinearSolver Linear>
    requires LoadCase<Case, Element>
bool QuasiStaticRun<Case, Element, Normal, Friction, Broad, Linear>::relax() {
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
    m_res.energy_start = energies(m_q, 0.0);
    if (m_s.output_every > 0) {
        frame(m_q, 0.0);
        m_frame_times.push_back(0.0);
    }
    return true;
}

template<
    class Case,
    beam::BeamElement Element,
    contact::NormalLaw Normal,
    contact::FrictionLaw Friction,
    search::BroadPhase Broad,
    solver::LinearSolver Linear>
    requires LoadCase<Case, Element>
void QuasiStaticRun<Case, Element, Normal, Friction, Broad, Linear>::report_missed(
    const contact::Approach& a) {
    const bool missed = a.missed < 1 - m_s.penetration_target;
    if (missed && !m_overlap_reported && m_progress != nullptr) {
        std::ostream& out = *m_progress;
        out << "sample " << m_s.sample.seed << ": warning: fibres " << a.missed_fibre_a
            << " (s = " << a.missed_s_a << ") and " << a.missed_fibre_b << " (s = " << a.missed_s_b
            << ") overlap by " << 2 * (1 - a.missed)
            << " r, more than twice the penetration target, with no loaded contact element "
               "within an element of it: a contact the detection missed\n";
        const auto& t = m_model.template term<Fibres>();
        const auto& zones = t.zones();
        int listed = 0;
        for (std::size_t z = 0; z < zones.size(); ++z) {
            const auto& zs = zones[z];
            const bool pair = (zs.fibre_l == a.missed_fibre_a && zs.fibre_m == a.missed_fibre_b)
                              || (zs.fibre_l == a.missed_fibre_b && zs.fibre_m == a.missed_fibre_a);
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
            out << "  zone " << z << ": fibre " << zs.fibre_l << " on [" << zs.a_l << ", " << zs.b_l
                << "], fibre " << zs.fibre_m << " on [" << zs.a_m << ", " << zs.b_m << "], image ("
                << zs.shift[0] << ", " << zs.shift[1] << ", " << zs.shift[2]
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

template<
    class Case,
    beam::BeamElement Element,
    contact::NormalLaw Normal,
    contact::FrictionLaw Friction,
    search::BroadPhase Broad,
    solver::LinearSolver Linear>
    requires LoadCase<Case, Element>
void QuasiStaticRun<Case, Element, Normal, Friction, Broad, Linear>::record(
    const solver::IncrementRecord& rec, const Vector& qr) {
    IncrementRow row;
    row.increment = rec.index;
    row.lambda = rec.lambda;
    const IncrementRow before = m_res.rows.empty() ? IncrementRow{} : m_res.rows.back();
    {
        LoadProbe probe;
        probe.lambda = rec.lambda;
        probe.full_residual = &m_model.full_residual(qr, rec.lambda);
        const auto& f = m_model.template term<Faces>();
        for (std::size_t i = 0; i < f.planes().size(); ++i) {
            probe.plane_forces.push_back(f.force_on_plane(i));
        }
        // The friction of the held ends on their planes (the fibres' force on the plane, t),
        // at the state the full residual was just assembled at.
        const auto& held = m_model.template term<HeldEnds>();
        for (std::size_t k = 0; k < held.holds().size(); ++k) {
            const int plane = held.holds()[k].plane;
            if (plane >= 0 && static_cast<std::size_t>(plane) < probe.plane_forces.size()) {
                probe.plane_forces[static_cast<std::size_t>(plane)] += held.last_force(k).second;
            }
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
    row.closest_missed = m_audit.missed;
    report_missed(m_audit);
    const auto& visc = m_model.template term<Viscous>();
    row.viscous_work = visc.dissipated_work();
    for (Index i = 2; i < visc.last_forces().size(); i += 9) {
        row.viscous_force += visc.last_forces()[i];
    }
    {
        const EnergyState e = energies(qr, rec.lambda);
        const EnergyState& e0 = m_res.energy_start;
        row.elastic_energy = e.elastic - e0.elastic;
        row.contact_energy = e.contact - e0.contact;
        row.friction_dissipation = e.dissipation - e0.dissipation;
        row.penalty_work = e.penalty - e0.penalty;
        row.energy_balance = row.external_work + row.penalty_work - row.elastic_energy
                             - row.contact_energy - row.friction_dissipation - row.viscous_work;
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
    if (m_hooks.increment) {
        m_hooks.increment(row, m_model.matrix());
    }
    if (m_progress != nullptr) {
        *m_progress << "increment " << row.increment << ": compression " << row.compression;
        if (row.shear != 0) {
            *m_progress << ", shear " << row.shear << " (load " << row.shear_load << ")";
        }
        *m_progress << ", volume fraction " << row.volume_fraction << ", load " << row.load
                    << " (bottom " << row.load_bottom << "), contact elements "
                    << row.active_elements << " (zones " << row.active_zones << "), Newton "
                    << row.iterations << ", " << row.seconds << " s, "
                    << detail::progress_share(m_res.rows, cycling());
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

template<
    class Case,
    beam::BeamElement Element,
    contact::NormalLaw Normal,
    contact::FrictionLaw Friction,
    search::BroadPhase Broad,
    solver::LinearSolver Linear>
    requires LoadCase<Case, Element>
EnergyState QuasiStaticRun<Case, Element, Normal, Friction, Broad, Linear>::energies(
    const Vector& qr, double lambda) {
    Vector qf;
    m_model.expand(qr, lambda, qf);
    const auto& fibres = m_model.template term<assembly::ElasticFibres<Element>>();
    const auto& contact = m_model.template term<Fibres>();
    const auto& faces = m_model.template term<Faces>();
    EnergyState e;
    e.elastic = fibres.energy(qf, lambda);
    e.contact = contact.energy(qf, lambda) + faces.energy(qf, lambda);
    e.dissipation = contact.friction_dissipation() + faces.friction_dissipation()
                    + m_model.template term<HeldEnds>().friction_dissipation();
    e.penalty = contact.penalty_work() + faces.penalty_work();
    return e;
}

template<
    class Case,
    beam::BeamElement Element,
    contact::NormalLaw Normal,
    contact::FrictionLaw Friction,
    search::BroadPhase Broad,
    solver::LinearSolver Linear>
    requires LoadCase<Case, Element>
void QuasiStaticRun<Case, Element, Normal, Friction, Broad, Linear>::finish(
    const solver::SteppingReport& rep) {
    const double target = m_case.target();
    const bool stopped =
        (m_s.stop_after > 0 && m_this_run >= m_s.stop_after && !rep.completed) || rep.interrupted;
    // The last state's frame, unless it has one (a frame period that divides the last
    // increment, or a finished run resumed: its last frame is already this state).
    const bool last_framed = !m_frame_times.empty() && m_frame_times.back() == target * rep.lambda;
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
            "the increment to ", m_case.name(), ' ', case_value(m_case, rep.failed_target),
            " failed (", rep.failed_reason, ") with a step of ", target * rep.failed_step,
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
    const IncrementRow last = m_res.rows.empty() ? IncrementRow{} : m_res.rows.back();
    out << "sample " << m_s.sample.seed << ": " << m_res.message << "; compression "
        << last.compression;
    if (last.shear != 0) {
        out << ", shear " << last.shear;
    }
    out << " in " << m_res.rows.size() << " increments, " << m_res.iterations
        << " Newton iterations, " << m_res.seconds << " s" << std::endl;
    out << "sample " << m_s.sample.seed << ": in this process " << rep.discarded_iterations
        << " Newton iterations in attempts cut and redone (not counted above), " << rep.snaps
        << " snaps (increments after which the path restarts from the converged state)"
        << std::endl;
    const solver::LinearStats& ls = m_res.linear;
    out << "sample " << m_s.sample.seed << ": linear solver: " << ls.factorizations
        << " factorisations (" << ls.factorization_seconds << " s), " << ls.analyses
        << " symbolic analyses (" << ls.analysis_seconds << " s), " << ls.solves << " solves ("
        << ls.solve_seconds << " s)" << std::endl;
    const auto& ph = m_res.phases;
    out << "sample " << m_s.sample.seed << ": assembly on " << ph.threads
        << " thread(s): " << ph.tangents << " tangents and " << ph.residuals
        << " residuals (fibres " << ph.fibres_seconds << " s, contact " << ph.contact_seconds
        << " s, points " << ph.prepare_seconds << " s, " << ph.patterns << " patterns, "
        << ph.patterns_kept << " of them kept, " << ph.pattern_seconds << " s); " << ph.detections
        << " detections (" << ph.detect_seconds << " s of " << ph.refresh_elements_seconds << " s)"
        << std::endl;
}

} // namespace tangle::experiment
