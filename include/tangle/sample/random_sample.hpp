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
#include <limits>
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
    /// Fibres never start interpenetrating: the walk keeps its centre line at least
    /// 2 r (1 + clearance) from every part of the line already placed (periodic images
    /// included), steering by its torsion only (see generate_sample). Negative: no steering,
    /// the line crosses itself freely.
    double clearance = 0.1;
    /// How far ahead the walk looks for obstacles (0: 1.5 sqrt(4 R r), the arc over which a
    /// curve of radius R moves sideways by 2r).
    double look_ahead = 0;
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
    /// Steps where no torsion could keep the clearance over the look-ahead (the best one was
    /// taken): 0 in a sample free of initial overlaps.
    std::size_t unavoided = 0;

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

/// Walk points already placed, hashed on a periodic grid, for the clearance test.
class PointGrid {
  public:
    PointGrid(const Vec3<double>& box, double cell) : m_box(box) {
        for (std::size_t a = 0; a < 3; ++a) {
            m_n[a] = std::max(1, static_cast<int>(std::floor(box[static_cast<Index>(a)] / cell)));
        }
        m_cells.resize(
            static_cast<std::size_t>(m_n[0]) * static_cast<std::size_t>(m_n[1])
            * static_cast<std::size_t>(m_n[2]));
    }
    void add(const Vec3<double>& x, double arc) {
        m_cells[cell_index(cell_of(x))].push_back({x, arc});
    }
    /// Smallest periodic distance from x to the points placed before arc length `before`
    /// (infinity if none within the neighbouring cells).
    double distance(const Vec3<double>& x, double before) const {
        const auto c = cell_of(x);
        double best = std::numeric_limits<double>::infinity();
        for (int i = -1; i <= 1; ++i) {
            for (int j = -1; j <= 1; ++j) {
                for (int k = -1; k <= 1; ++k) {
                    const std::array<int, 3> n{c[0] + i, c[1] + j, c[2] + k};
                    for (const auto& pt : m_cells[cell_index(n)]) {
                        if (pt.arc > before) {
                            continue;
                        }
                        Vec3<double> d = x - pt.x;
                        for (int a = 0; a < 3; ++a) {
                            d[a] -= m_box[a] * std::round(d[a] / m_box[a]);
                        }
                        best = std::min(best, d.norm());
                    }
                }
            }
        }
        return best;
    }

