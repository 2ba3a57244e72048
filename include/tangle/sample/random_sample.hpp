#pragma once
/// @file
/// @brief Random periodic samples of entangled fibres (Durville 2004, "Generation of random
/// samples"): one long random line of given mean radius of curvature, cut at the faces of a
/// box, each cut re-entering from the opposite face.

#include <tangle/core/error.hpp>
#include <tangle/core/types.hpp>

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>
#include <vector>

namespace tangle::sample {

/// Parameters of a random sample; the defaults are the paper's (unit box, r = 0.0166, mean
/// radius of curvature 0.27, volume fraction 0.02).
struct SampleParameters {
    Vec3<double> box = Vec3<double>::Ones();
    double radius = 0.0166;
    double curvature_radius = 0.27;
    double volume_fraction = 0.02;
    /// Correlation length of the osculating plane (0: the radius of curvature).
    double torsion_length = 0;
    /// Step of the random walk (a length); the tangent turns by step / curvature_radius per step.
    double walk_step = 0.005;
    std::uint64_t seed = 1;
};

/// A face of the box: axis (0, 1, 2) and side (0: the face at 0, 1: the face at box[axis]).
struct Face {
    int axis = 0;
    int side = 0;
    friend bool operator==(const Face&, const Face&) = default;
};

/// One fibre: the part of the line between two face crossings, as the walk's points (first and
/// last exactly on the faces), with the walk's unit tangents at both ends.
struct FibrePath {
    std::vector<Vec3<double>> points;
    Face start_face, end_face;
    Vec3<double> start_tangent = Vec3<double>::UnitX(), end_tangent = Vec3<double>::UnitX();
    double line_offset = 0; ///< arc length of the line before this fibre

    double length() const {
        double l = 0;
        for (std::size_t i = 1; i < points.size(); ++i) {
            l += (points[i] - points[i - 1]).norm();
        }
        return l;
    }
};

/// The end of fibre `previous` on a face continues as the start of fibre `next` on the opposite
/// face: x_start(next) = x_end(previous) - shift * box, shift = +-1 along `face.axis`.
struct PeriodicLink {
    std::size_t previous = 0;
    std::size_t next = 0;
    Face face; ///< the face where `previous` ends
};

/// A sample: fibres, the periodic links between their ends, and what was reached. The line's two
/// extremities (the start of fibre 0, the end of the last fibre) lie on faces but have no
/// partner: the line is finite.
struct RandomSample {
    SampleParameters parameters;
    std::vector<FibrePath> fibres;
    std::vector<PeriodicLink> links;
    double line_length = 0;
    double volume_fraction = 0; ///< line length x pi r^2 / box volume

