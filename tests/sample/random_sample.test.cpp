#include "support/random.hpp"

#include <tangle/assembly/dof_map.hpp>
#include <tangle/assembly/elastic_fibres.hpp>
#include <tangle/beam/enriched_beam.hpp>
#include <tangle/beam/two_law_kirchhoff.hpp>
#include <tangle/sample/periodic_sample.hpp>
#include <tangle/sample/random_sample.hpp>

#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

// The unity build puts several test files in one translation unit: each file's names stay in
// its own namespace.
namespace TANGLE_TEST_UNIT {

using namespace tangle;
using namespace tangle::sample;
using Beam = beam::QuadraticBeam;

TEST_SUITE_BEGIN("sample");

namespace {

/// Mean curvature of the quadratic fibres meshed with elements of about h (the nodes
/// mesh_sample gives them) at their element midpoints, kappa = |x' x x''| / |x'|^3 with
/// x' = (x2 - x0) / 2, x'' = x0 - 2 x1 + x2.
double meshed_mean_curvature(const RandomSample& s, double h, double min_length) {
    double sum = 0;
    int n = 0;
    for (const auto& f : s.fibres) {
        if (f.length() < min_length) {
            continue;
        }
        const int n_el = std::max(1, static_cast<int>(std::lround(f.length() / h)));
        const auto x = resample(f.points, 2 * n_el);
        for (int e = 0; e < n_el; ++e) {
            const Vec3<double>& x0 = x[static_cast<std::size_t>(2 * e)];
            const Vec3<double>& x1 = x[static_cast<std::size_t>(2 * e + 1)];
            const Vec3<double>& x2 = x[static_cast<std::size_t>(2 * e + 2)];
            const Vec3<double> d1 = 0.5 * (x2 - x0);
            const Vec3<double> d2 = x0 - 2 * x1 + x2;
            sum += d1.cross(d2).norm() / std::pow(d1.norm(), 3);
            ++n;
        }
    }
    return sum / n;
}

/// Mean of t(s) . t(s + lag) along the whole line (its fibres in order: the tangent is
/// continuous across the periodic links).
double tangent_correlation(const RandomSample& s, double lag) {
    std::vector<std::pair<Vec3<double>, double>> seg; // unit tangent, arc at its start
    for (const auto& f : s.fibres) {
        double arc = f.line_offset;
        for (std::size_t i = 0; i + 1 < f.points.size(); ++i) {
            const Vec3<double> d = f.points[i + 1] - f.points[i];
            if (d.norm() > 0) {
                seg.emplace_back(d.normalized(), arc);
            }
            arc += d.norm();
        }
    }
    double sum = 0;
    int n = 0;
    std::size_t j = 0;
    for (std::size_t i = 0; i < seg.size(); ++i) {
        while (j < seg.size() && seg[j].second < seg[i].second + lag) {
            ++j;
        }
        if (j >= seg.size()) {
            break;
        }
        sum += seg[i].first.dot(seg[j].first);
        ++n;
    }
    REQUIRE(n > 0);
    return sum / n;
}

} // namespace

TEST_CASE("Random sample: seeded and reproducible") {
    SampleParameters p;
    p.seed = 7;
    const RandomSample a = generate_sample(p);
    const RandomSample b = generate_sample(p);
    REQUIRE(a.size() == b.size());
    for (std::size_t f = 0; f < a.size(); ++f) {
        REQUIRE(a.fibres[f].points.size() == b.fibres[f].points.size());
        for (std::size_t i = 0; i < a.fibres[f].points.size(); ++i) {
            CHECK(a.fibres[f].points[i] == b.fibres[f].points[i]);
        }
    }
    p.seed = 8;
    const RandomSample c = generate_sample(p);
    CHECK((c.size() != a.size() || c.fibres[0].points.back() != a.fibres[0].points.back()));
}

TEST_CASE("Random sample: mean radius of curvature within 5 % of the request, on the walk and "
          "on the meshed fibres, independent of the walk step") {
    for (const double rc : {0.27, 0.15}) {
        CAPTURE(rc);
        SampleParameters p;
        p.curvature_radius = rc;
        p.volume_fraction = 0.03; // a long line: about 35 box lengths
        p.seed = 3;
        const RandomSample s = generate_sample(p);
        CHECK(s.line_length > 30);
        // The walk: turning angle over step.
        double sum = 0;
        int n = 0;
        for (const auto& f : s.fibres) {
            for (std::size_t i = 1; i + 1 < f.points.size(); ++i) {
                const Vec3<double> a = f.points[i] - f.points[i - 1];
                const Vec3<double> b = f.points[i + 1] - f.points[i];
                if (a.norm() < 0.99 * p.walk_step || b.norm() < 0.99 * p.walk_step) {
                    continue; // steps cut at a face
                }
                sum += std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0))
                       / p.walk_step;
                ++n;
            }
        }
        CHECK(1 / (sum / n) == doctest::Approx(rc).epsilon(0.05));
        // The meshed quadratic fibres (elements of 0.025).
        CHECK(1 / meshed_mean_curvature(s, 0.025, 0.1) == doctest::Approx(rc).epsilon(0.05));
        // Halving the walk step leaves the line's statistics unchanged: tangent correlation over
        // one radius of curvature.
        SampleParameters fine = p;
        fine.walk_step = 0.5 * p.walk_step;
        const RandomSample sf = generate_sample(fine);
        CHECK(
            tangent_correlation(s, rc)
            == doctest::Approx(tangent_correlation(sf, rc)).epsilon(0.1));
        CHECK(tangent_correlation(s, 10 * rc) < 0.3); // random on the scale of the sample
    }
}

