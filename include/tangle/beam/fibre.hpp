#pragma once
/// @file
/// @brief A fibre: a chain of beam elements sharing end nodes, built from a curve or polyline,
/// with reference section vectors parallel-transported along the centre line.

#include <tangle/beam/concepts.hpp>
#include <tangle/beam/enriched_beam.hpp>
#include <tangle/core/error.hpp>
#include <tangle/core/types.hpp>

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

namespace tangle::beam {

/// Reference section vectors (G1, G2) at each node of a centre line with unit tangents t_k,
/// by parallel transport (the minimal rotation taking t_k to t_{k+1}, applied to G1): the
/// rotation-minimising (Bishop) frame, free of spurious reference twist. G2 = T x G1, so that
/// (G1, G2, T) is right-handed.
/// @param g1_start first section vector; projected normal to t_0 (any vector not parallel
///        to t_0). A zero vector picks one.
template<class S>
std::vector<std::pair<Vec3<S>, Vec3<S>>>
parallel_transport(std::span<const Vec3<S>> tangents, Vec3<S> g1_start = Vec3<S>::Zero()) {
    std::vector<std::pair<Vec3<S>, Vec3<S>>> frames;
    if (tangents.empty()) {
        return frames;
    }
    frames.reserve(tangents.size());
    const Vec3<S> t0 = tangents[0];
    Vec3<S> g1 = g1_start - g1_start.dot(t0) * t0;
    if (!(g1.norm() > S(1e-8) * std::max(S(1), g1_start.norm()))) {
        // Any unit vector normal to t0: cross with the axis least aligned with it.
        Eigen::Index i = 0;
        t0.cwiseAbs().minCoeff(&i);
        g1 = t0.cross(Vec3<S>::Unit(i));
    }
    g1.normalize();
    frames.emplace_back(g1, t0.cross(g1));
    for (std::size_t k = 1; k < tangents.size(); ++k) {
        const Vec3<S>& ta = tangents[k - 1];
        const Vec3<S>& tb = tangents[k];
        const Vec3<S> v = ta.cross(tb);
        const S c = ta.dot(tb);
        require(
            c > S(-1) + S(1e-12), "parallel_transport: cosine between successive tangents", c,
            "> -1 (a cusp: the centre line turns back on itself)");
        // Rodrigues: R x = c x + v x x + v (v . x) / (1 + c).
        g1 = c * g1 + v.cross(g1) + v * (v.dot(g1) / (S(1) + c));
        g1 -= g1.dot(tb) * tb;
        g1.normalize();
        frames.emplace_back(g1, tb.cross(g1));
    }
    return frames;
}

/// A chain of elements of one order sharing end nodes: element e has the fibre's nodes
/// e P, ..., e P + P. Holds the reference nodal vector of the whole fibre.
template<BeamElement Element>
class Fibre {
  public:
    using Scalar = typename Element::Scalar;
    using S = Scalar;
    static constexpr int order = Element::order;

    Fibre(std::vector<Element> elements, Vector reference, S radius)
        : m_elements(std::move(elements)), m_reference(std::move(reference)), m_radius(radius) {
        require(!m_elements.empty(), "Fibre: number of elements", 0, ">= 1");
        require(
            m_reference.size() == 9 * nodes(), "Fibre: reference vector size", m_reference.size(),
            "9 x nodes");
    }

    int elements() const noexcept { return static_cast<int>(m_elements.size()); }
    int nodes() const noexcept { return elements() * order + 1; }
    const Element& element(int e) const noexcept { return m_elements[static_cast<std::size_t>(e)]; }
    /// First fibre-local node of element e.
    static constexpr int first_node(int e) noexcept { return e * order; }
    /// Reference nodal vector, 9 entries per node: (X0, G1, G2).
    const Vector& reference() const noexcept { return m_reference; }
    S radius() const noexcept { return m_radius; }
    /// Reference arc length.
    S length() const noexcept {
        S l = 0;
        for (const auto& e : m_elements) {
            l += e.length();
        }
        return l;
    }

