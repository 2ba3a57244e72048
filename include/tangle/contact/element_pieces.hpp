#pragma once
/// @file
/// @brief Broad-phase pieces of beam elements: boxes that provably contain the deformed
/// element, curved or not, with its sections.

#include <tangle/assembly/elastic_fibres.hpp>
#include <tangle/core/types.hpp>
#include <tangle/search/piece.hpp>

#include <Eigen/LU>

#include <cmath>
#include <vector>

namespace tangle::contact {

namespace detail {

/// Matrix taking the values at the P + 1 equally spaced Lagrange nodes to the Bernstein
/// (Bezier) control points of the same polynomial: b = M^-1 x with M(j, i) = B_i(t_j).
template<int P>
const Mat<double, P + 1, P + 1>& lagrange_to_bernstein() {
    static const Mat<double, P + 1, P + 1> m = [] {
        Mat<double, P + 1, P + 1> b;
        for (int j = 0; j <= P; ++j) {
            const double t = static_cast<double>(j) / P;
            for (int i = 0; i <= P; ++i) {
                double binom = 1;
                for (int k = 1; k <= i; ++k) {
                    binom = binom * (P - k + 1) / k;
                }
                b(j, i) = binom * std::pow(t, i) * std::pow(1 - t, P - i);
            }
        }
        return Mat<double, P + 1, P + 1>(b.inverse());
    }();
    return m;
}

} // namespace detail

/// Appends one piece per element of every fibre. The centre line of an element lies in the
/// convex hull of its Bezier control points and every section point x0 + xi1 g1 + xi2 g2
/// (|xi| <= r) within r sqrt(|g1|^2 + |g2|^2) of it, |g| bounded by the control points of g:
/// the box of the control points inflated by that bound plus @p margin contains the element.
/// chain = fibre index, [s0, s1] the element's range of reference arc length.
template<class Element>
void make_element_pieces(
    const assembly::ElasticFibres<Element>& fibres,
    const Vector& q,
    double margin,
    std::vector<search::Piece>& out) {
    constexpr int P = Element::order;
    const auto& to_bezier = detail::lagrange_to_bernstein<P>();
    out.clear();
    for (std::size_t f = 0; f < fibres.fibres(); ++f) {
        const auto& fibre = fibres.fibre(f);
        double s = 0;
        for (int e = 0; e < fibre.elements(); ++e) {
            const auto qe = fibres.element_vector(q, f, e);
            Mat<double, 3, P + 1> x;
            Mat<double, 3, P + 1> g1;
            Mat<double, 3, P + 1> g2;
            for (int k = 0; k <= P; ++k) {
                x.col(k) = qe.template segment<3>(9 * k);
                g1.col(k) = qe.template segment<3>(9 * k + 3);
                g2.col(k) = qe.template segment<3>(9 * k + 6);
            }
            const Mat<double, 3, P + 1> bx = x * to_bezier.transpose();
            const Mat<double, 3, P + 1> b1 = g1 * to_bezier.transpose();
            const Mat<double, 3, P + 1> b2 = g2 * to_bezier.transpose();
            search::Piece p;
            p.box.lo = bx.rowwise().minCoeff();
            p.box.hi = bx.rowwise().maxCoeff();
            const double gmax1 = b1.colwise().norm().maxCoeff();
            const double gmax2 = b2.colwise().norm().maxCoeff();
            p.box.inflate(fibre.radius() * std::sqrt(gmax1 * gmax1 + gmax2 * gmax2) + margin);
            p.chain = static_cast<std::int32_t>(f);
            p.s0 = s;
            s += fibre.element(e).length();
            p.s1 = s;
            out.push_back(p);
        }
    }
}

} // namespace tangle::contact