TEST_CASE("Random sample: volume fraction reached within one fibre, every end on a face, matched "
          "ends coincide after a box shift with equal tangents") {
    for (const double phi : {0.02, 0.05}) {
        CAPTURE(phi);
        SampleParameters p;
        p.volume_fraction = phi;
        p.box = Vec3<double>(1.0, 0.8, 1.2);
        p.seed = 11;
        const RandomSample s = generate_sample(p);
        double longest = 0;
        for (const auto& f : s.fibres) {
            longest = std::max(longest, f.length());
        }
        const double per_length = std::numbers::pi * p.radius * p.radius / p.box.prod();
        CHECK(s.volume_fraction >= phi);
        CHECK(s.volume_fraction <= phi + longest * per_length);
        CHECK(s.links.size() == s.size() - 1);
        for (const auto& f : s.fibres) {
            for (const auto& [x, face] :
                 {std::pair{f.points.front(), f.start_face},
                  std::pair{f.points.back(), f.end_face}}) {
                const double target = face.side == 1 ? p.box[face.axis] : 0.0;
                CHECK(x[face.axis] == target);
            }
            bool inside = true;
            for (const auto& x : f.points) {
                inside = inside && (x.array() >= 0).all() && (x.array() <= p.box.array()).all();
            }
            CHECK(inside);
        }
        for (const auto& l : s.links) {
            const auto& a = s.fibres[l.previous];
            const auto& b = s.fibres[l.next];
            CHECK(l.next == l.previous + 1);
            CHECK(b.start_face.axis == l.face.axis);
            CHECK(b.start_face.side == 1 - l.face.side);
            Vec3<double> shift = Vec3<double>::Zero();
            shift[l.face.axis] = (l.face.side == 1 ? 1.0 : -1.0) * p.box[l.face.axis];
            CHECK((a.points.back() - shift - b.points.front()).norm() < 1e-12);
            CHECK((a.end_tangent - b.start_tangent).norm() == 0);
        }
    }
}

