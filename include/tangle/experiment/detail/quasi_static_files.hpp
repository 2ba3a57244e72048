#pragma once
/// @file
/// @brief QuasiStaticRun: its files (the checkpoint written and read back, settings.txt, curves.csv,
/// summary.json, the ParaView frames).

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
void QuasiStaticRun<Case, Element, Normal, Friction, Broad, Linear>::read_checkpoint() {
    std::istream& in = m_checkpoint_in;
    const std::string file = (m_s.output / "checkpoint.txt").string();
    const io::CheckpointHeader h = io::read_header(in, "quasi_static", file);
    require(
        h.seed == m_s.sample.seed && h.unknowns == m_model.size(),
        "compression: checkpoint of seed", h.seed,
        "the seed and size of the sample of these settings");
    io::read_section(in, "run", "compression");
    m_lambda0 = io::read_double(in);
    m_state.step = io::read_double(in);
    m_state.lambda_previous = io::read_double(in);
    int have = 0;
    in >> have >> m_state.increments >> m_res.iterations;
    m_state.have_previous = have != 0;
    const double seconds_before = io::read_double(in);
    m_res.energy_start.elastic = io::read_double(in);
    m_res.energy_start.contact = io::read_double(in);
    m_res.energy_start.dissipation = io::read_double(in);
    m_res.energy_start.penalty = io::read_double(in);
    m_q = io::read_vector(in);
    m_state.q_previous = io::read_vector(in);
    io::read_section(in, "rows", "compression");
    std::size_t rows = 0;
    in >> rows;
    for (std::size_t i = 0; i < rows && in; ++i) {
        m_res.rows.push_back(detail::read_row_exact(in));
    }
    io::read_section(in, "frames", "compression");
    const Vector frames = io::read_vector(in);
    m_frame_times.assign(frames.begin(), frames.end());
    m_model.template term<Fibres>().load_state(in);
    m_model.template term<Faces>().load_state(in);
    m_model.template term<HeldEnds>().load_state(in);
    m_model.template term<Fibres>().load_detection_history(in);
    m_model.restore_pattern(in);
    io::read_end(in, file);
    require(
        m_q.size() == m_model.size() && m_state.q_previous.size() == m_model.size(),
        "compression: checkpoint", file, "complete (it is truncated or corrupt)");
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
    m_t0 -=
        std::chrono::duration_cast<clock::duration>(std::chrono::duration<double>(seconds_before));
}

template<
    class Case,
    beam::BeamElement Element,
    contact::NormalLaw Normal,
    contact::FrictionLaw Friction,
    search::BroadPhase Broad,
    solver::LinearSolver Linear>
    requires LoadCase<Case, Element>
void QuasiStaticRun<Case, Element, Normal, Friction, Broad, Linear>::save_checkpoint(
    const Vector& qr, double lambda) {
    if (!m_files) {
        return;
    }
    detail::write_atomically(m_s.output / "checkpoint.txt", [&](std::ostream& o) {
        io::write_header(o, {"quasi_static", m_s.sample.seed, qr.size()});
        io::write_section(o, "run");
        o << std::hexfloat << lambda << ' ' << m_state.step << ' ' << m_state.lambda_previous
          << '\n';
        o << std::dec << (m_state.have_previous ? 1 : 0) << ' ' << m_state.increments << ' '
          << m_res.iterations << '\n';
        o << std::hexfloat << std::chrono::duration<double>(clock::now() - m_t0).count() << ' '
          << m_res.energy_start.elastic << ' ' << m_res.energy_start.contact << ' '
          << m_res.energy_start.dissipation << ' ' << m_res.energy_start.penalty << '\n';
        o << std::dec;
        io::write_vector(o, qr);
        io::write_vector(o, m_state.have_previous ? m_state.q_previous : qr);
        io::write_section(o, "rows");
        o << m_res.rows.size() << '\n';
        for (const auto& row : m_res.rows) {
            detail::write_row_exact(o, row);
        }
        io::write_section(o, "frames");
        io::write_vector(
            o, Eigen::Map<const Vector>(
                   m_frame_times.data(), static_cast<Index>(m_frame_times.size())));
        m_model.template term<Fibres>().save_state(o);
        m_model.template term<Faces>().save_state(o);
        m_model.template term<HeldEnds>().save_state(o);
        m_model.template term<Fibres>().save_detection_history(o);
        m_model.save_pattern(o);
        io::write_end(o);
    });
}

template<
    class Case,
    beam::BeamElement Element,
    contact::NormalLaw Normal,
    contact::FrictionLaw Friction,
    search::BroadPhase Broad,
    solver::LinearSolver Linear>
    requires LoadCase<Case, Element>
void QuasiStaticRun<Case, Element, Normal, Friction, Broad, Linear>::open_files() {
    if (!m_files) {
        return;
    }
    detail::write_atomically(
        m_s.output / "settings.txt", [&](std::ostream& o) { write_settings(o, m_s); });
    m_csv.open(m_s.output / "curves.csv", std::ios::out | std::ios::trunc);
    require(
        static_cast<bool>(m_csv), "compression: output file", (m_s.output / "curves.csv").string(),
        "writable");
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

template<
    class Case,
    beam::BeamElement Element,
    contact::NormalLaw Normal,
    contact::FrictionLaw Friction,
    search::BroadPhase Broad,
    solver::LinearSolver Linear>
    requires LoadCase<Case, Element>
void QuasiStaticRun<Case, Element, Normal, Friction, Broad, Linear>::write_progress_files() {
    m_res.fit();
    m_res.seconds = std::chrono::duration<double>(clock::now() - m_t0).count();
    m_res.linear = m_lin.stats();
    const auto& as = m_model.assembly_stats();
    const auto& ct = m_model.template term<Fibres>().timings();
    auto& ph = m_res.phases;
    ph.tangents = as.tangents;
    ph.residuals = as.residuals;
    ph.patterns = as.patterns;
    ph.patterns_kept = as.patterns_kept;
    ph.detections = ct.element_refreshes;
    ph.normal_refreshes = ct.normal_refreshes;
    ph.fibres_seconds = as.term_seconds[0];
    ph.contact_seconds = as.term_seconds[1];
    ph.faces_seconds = as.term_seconds[2] + as.term_seconds[4]; // contact and held ends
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

template<
    class Case,
    beam::BeamElement Element,
    contact::NormalLaw Normal,
    contact::FrictionLaw Friction,
    search::BroadPhase Broad,
    solver::LinearSolver Linear>
    requires LoadCase<Case, Element>
void QuasiStaticRun<Case, Element, Normal, Friction, Broad, Linear>::frame(
    const Vector& qr, double lambda) {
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

} // namespace tangle::experiment