  private:
    std::vector<Element> m_elements;
    Vector m_reference;
    S m_radius;
};

/// Builds a fibre whose nodes are the given points (n_elements P + 1 of them), tangents
/// from the element interpolation (averaged at shared end nodes), section vectors by
/// parallel transport starting from g1_start.
template<BeamElement Element, class Material>
Fibre<Element> make_fibre_from_nodes(
    std::span<const Vec3<typename Element::Scalar>> points,
    typename Element::Scalar radius,
    const Material& material,
    Vec3<typename Element::Scalar> g1_start = Vec3<typename Element::Scalar>::Zero(),
    BeamIntegration integration = {}) {
    using S = typename Element::Scalar;
    using Shape = typename Element::ShapeType;
    constexpr int P = Element::order;
    const auto n = static_cast<int>(points.size());
    require(
        n >= P + 1 && (n - 1) % P == 0, "make_fibre_from_nodes: number of points", n,
        "n_elements x order + 1");
    require(std::isfinite(radius) && radius > 0, "make_fibre_from_nodes: radius", radius, "> 0");
    for (int k = 0; k < n; ++k) {
        require_all_finite("make_fibre_from_nodes: point", points[static_cast<std::size_t>(k)]);
    }
    const int n_el = (n - 1) / P;
    std::vector<Vec3<S>> tangents(static_cast<std::size_t>(n), Vec3<S>::Zero());
    for (int e = 0; e < n_el; ++e) {
        for (int a = 0; a <= P; ++a) {
            const Vec<S, P + 1> dn = Shape::derivatives(Shape::node_coordinate(a));
            Vec3<S> t = Vec3<S>::Zero();
            for (int b = 0; b <= P; ++b) {
                t += dn[b] * points[static_cast<std::size_t>(e * P + b)];
            }
            const S lt = t.norm();
            if (!(lt > S(0))) {
                throw InvalidArgument(detail::concat(
                    "make_fibre_from_nodes: element ", e, " has a zero tangent at its node ", a,
                    " (coincident nodes?): expected distinct nodes"));
            }
            tangents[static_cast<std::size_t>(e * P + a)] += t / lt;
        }
    }
    for (auto& t : tangents) {
        t.normalize();
    }
    const auto frames = parallel_transport<S>(tangents, g1_start);
    Vector reference(9 * n);
    for (Index k = 0; k < n; ++k) {
        const auto uk = static_cast<std::size_t>(k);
        reference.segment<3>(9 * k) = points[uk];
        reference.segment<3>(9 * k + 3) = frames[uk].first;
        reference.segment<3>(9 * k + 6) = frames[uk].second;
    }
    std::vector<Element> elements;
    elements.reserve(static_cast<std::size_t>(n_el));
    for (int e = 0; e < n_el; ++e) {
        const typename Element::NodalVector qe = reference.segment<Element::dofs>(9 * e * P);
        elements.emplace_back(qe, radius, material, integration);
    }
    return Fibre<Element>(std::move(elements), std::move(reference), radius);
}

/// Builds a fibre along a parametric curve c(t), t in [0, 1], with n_elements elements of
/// equal arc length (the arc length is integrated numerically on a fine sampling).
template<BeamElement Element, class Material, class Curve>
Fibre<Element> make_fibre(
    const Curve& curve,
    int n_elements,
    typename Element::Scalar radius,
    const Material& material,
    Vec3<typename Element::Scalar> g1_start = Vec3<typename Element::Scalar>::Zero(),
    BeamIntegration integration = {}) {
    using S = typename Element::Scalar;
    constexpr int P = Element::order;
    require(n_elements >= 1, "make_fibre: number of elements", n_elements, ">= 1");
    const int n_nodes = n_elements * P + 1;
    // Cumulative arc length on a fine sampling, then linear inversion.
    const int fine = std::max(64 * n_nodes, 1024);
    std::vector<S> t(static_cast<std::size_t>(fine + 1));
    std::vector<S> s(static_cast<std::size_t>(fine + 1), S(0));
    Vec3<S> prev = curve(S(0));
    require_all_finite("make_fibre: curve(0)", prev);
    for (int i = 0; i <= fine; ++i) {
        const auto ui = static_cast<std::size_t>(i);
        t[ui] = S(i) / S(fine);
        if (i > 0) {
            const Vec3<S> x = curve(t[ui]);
            require_all_finite("make_fibre: curve point", x);
            s[ui] = s[ui - 1] + (x - prev).norm();
            prev = x;
        }
    }
    const S total = s.back();
    require(total > 0, "make_fibre: curve length", total, "> 0");
    std::vector<Vec3<S>> points;
    points.reserve(static_cast<std::size_t>(n_nodes));
    std::size_t j = 0;
    for (int k = 0; k < n_nodes; ++k) {
        const S target = total * S(k) / S(n_nodes - 1);
        while (j + 1 < s.size() - 1 && s[j + 1] < target) {
            ++j;
        }
        const S ds = s[j + 1] - s[j];
        const S a = ds > 0 ? std::clamp((target - s[j]) / ds, S(0), S(1)) : S(0);
        points.push_back(curve(t[j] + a * (t[j + 1] - t[j])));
    }
    return make_fibre_from_nodes<Element>(
        std::span<const Vec3<S>>(points), radius, material, g1_start, integration);
}

/// A straight fibre from a to b.
template<BeamElement Element, class Material>
Fibre<Element> make_straight_fibre(
    const Vec3<typename Element::Scalar>& a,
    const Vec3<typename Element::Scalar>& b,
    int n_elements,
    typename Element::Scalar radius,
    const Material& material,
    Vec3<typename Element::Scalar> g1_start = Vec3<typename Element::Scalar>::Zero(),
    BeamIntegration integration = {}) {
    using S = typename Element::Scalar;
    require(n_elements >= 1, "make_straight_fibre: number of elements", n_elements, ">= 1");
    require((b - a).norm() > 0, "make_straight_fibre: length", (b - a).norm(), "> 0");
    const int n = n_elements * Element::order + 1;
    std::vector<Vec3<S>> points;
    for (int k = 0; k < n; ++k) {
        points.push_back(a + (b - a) * (S(k) / S(n - 1)));
    }
    return make_fibre_from_nodes<Element>(
        std::span<const Vec3<S>>(points), radius, material, g1_start, integration);
}

} // namespace tangle::beam