  private:
    struct Point {
        Vec3<double> x;
        double arc;
    };
    std::array<int, 3> cell_of(const Vec3<double>& x) const {
        std::array<int, 3> c{};
        for (std::size_t a = 0; a < 3; ++a) {
            const auto ia = static_cast<Index>(a);
            const double u = x[ia] / m_box[ia] - std::floor(x[ia] / m_box[ia]);
            c[a] = std::min(m_n[a] - 1, static_cast<int>(u * m_n[a]));
        }
        return c;
    }
    std::size_t cell_index(std::array<int, 3> c) const {
        for (std::size_t a = 0; a < 3; ++a) {
            c[a] = ((c[a] % m_n[a]) + m_n[a]) % m_n[a];
        }
        return (static_cast<std::size_t>(c[2]) * static_cast<std::size_t>(m_n[1])
                + static_cast<std::size_t>(c[1]))
                   * static_cast<std::size_t>(m_n[0])
               + static_cast<std::size_t>(c[0]);
    }
    Vec3<double> m_box;
    std::array<int, 3> m_n{};
    std::vector<std::vector<Point>> m_cells;
};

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
///
/// Clearance (on by default): a random line crosses itself, and a sample cut from it starts with
/// interpenetrating fibres (with the paper's parameters, 12 to 26 overlapping crossings, up to
/// 1.8 r deep), which no quasi-static solver can start from. At every step the walk therefore
/// looks ahead along the circular arc its binormal defines and, if that arc comes closer than
/// 2 r (1 + clearance) to a point of the line placed earlier (periodic images included; the last
/// 4 r (1 + clearance) of arc are not obstacles), it turns its binormal about the tangent by the
/// smallest multiple of 15 degrees that clears the arc, or the one that gets closest. Only the
/// torsion changes: the curvature stays 1 / R at every step. Steps where no turn clears are
/// counted in RandomSample::unavoided.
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
    const double clear = 2 * p.radius * (1 + p.clearance);
    const double look =
        p.look_ahead > 0 ? p.look_ahead : 1.5 * std::sqrt(4 * p.curvature_radius * p.radius);
    const int look_steps = std::max(1, static_cast<int>(std::ceil(look / p.walk_step)));
    detail::PointGrid grid(p.box, std::max(clear, 1e-12));
    const bool steer = p.clearance >= 0;
    // Smallest distance of the arc ahead (binormal bb) to the line placed so far.
    auto arc_clearance = [&](const Vec3<double>& x0, const Vec3<double>& t0, const Vec3<double>& bb,
                             double s_now) {
        Vec3<double> xx = x0;
        Vec3<double> tt = t0;
        const Eigen::AngleAxisd rot(turn, bb);
        double best = std::numeric_limits<double>::infinity();
        for (int k = 1; k <= look_steps; ++k) {
            tt = (rot * tt).normalized();
            xx += p.walk_step * tt;
            best = std::min(best, grid.distance(xx, s_now - 2 * clear));
            if (best < clear) {
                break;
            }
        }
        return best;
    };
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
                if (steer) {
                    grid.add(x, length);
                }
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
        // Let the binormal drift, steer it clear of the line placed so far, then turn the
        // tangent by the fixed angle about it.
        b = (Eigen::AngleAxisd(torsion(rng), t) * b);
        b = (b - b.dot(t) * t).normalized();
        if (steer && arc_clearance(x, t, b, length) < clear) {
            double best = -1;
            Vec3<double> best_b = b;
            bool cleared = false;
            for (int k = 1; k <= 12 && !cleared; ++k) {
                for (const double sign : {1.0, -1.0}) {
                    const Vec3<double> bk =
                        (Eigen::AngleAxisd(sign * k * std::numbers::pi / 12, t) * b).normalized();
                    const double d = arc_clearance(x, t, bk, length);
                    if (d > best) {
                        best = d;
                        best_b = bk;
                    }
                    if (d >= clear) {
                        cleared = true;
                        break;
                    }
                }
            }
            out.unavoided += cleared ? 0 : 1;
            b = best_b;
        }
        t = (Eigen::AngleAxisd(turn, b) * t).normalized();
    }
}

/// The sample without its fibres shorter than @p min_length, and without the links that join
/// them to their neighbours (whose ends become free ends on their faces); the line length and
/// the volume fraction count the fibres kept, each fibre keeps its line offset. For samples
/// whose links are not tied (a box of separate fibres between rigid walls): the corner cuts
/// of the line, pieces shorter than their diameter, are no beams.
inline RandomSample without_short_fibres(const RandomSample& s, double min_length) {
    require(
        std::isfinite(min_length) && min_length >= 0, "without_short_fibres: length", min_length,
        ">= 0");
    RandomSample out;
    out.parameters = s.parameters;
    out.unavoided = s.unavoided;
    std::vector<std::size_t> index(s.fibres.size(), s.fibres.size());
    double removed = 0;
    for (std::size_t f = 0; f < s.fibres.size(); ++f) {
        const double l = s.fibres[f].length();
        if (l < min_length) {
            removed += l;
            continue;
        }
        index[f] = out.fibres.size();
        out.fibres.push_back(s.fibres[f]);
    }
    for (const auto& link : s.links) {
        if (index[link.previous] < out.fibres.size() && index[link.next] < out.fibres.size()) {
            out.links.push_back({index[link.previous], index[link.next], link.face});
        }
    }
    require(
        !out.fibres.empty(), "without_short_fibres: fibres kept", out.fibres.size(),
        "at least one (every fibre is shorter than the length asked)");
    out.line_length = s.line_length - removed;
    out.volume_fraction =
        s.line_length > 0 ? s.volume_fraction * (out.line_length / s.line_length) : 0.0;
    return out;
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
