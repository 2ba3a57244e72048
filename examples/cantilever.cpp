// Large-deformation cantilevers with the enriched-kinematics beam:
//  - roll-up: an end moment M = 2 pi E I / L bends a straight cantilever into a full circle
//    (Simo & Vu-Quoc 1986);
//  - tip load: a dead tip force P = lambda E I / L^2 against the elastica (Mattiasson 1981).
// Prints one line per converged increment and the errors, writes ParaView series.
//
// Usage: cantilever [--out DIR] [--elements N] [--order 2|3] [--slenderness L/r]
#include <tangle/tangle.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <numbers>
#include <stdexcept>
#include <string>

namespace {

using namespace tangle;

struct Options {
    std::filesystem::path out = "results/demo";
    int elements = 20;
    int order = 2;
    double slenderness = 1000;
};

Options parse(int argc, char** argv) {
    Options o;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        auto value = [&]() -> std::string {
            if (i + 1 >= argc) {
                throw InvalidArgument("option " + a + ": expected a value after it");
            }
            return argv[++i];
        };
        if (a == "--out") {
            o.out = value();
        } else if (a == "--elements") {
            o.elements = std::stoi(value());
        } else if (a == "--order") {
            o.order = std::stoi(value());
        } else if (a == "--slenderness") {
            o.slenderness = std::stod(value());
        } else if (a == "--help" || a == "-h") {
            std::puts("cantilever [--out DIR] [--elements N] [--order 2|3] [--slenderness L/r]\n"
                      "  Roll-up of a cantilever under M = 2 pi EI/L and tip-load cases against\n"
                      "  the elastica; writes DIR/rollup.pvd and DIR/tipload.pvd (ParaView).");
            std::exit(0);
        } else {
            throw InvalidArgument(
                "unknown option " + a
                + ": expected one of --out, --elements, "
                  "--order, --slenderness, --help");
        }
    }
    require(o.elements >= 1, "--elements", o.elements, ">= 1");
    require(o.order == 2 || o.order == 3, "--order", o.order, "2 or 3");
    require(o.slenderness > 1, "--slenderness", o.slenderness, "> 1");
    return o;
}

template<class Element>
using Model = assembly::Model<assembly::ElasticFibres<Element>, bc::NodalLoads, bc::EndMoment>;

template<class Element>
Model<Element> cantilever(const Options& o, double moment) {
    const beam::TwoLawKirchhoff<double> mat(1.0, 0.3);
    const double length = 1.0;
    auto fibre = beam::make_straight_fibre<Element>(
        Vec3<double>::Zero(), Vec3<double>(length, 0, 0), o.elements, length / o.slenderness, mat,
        Vec3<double>::UnitY());
    assembly::ElasticFibres<Element> fibres({std::move(fibre)});
    const Vector ref = fibres.reference();
    assembly::DofMap dofs(fibres.dofs());
    bc::clamp(dofs, fibres, ref, 0, 0);
    const Index g = fibres.dof(0, fibres.fibre(0).nodes() - 1, bc::g1x);
    bc::EndMoment m(g, Vec3<double>::UnitZ(), moment, ref.segment<3>(g));
    return Model<Element>(std::move(dofs), ref, std::move(fibres), bc::NodalLoads{}, m);
}

template<class Element>
int run(const Options& o) {
    using clock = std::chrono::steady_clock;
    const double pi = std::numbers::pi;
    const double r = 1.0 / o.slenderness;
    const double ei = pi * std::pow(r, 4) / 4;
    std::printf(
        "enriched beam, order %d, %d elements, L/r = %g\n", Element::order, o.elements,
        o.slenderness);

    // ---- roll-up ----
    {
        auto model = cantilever<Element>(o, 2 * pi * ei);
        const auto& fibres = model.template term<assembly::ElasticFibres<Element>>();
        io::PvdSeries series(o.out / "rollup.pvd");
        Vector q = model.initial_guess();
        Vector full;
        model.expand(q, 0.0, full);
        series.add(0.0, io::fibres_polydata(fibres, full, model.reference()));
        solver::Factorization<solver::Ldlt> lin;
        solver::SteppingOptions so;
        so.initial_step = 0.1;
        so.max_step = 0.1;
        solver::NewtonOptions no;
        no.line_search = false;
        const auto t0 = clock::now();
        auto rep = solver::solve_incremental(
            model, q, 0.0, lin, so, no, [&](const auto& rec, const Vector& qr) {
                model.expand(qr, rec.lambda, full);
                series.add(rec.lambda, io::fibres_polydata(fibres, full, model.reference()));
                std::printf(
                    "  roll-up  increment %3d  lambda %.4f  newton %2d  |r| %.2e  %.3f s\n",
                    rec.index, rec.lambda, rec.iterations, rec.residual, rec.seconds);
                std::fflush(stdout);
            });
        const double seconds = std::chrono::duration<double>(clock::now() - t0).count();
        model.expand(q, rep.lambda, full);
        const int tip = fibres.fibre(0).nodes() - 1;
        const double err = full.template segment<3>(fibres.dof(0, tip, bc::x)).norm();
        std::printf(
            "roll-up: %s, %zu increments, %d Newton iterations, %.3f s (output included)\n"
            "  tip distance to the clamp: %.3e L (a closed circle gives 0)\n",
            rep.completed ? "completed" : rep.message.c_str(), rep.increments.size(),
            rep.total_iterations, seconds, err);
        if (!rep.completed) {
            return 1;
        }
    }

    // ---- tip load against the elastica ----
    io::PvdSeries series(o.out / "tipload.pvd");
    for (double lambda : {1.0, 2.0, 5.0, 10.0}) {
        auto model = cantilever<Element>(o, 0.0);
        const auto& fibres = model.template term<assembly::ElasticFibres<Element>>();
        const int tip = fibres.fibre(0).nodes() - 1;
        model.template term<bc::NodalLoads>().add(fibres.dof(0, tip, bc::y), lambda * ei);
        Vector q = model.initial_guess();
        solver::Factorization<solver::Ldlt> lin;
        solver::SteppingOptions so;
        so.initial_step = 0.25;
        solver::NewtonOptions no;
        no.line_search = false;
        auto rep =
            solver::solve_incremental(model, q, 0.0, lin, so, no, [](const auto&, const auto&) {});
        Vector full;
        model.expand(q, rep.lambda, full);
        series.add(lambda, io::fibres_polydata(fibres, full, model.reference()));
        const double v = full[fibres.dof(0, tip, bc::y)];
        const double u = 1.0 - full[fibres.dof(0, tip, bc::x)];
        std::printf(
            "tip load P L^2/EI = %4.1f: v/L = %.5f  u/L = %.5f  (%zu increments, %d iterations)\n",
            lambda, v, u, rep.increments.size(), rep.total_iterations);
    }
    std::printf("Mattiasson (1981): 1: 0.30172 0.05643 | 2: 0.49346 0.16064 | 5: 0.71379 0.38763 | "
                "10: 0.81061 0.55500\n");
    std::printf(
        "ParaView series: %s, %s\n", (o.out / "rollup.pvd").c_str(),
        (o.out / "tipload.pvd").c_str());
    return 0;
}

} // namespace

int main(int argc, char** argv) {
    try {
        const Options o = parse(argc, argv);
        return o.order == 2 ? run<beam::QuadraticBeam>(o) : run<beam::CubicBeam>(o);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "cantilever: %s\n", e.what());
        return 2;
    }
}
