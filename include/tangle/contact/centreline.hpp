#pragma once
/// @file
/// @brief Read-only view of one fibre's deformed centre line and sections, by material
/// abscissa, with an optional periodic translation.

#include <tangle/assembly/elastic_fibres.hpp>
#include <tangle/core/error.hpp>
#include <tangle/core/types.hpp>

#include <algorithm>
#include <cmath>
#include <vector>

namespace tangle::contact {

/// Point of a fibre: element, parent coordinate, and the position/tangent/section there.
struct SectionState {
    int element = 0;
    double zeta = 0;
    Vec3<double> x0;  ///< centre
    Vec3<double> dx0; ///< d x0 / d s (material abscissa s), not normalised
    Vec3<double> g1;
    Vec3<double> g2;
};

/// Element e and parent coordinate zeta of abscissa s on a fibre whose element e covers
/// [starts[e], starts[e + 1]] (s clamped to the fibre).
inline void locate_abscissa(const std::vector<double>& starts, double s, int& e, double& zeta) {
    s = std::clamp(s, 0.0, starts.back());
    const auto it = std::upper_bound(starts.begin() + 1, starts.end() - 1, s);
    e = static_cast<int>(it - starts.begin()) - 1;
    const auto k = static_cast<std::size_t>(e);
    zeta = -1.0 + 2.0 * (s - starts[k]) / (starts[k + 1] - starts[k]);
}

/// The material abscissa s of a fibre runs over [0, length]: element e covers
/// [start(e), start(e) + length(e)] (reference arc lengths) and s maps linearly to its parent
/// coordinate zeta in [-1, 1]. For elements built with equal arc-length node spacing this is the
/// reference arc length up to O(h^2 kappa^2) inside curved elements. Positions are those of the
/// configuration q, translated by `translation` (a periodic image).
template<class Element>
class CentrelineView {
  public:
    CentrelineView(
        const assembly::ElasticFibres<Element>& fibres,
        std::size_t fibre,
        const Vector& q,
        const Vec3<double>& translation = Vec3<double>::Zero())
        : m_fibres(&fibres), m_fibre(fibre), m_q(&q), m_translation(translation) {
        const auto& f = fibres.fibre(fibre);
        m_start.resize(static_cast<std::size_t>(f.elements()) + 1, 0.0);
        for (int e = 0; e < f.elements(); ++e) {
            m_start[static_cast<std::size_t>(e) + 1] =
                m_start[static_cast<std::size_t>(e)] + f.element(e).length();
        }
    }

    double length() const noexcept { return m_start.back(); }
    std::size_t fibre() const noexcept { return m_fibre; }
    double radius() const noexcept { return m_fibres->fibre(m_fibre).radius(); }
    int elements() const noexcept { return static_cast<int>(m_start.size()) - 1; }
    /// Abscissa of the start of element e.
    double element_start(int e) const noexcept { return m_start[static_cast<std::size_t>(e)]; }
    double element_length(int e) const noexcept {
        return m_start[static_cast<std::size_t>(e) + 1] - m_start[static_cast<std::size_t>(e)];
    }
    const Vec3<double>& translation() const noexcept { return m_translation; }

    /// Element and parent coordinate of abscissa s (clamped to the fibre).
    void locate(double s, int& e, double& zeta) const noexcept {
        locate_abscissa(m_start, s, e, zeta);
    }

    SectionState at(double s) const {
        SectionState st;
        locate(s, st.element, st.zeta);
        const auto& el = m_fibres->fibre(m_fibre).element(st.element);
        const auto qe = m_fibres->element_vector(*m_q, m_fibre, st.element);
        st.x0 = el.centreline(qe, st.zeta) + m_translation;
        st.dx0 = el.centreline_derivative(qe, st.zeta) * (2.0 / element_length(st.element));
        // On a node shared by two elements the interpolated tangent is one-sided (C0): take
        // the mean of both sides, so that a contact on a node sees no element bias.
        if (st.zeta <= -1.0 + 1e-12 && st.element > 0) {
            const int e0 = st.element - 1;
            const auto q0 = m_fibres->element_vector(*m_q, m_fibre, e0);
            st.dx0 = 0.5
                     * (st.dx0
                        + m_fibres->fibre(m_fibre).element(e0).centreline_derivative(q0, 1.0)
                              * (2.0 / element_length(e0)));
        }
        st.g1 = el.section_vector(qe, st.zeta, 1);
        st.g2 = el.section_vector(qe, st.zeta, 2);
        return st;
    }

    Vec3<double> position(double s) const { return at(s).x0; }

    /// Abscissa of the point of the centre line closest to p, searched on [s0, s1]: a coarse
    /// scan on a few points per element, then Newton on (x0(s) - p) . x0'(s) = 0, clamped.
    double closest_abscissa(const Vec3<double>& p, double s0, double s1) const {
        s0 = std::clamp(s0, 0.0, length());
        s1 = std::clamp(s1, 0.0, length());
        const int e0 = element_of(s0);
        const int e1 = element_of(s1);
        const int samples = 4 * (e1 - e0 + 1);
        double best_s = s0;
        double best_d = (position(s0) - p).squaredNorm();
        for (int k = 1; k <= samples; ++k) {
            const double s = s0 + (s1 - s0) * k / samples;
            const double d = (position(s) - p).squaredNorm();
            if (d < best_d) {
                best_d = d;
                best_s = s;
            }
        }
        double s = best_s;
        for (int it = 0; it < 30; ++it) {
            const SectionState st = at(s);
            const double h = 1e-6 * std::max(element_length(st.element), 1e-300);
            const Vec3<double> r = st.x0 - p;
            const double g = r.dot(st.dx0);
            // Second derivative of x0 by a central difference of the exact first derivative.
            const double sp = std::min(s + h, length());
            const double sm = std::max(s - h, 0.0);
            const Vec3<double> ddx = (at(sp).dx0 - at(sm).dx0) / (sp - sm);
            const double gp = st.dx0.squaredNorm() + r.dot(ddx);
            if (!(gp > 0)) {
                break;
            }
            const double step = -g / gp;
            const double next = std::clamp(s + step, s0, s1);
            if (std::abs(next - s) < 1e-14 * std::max(1.0, length())) {
                s = next;
                break;
            }
            s = next;
        }
        return s;
    }

  private:
    int element_of(double s) const noexcept {
        int e = 0;
        double z = 0;
        locate(s, e, z);
        return e;
    }

    const assembly::ElasticFibres<Element>* m_fibres;
    std::size_t m_fibre;
    const Vector* m_q;
    Vec3<double> m_translation;
    std::vector<double> m_start;
};

} // namespace tangle::contact