TEST_CASE("Random sample: without_short_fibres drops the fibres shorter than the length asked and "
          "the links that touch them, renumbers the others and counts the fibres kept") {
    SampleParameters p;
    p.seed = 4; // the paper's sample of seed 4: corner cuts of 0.43 r and 0.59 r
    const RandomSample s = generate_sample(p);
    const double d = 2 * p.radius;
    std::vector<std::size_t> kept;
    double kept_length = 0;
    for (std::size_t f = 0; f < s.size(); ++f) {
        if (s.fibres[f].length() >= d) {
            kept.push_back(f);
            kept_length += s.fibres[f].length();
        }
    }
    REQUIRE(kept.size() + 2 == s.size());
    const RandomSample t = without_short_fibres(s, d);
    REQUIRE(t.size() == kept.size());
    for (std::size_t k = 0; k < kept.size(); ++k) {
        CHECK(t.fibres[k].points == s.fibres[kept[k]].points);
        CHECK(t.fibres[k].line_offset == s.fibres[kept[k]].line_offset);
    }
    // Each short fibre had a link on each side: four links fewer, and every link left joins
    // the same two fibres as before.
    CHECK(t.links.size() + 4 == s.links.size());
    for (const auto& l : t.links) {
        const auto& a = t.fibres[l.previous];
        const auto& b = t.fibres[l.next];
        Vec3<double> shift = Vec3<double>::Zero();
        shift[l.face.axis] = (l.face.side == 1 ? 1.0 : -1.0) * p.box[l.face.axis];
        CHECK((a.points.back() - shift - b.points.front()).norm() < 1e-12);
        CHECK(a.end_face == l.face);
    }
    const double per_length = std::numbers::pi * p.radius * p.radius / p.box.prod();
    CHECK(t.line_length == doctest::Approx(kept_length).epsilon(1e-12));
    CHECK(t.volume_fraction == doctest::Approx(kept_length * per_length).epsilon(1e-12));
    // Nothing shorter than 0: the same sample.
    const RandomSample same = without_short_fibres(s, 0);
    CHECK(same.size() == s.size());
    CHECK(same.links.size() == s.links.size());
    CHECK(same.volume_fraction == s.volume_fraction);
    CHECK_THROWS_WITH_AS(
        without_short_fibres(s, -1), doctest::Contains("without_short_fibres: length = -1"),
        InvalidArgument);
    CHECK_THROWS_WITH_AS(
        without_short_fibres(s, 10.0), doctest::Contains("without_short_fibres: fibres kept = 0"),
        InvalidArgument);
}

TEST_CASE("Random sample: meshing keeps every fibre, short corner cuts included, and the periodic "
          "and face conditions hold for any displacement") {
    SampleParameters p;
    p.seed = 5;
    const RandomSample s = generate_sample(p);
    const beam::TwoLawKirchhoff<double> mat(1.0, 0.3);
    const double h = 0.025;
    const auto meshed = mesh_sample<Beam>(s, h, mat);
    REQUIRE(meshed.size() == s.size());
    double meshed_length = 0;
    int short_ones = 0;
    for (std::size_t f = 0; f < meshed.size(); ++f) {
        CHECK(meshed[f].elements() >= 1);
        meshed_length += meshed[f].length();
        short_ones += s.fibres[f].length() < 0.5 * h ? 1 : 0;
    }
    CHECK(meshed_length == doctest::Approx(s.line_length).epsilon(2e-3));
    MESSAGE(
        s.size(), " fibres, line length ", s.line_length, ", ", short_ones,
        " shorter than half an element");
    assembly::ElasticFibres<Beam> fibres(meshed);
    const Vector ref = fibres.reference();
    assembly::DofMap dofs(fibres.dofs());
    const double c = 0.9;
    apply_sample_conditions(dofs, fibres, ref, s, c);
    Vector qr(dofs.free_size());
    for (Index i = 0; i < qr.size(); ++i) {
        qr[i] = test::uniform(-1, 1);
    }
    Vector q;
    const double lambda = 0.7;
    dofs.expand(qr, lambda, q);
    const Vector u = q - ref;
    for (const auto& l : s.links) {
        const int last = fibres.fibre(l.previous).nodes() - 1;
        for (int k = 0; k < 9; ++k) {
            const double ua = u[fibres.dof(l.previous, last, k)];
            const double ub = u[fibres.dof(l.next, 0, k)];
            if (k == l.face.axis) {
                const double expected = (l.face.axis == 2) ? -c * lambda * p.box.z() : 0.0;
                // The end on the top face follows it; the start on the bottom face stays.
                CHECK(ua == doctest::Approx(l.face.side == 1 ? expected : 0.0));
                CHECK(ub == doctest::Approx(l.face.side == 1 ? 0.0 : expected));
            } else {
                CHECK(std::abs(ua - ub) < 1e-12);
            }
        }
    }
}