    std::size_t size() const noexcept { return fibres.size(); }
};

namespace detail {

inline void check(const SampleParameters& p) {
    for (int a = 0; a < 3; ++a) {
        require(std::isfinite(p.box[a]) && p.box[a] > 0, "sample: box length", p.box[a], "> 0");
    }
    const double side = p.box.minCoeff();
    require(
        std::isfinite(p.radius) && p.radius > 0 && 2 * p.radius < side, "sample: fibre radius",
        p.radius, "> 0 and below half the smallest box side");
    require(
        std::isfinite(p.curvature_radius) && p.curvature_radius > 0,
        "sample: mean radius of curvature", p.curvature_radius, "> 0");
    require(
        std::isfinite(p.volume_fraction) && p.volume_fraction > 0 && p.volume_fraction < 0.6,
        "sample: volume fraction", p.volume_fraction,
        "in (0, 0.6) (random fibre packings do not reach beyond)");
    require(
        std::isfinite(p.torsion_length) && p.torsion_length >= 0, "sample: torsion length",
        p.torsion_length, ">= 0");
    require(
        std::isfinite(p.walk_step) && p.walk_step > 0 && p.walk_step <= 0.25 * p.curvature_radius
            && p.walk_step < 0.5 * side,
        "sample: walk step", p.walk_step,
        "> 0, at most a quarter of the radius of curvature and below half the box");
}

/// A unit vector normal to t.
inline Vec3<double> any_normal(const Vec3<double>& t) {
    const Vec3<double> a = std::abs(t.x()) < 0.9 ? Vec3<double>::UnitX() : Vec3<double>::UnitY();
    return t.cross(a).normalized();
}

} // namespace detail

/// Generates a sample. The line is a persistent random walk of the tangent t with a persistent
/// turning axis b (the binormal): at every step of length ds = walk_step, t turns by the fixed
/// angle ds / R about b (R the mean radius of curvature), then b turns about t by a Gaussian
/// angle of variance ds / l_t (l_t = torsion_length, R by default). The discrete curvature is
/// 1 / R at every point, so the mean radius of curvature is R exactly; the osculating plane
/// decorrelates over l_t, so the line is random on the scale of R and does not depend on ds as
/// ds -> 0 (a walk turning about a fresh random axis at every step would instead straighten out
/// as ds -> 0, its persistence length being 2 R^2 / ds).
///
/// The line starts on the face x = 0 at a uniformly random point, heading inwards, and walks
/// until its length reaches volume_fraction x volume / (pi r^2); it then goes on to its next face
/// crossing so that every fibre ends on a face (the volume fraction is exceeded by at most one
/// fibre). At each crossing the step is cut at the exact crossing point: the fibre ends there,
/// and the next fibre starts at the same relative position on the opposite face with the same
/// tangent. Pieces of any length are kept (a corner cut gives a very short fibre, which the
/// mesher still turns into one element).
inline RandomSample generate_sample(const SampleParameters& p) {
    detail::check(p);
    RandomSample out;
    out.parameters = p;
    std::mt19937_64 rng(p.seed);
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    const double target_length =
        p.volume_fraction * p.box.prod() / (std::numbers::pi * p.radius * p.radius);
    const double turn = p.walk_step / p.curvature_radius;

    // Start: face x = 0, inward tangent uniform on the half sphere.
    Vec3<double> x(0.0, p.box.y() * u01(rng), p.box.z() * u01(rng));
    Vec3<double> t;
    do {
        t = Vec3<double>(u01(rng), 2 * u01(rng) - 1, 2 * u01(rng) - 1);
    } while (!(t.norm() <= 1 && t.norm() > 1e-3 && t.x() > 0.05));
    t.normalize();
    Vec3<double> b;
    {
        const Vec3<double> n1 = detail::any_normal(t);
        const double phi = 2 * std::numbers::pi * u01(rng);
        b = std::cos(phi) * n1 + std::sin(phi) * t.cross(n1);
    }
    const double torsion_length = p.torsion_length > 0 ? p.torsion_length : p.curvature_radius;
    std::normal_distribution<double> torsion(0.0, std::sqrt(p.walk_step / torsion_length));
    FibrePath fibre;
    fibre.start_face = {0, 0};
    fibre.start_tangent = t;
    fibre.points.push_back(x);
    double length = 0;
    const std::size_t max_steps =
        static_cast<std::size_t>(100 * target_length / p.walk_step) + 1000000;
    for (std::size_t step = 0;; ++step) {
        require(step < max_steps, "sample: walk steps", step, "a line that keeps crossing faces");
        // One step of length ds, cut at every face it crosses.
        double remaining = p.walk_step;
        while (remaining > 0) {
            double tau = remaining;
            int axis = -1;
            int side = 0;
            for (int a = 0; a < 3; ++a) {
                if (t[a] > 0 && x[a] + tau * t[a] > p.box[a]) {
                    tau = (p.box[a] - x[a]) / t[a];
                    axis = a;
                    side = 1;
                } else if (t[a] < 0 && x[a] + tau * t[a] < 0) {
                    tau = -x[a] / t[a];
                    axis = a;
                    side = 0;
                }
            }
            tau = std::max(tau, 0.0);
            x += tau * t;
            length += tau;
            remaining -= tau;
            if (axis < 0) {
                fibre.points.push_back(x);
                break;
            }
            // Crossing: end this fibre exactly on the face, start the next on the opposite one.
            x[axis] = side == 1 ? p.box[axis] : 0.0;
            if ((x - fibre.points.back()).norm() > 1e-12 * p.box.maxCoeff()
                || fibre.points.size() == 1) {
                fibre.points.push_back(x);
            } else {
                fibre.points.back() = x;
            }
            if (fibre.points.size() == 1) {
                fibre.points.push_back(x); // degenerate: crossing right at the start
            }
            fibre.end_face = {axis, side};
            fibre.end_tangent = t;
            out.fibres.push_back(fibre);
            if (length >= target_length) {
                out.line_length = length;
                out.volume_fraction =
                    length * std::numbers::pi * p.radius * p.radius / p.box.prod();
                return out;
            }
            out.links.push_back({out.fibres.size() - 1, out.fibres.size(), {axis, side}});
            x[axis] = side == 1 ? 0.0 : p.box[axis];
            fibre = FibrePath{};
            fibre.start_face = {axis, 1 - side};
            fibre.start_tangent = t;
            fibre.line_offset = length;
            fibre.points.push_back(x);
        }
        // Turn the tangent by the fixed angle about the binormal, then let the binormal drift.
        t = (Eigen::AngleAxisd(turn, b) * t).normalized();
        b = (Eigen::AngleAxisd(torsion(rng), t) * b);
        b = (b - b.dot(t) * t).normalized();
    }
}

/// Points at equal arc length along a polyline: n + 1 of them, first and last kept exactly.
inline std::vector<Vec3<double>> resample(const std::vector<Vec3<double>>& poly, int n) {
    require(poly.size() >= 2, "resample: polyline points", poly.size(), ">= 2");
    require(n >= 1, "resample: intervals", n, ">= 1");
    std::vector<double> s(poly.size(), 0.0);
    for (std::size_t i = 1; i < poly.size(); ++i) {
        s[i] = s[i - 1] + (poly[i] - poly[i - 1]).norm();
    }
    std::vector<Vec3<double>> out;
    out.reserve(static_cast<std::size_t>(n) + 1);
    out.push_back(poly.front());
    std::size_t j = 1;
    for (int k = 1; k < n; ++k) {
        const double sk = s.back() * k / n;
        while (j + 1 < poly.size() && s[j] < sk) {
            ++j;
        }
        const double seg = s[j] - s[j - 1];
        const double a = seg > 0 ? (sk - s[j - 1]) / seg : 0.0;
        out.push_back((1 - a) * poly[j - 1] + a * poly[j]);
    }
    out.push_back(poly.back());
    return out;
}

} // namespace tangle::sample