namespace {

/// Smallest periodic distance between walk points of the line more than `gap` apart along it
/// (brute force over all pairs).
double closest_approach(const RandomSample& s, double gap) {
    std::vector<std::pair<Vec3<double>, double>> pts;
    for (const auto& f : s.fibres) {
        double arc = f.line_offset;
        for (std::size_t i = 0; i < f.points.size(); ++i) {
            if (i > 0) {
                arc += (f.points[i] - f.points[i - 1]).norm();
            }
            pts.emplace_back(f.points[i], arc);
        }
    }
    const Vec3<double>& box = s.parameters.box;
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < pts.size(); ++i) {
        for (std::size_t j = i + 1; j < pts.size(); ++j) {
            if (std::abs(pts[j].second - pts[i].second) <= gap) {
                continue;
            }
            Vec3<double> d = pts[i].first - pts[j].first;
            for (int a = 0; a < 3; ++a) {
                d[a] -= box[a] * std::round(d[a] / box[a]);
            }
            best = std::min(best, d.norm());
        }
    }
    return best;
}

} // namespace

TEST_CASE("Random sample: no initial interpenetration, by steering the torsion only") {
    for (const std::uint64_t seed : {1u, 2u, 3u}) {
        CAPTURE(seed);
        SampleParameters p;
        p.seed = seed;
        const RandomSample s = generate_sample(p);
        CHECK(s.unavoided == 0);
        const double clear = 2 * p.radius * (1 + p.clearance);
        // Walk points of parts of the line more than 4 clearances apart along it: never closer
        // than the clearance (less half a walk step, the points being samples of the line).
        const double d = closest_approach(s, 4 * clear);
        CHECK(d >= clear - 0.5 * p.walk_step);
        // The curvature is untouched: the turning angle is still ds / R at every full step.
        const auto& f = s.fibres.front();
        for (std::size_t i = 1; i + 1 < f.points.size(); ++i) {
            const Vec3<double> a = f.points[i] - f.points[i - 1];
            const Vec3<double> b = f.points[i + 1] - f.points[i];
            if (a.norm() > 0.99 * p.walk_step && b.norm() > 0.99 * p.walk_step) {
                CHECK(
                    std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0))
                    == doctest::Approx(p.walk_step / p.curvature_radius).epsilon(1e-6));
            }
        }
        // Control: without steering the same parameters give overlapping fibres.
        p.clearance = -1;
        CHECK(closest_approach(generate_sample(p), 4 * clear) < 2 * p.radius);
    }
}

TEST_CASE("Random sample: bad input is refused before any work") {
    SampleParameters p;
    p.volume_fraction = 0;
    CHECK_THROWS_WITH_AS(
        generate_sample(p), doctest::Contains("volume fraction = 0"), InvalidArgument);
    p.volume_fraction = 0.6;
    CHECK_THROWS_AS(generate_sample(p), InvalidArgument);
    p = {};
    p.radius = 0.6;
    CHECK_THROWS_WITH_AS(generate_sample(p), doctest::Contains("fibre radius"), InvalidArgument);
    p = {};
    p.curvature_radius = -0.27;
    CHECK_THROWS_WITH_AS(
        generate_sample(p), doctest::Contains("radius of curvature"), InvalidArgument);
    p = {};
    p.box = Vec3<double>(1, 0, 1);
    CHECK_THROWS_AS(generate_sample(p), InvalidArgument);
    p = {};
    p.radius = std::nan("");
    CHECK_THROWS_AS(generate_sample(p), InvalidArgument);
}

TEST_SUITE_END();

} // namespace TANGLE_TEST_UNIT
