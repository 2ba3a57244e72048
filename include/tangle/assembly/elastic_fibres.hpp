#pragma once
/// @file
/// @brief The strain energy of a set of fibres as an assembly term, with the global numbering
/// of their nodes.

#include <tangle/assembly/concepts.hpp>
#include <tangle/assembly/dof_map.hpp>
#include <tangle/assembly/sparse_system.hpp>
#include <tangle/beam/concepts.hpp>
#include <tangle/beam/fibre.hpp>
#include <tangle/core/error.hpp>
#include <tangle/core/parallel.hpp>
#include <tangle/core/types.hpp>

#include <algorithm>
#include <array>
#include <memory>
#include <numeric>
#include <string>
#include <utility>
#include <vector>

namespace tangle::assembly {

/// The fibres of a model. Node n of fibre f is global node first_node(f) + n; its 9 DOFs
/// (x0, g1, g2) are 9 (first_node(f) + n) + 0..8. The fibres are immutable and shared between
/// copies (a contact term keeps a copy of the fibres it watches at no cost).
template<beam::BeamElement Element>
class ElasticFibres {
  public:
    static constexpr Roles roles = Role::admissibility;

    using FibreType = beam::Fibre<Element>;

    explicit ElasticFibres(std::vector<FibreType> fibres) {
        auto data = std::make_shared<Data>();
        data->fibres = std::move(fibres);
        data->first_node.reserve(data->fibres.size() + 1);
        Index n = 0;
        for (const auto& f : data->fibres) {
            data->first_node.push_back(n);
            n += f.nodes();
        }
        data->first_node.push_back(n);
        m_data = std::move(data);
    }

    std::size_t fibres() const noexcept { return m_data->fibres.size(); }
    const FibreType& fibre(std::size_t f) const noexcept { return m_data->fibres[f]; }
    Index nodes() const noexcept { return m_data->first_node.back(); }
    Index dofs() const noexcept { return 9 * nodes(); }
    Index first_node(std::size_t f) const noexcept { return m_data->first_node[f]; }
    /// Global DOF of component c (0..8) of node n of fibre f.
    Index dof(std::size_t f, int node, int c) const noexcept {
        return 9 * (m_data->first_node[f] + node) + c;
    }

    /// Reduced indices (DofMap::reduced) of the free or tied position DOFs of every node,
    /// sorted, each once (a tied DOF shares its root's): the unknowns that measure how far a
    /// fibre point moved (solver::NewtonOptions::max_travel with solver::MaxAbsOver).
    std::vector<Index> reduced_position_dofs(const DofMap& map) const {
        std::vector<Index> out;
        for (std::size_t f = 0; f < fibres(); ++f) {
            for (int n = 0; n < fibre(f).nodes(); ++n) {
                for (int c = 0; c < 3; ++c) {
                    if (const Index i = map.reduced(dof(f, n, c)); i >= 0) {
                        out.push_back(i);
                    }
                }
            }
        }
        std::sort(out.begin(), out.end());
        out.erase(std::unique(out.begin(), out.end()), out.end());
        return out;
    }

    /// Travel measure of the fibres' section outlines (solver::NewtonOptions::travel with
    /// solver::MaxAbsOver): the reduced position DOFs at weight 1 and the section vectors' at
    /// the fibre's radius, so that a step that turns a section moves the measure as far as it
    /// moves the section's outline (|d(xi1 g1 + xi2 g2)| <= r (|dg1| + |dg2|) on the disk
    /// |xi| <= r), where the contact particles are. A tied DOF counts once, at the largest of
    /// its weights.
    struct WeightedDofs {
        std::vector<Index> indices;
        std::vector<double> weights;
    };
    WeightedDofs surface_travel(const DofMap& map) const {
        std::vector<std::pair<Index, double>> w;
        for (std::size_t f = 0; f < fibres(); ++f) {
            const double r = static_cast<double>(fibre(f).radius());
            for (int n = 0; n < fibre(f).nodes(); ++n) {
                for (int c = 0; c < 9; ++c) {
                    if (const Index i = map.reduced(dof(f, n, c)); i >= 0) {
                        w.emplace_back(i, c < 3 ? 1.0 : r);
                    }
                }
            }
        }
        std::sort(w.begin(), w.end(), [](const auto& a, const auto& b) {
            return a.first < b.first || (a.first == b.first && a.second > b.second);
        });
        WeightedDofs out;
        for (const auto& [i, wi] : w) {
            if (out.indices.empty() || out.indices.back() != i) {
                out.indices.push_back(i);
                out.weights.push_back(wi);
            }
        }
        return out;
    }

    /// Empty when every element of q is admissible; otherwise which element is inverted and
    /// where. An element is inverted where the orientation of its section frame
    /// det[g1, g2, x0'] has changed sign from the reference (a section turned through the
    /// centre line, or the centre line folded back on itself: x0' reversed, its nodes out of
    /// order along it), checked at 4 P + 1 evenly spaced points of each element of order P,
    /// its ends included. The energy of such a configuration is finite, so Newton can
    /// converge to it; it is no state of a fibre.
    std::string inadmissibility(const Vector& q) const {
        constexpr int samples = 4 * Element::order + 1;
        for (std::size_t f = 0; f < fibres(); ++f) {
            const auto& fib = fibre(f);
            for (int e = 0; e < fib.elements(); ++e) {
                const auto qe = element_vector(q, f, e);
                const auto& ref =
                    fib.reference().template segment<Element::dofs>(9 * FibreType::first_node(e));
                const auto& el = fib.element(e);
                for (int k = 0; k < samples; ++k) {
                    const double zeta = -1.0 + 2.0 * k / (samples - 1);
                    const double d = frame_determinant(el, qe, zeta);
                    const double d0 = frame_determinant(el, ref, zeta);
                    if (!(d * d0 > 0)) {
                        return tangle::detail::concat(
                            "fibre ", f, ", element ", e, " inverted at zeta = ", zeta,
                            ": det[g1, g2, x0'] = ", d, " (", d0, " in the reference)");
                    }
                }
            }
        }
        return {};
    }

    /// Reference placement of all nodes as one full vector.
    Vector reference() const {
        Vector q(dofs());
        for (std::size_t f = 0; f < fibres(); ++f) {
            q.segment(9 * first_node(f), fibre(f).reference().size()) = fibre(f).reference();
        }
        return q;
    }

    /// Nodal vector of element e of fibre f, read off the full vector q.
    typename Element::NodalVector element_vector(const Vector& q, std::size_t f, int e) const {
        return q.segment<Element::dofs>(dof(f, FibreType::first_node(e), 0));
    }

    void declare(SparseSystem& sys) {
        m_blocks.clear();
        m_items.clear();
        std::array<Index, Element::dofs> d{};
        for (std::size_t f = 0; f < fibres(); ++f) {
            for (int e = 0; e < fibre(f).elements(); ++e) {
                std::iota(d.begin(), d.end(), dof(f, FibreType::first_node(e), 0));
                m_blocks.push_back(sys.add_block(d));
                m_items.push_back({f, e});
            }
        }
    }

    /// Forces (and tangents) of the elements, computed on the threads (parallel::for_each) into
    /// the term's work space, then added to the system in the elements' order: the same sums
    /// for any number of threads. One assembly at a time per object (the work space is its own).
    void add_to(const Vector& q, double /*lambda*/, SparseSystem& sys) const {
        const bool matrix = sys.wants_matrix();
        const auto n = static_cast<Index>(m_items.size());
        if (parallel::threads() == 1 || n < parallel_items) {
            typename Element::NodalVector fe;
            typename Element::NodalMatrix ke;
            for (Index b = 0; b < n; ++b) {
                compute(q, b, matrix, fe, ke);
                add(sys, b, matrix, fe, ke);
            }
            return;
        }
        m_fe.resize(m_items.size());
        if (matrix) {
            m_ke.resize(m_items.size());
        }
        typename Element::NodalMatrix unused;
        parallel::for_each(
            n,
            [&](Index b) {
                const auto ub = static_cast<std::size_t>(b);
                compute(q, b, matrix, m_fe[ub], matrix ? m_ke[ub] : unused);
            },
            parallel_items);
        for (Index b = 0; b < n; ++b) {
            const auto ub = static_cast<std::size_t>(b);
            add(sys, b, matrix, m_fe[ub], matrix ? m_ke[ub] : unused);
        }
    }

    double energy(const Vector& q, double /*lambda*/) const {
        double w = 0;
        for (std::size_t f = 0; f < fibres(); ++f) {
            for (int e = 0; e < fibre(f).elements(); ++e) {
                w += fibre(f).element(e).energy(element_vector(q, f, e));
            }
        }
        return w;
    }

    /// Lumped geometric mass per full DOF, for inertia-like terms (ViscousRegularization):
    /// the length a node carries (half the reference distance to each neighbour along its
    /// fibre) on its three position components, times r^2 / 4 (the section's I / A, a disk) on
    /// the six section-vector components. Positive for every node of a fibre of positive length.
    Vector lumped_mass() const {
        Vector m = Vector::Zero(dofs());
        for (std::size_t f = 0; f < fibres(); ++f) {
            const auto& ref = fibre(f).reference();
            const int n = fibre(f).nodes();
            const double rr = static_cast<double>(fibre(f).radius());
            for (int a = 0; a + 1 < n; ++a) {
                const double half =
                    0.5
                    * (ref.template segment<3>(9 * (a + 1)) - ref.template segment<3>(9 * a))
                          .norm();
                for (const int node : {a, a + 1}) {
                    for (int c = 0; c < 9; ++c) {
                        m[dof(f, node, c)] += c < 3 ? half : half * rr * rr / 4;
                    }
                }
            }
        }
        return m;
    }

  private:
    /// Elements below which add_to() stays on the calling thread.
    static constexpr Index parallel_items = 16;

    void compute(
        const Vector& q,
        Index b,
        bool matrix,
        typename Element::NodalVector& fe,
        typename Element::NodalMatrix& ke) const {
        const auto [f, e] = m_items[static_cast<std::size_t>(b)];
        const auto qe = element_vector(q, f, e);
        if (matrix) {
            fibre(f).element(e).tangent(qe, fe, ke);
        } else {
            fibre(f).element(e).internal_forces(qe, fe);
        }
    }

    void
    add(SparseSystem& sys,
        Index b,
        bool matrix,
        const typename Element::NodalVector& fe,
        const typename Element::NodalMatrix& ke) const {
        if (matrix) {
            sys.add(m_blocks[static_cast<std::size_t>(b)], fe, ke);
        } else {
            sys.add_vector(m_blocks[static_cast<std::size_t>(b)], fe);
        }
    }

    template<class Nodal>
    static double frame_determinant(const Element& el, const Nodal& qe, double zeta) {
        const Vec3<double> t = el.centreline_derivative(qe, zeta);
        const Vec3<double> g1 = el.section_vector(qe, zeta, 1);
        const Vec3<double> g2 = el.section_vector(qe, zeta, 2);
        return g1.cross(g2).dot(t);
    }

    struct Data {
        std::vector<FibreType> fibres;
        std::vector<Index> first_node;
    };
    std::shared_ptr<const Data> m_data;
    std::vector<BlockId> m_blocks;
    struct Item {
        std::size_t fibre;
        int element;
    };
    std::vector<Item> m_items; ///< (fibre, element) of each block, in the blocks' order
    // Work space of add_to() on threads.
    mutable std::vector<typename Element::NodalVector> m_fe;
    mutable std::vector<typename Element::NodalMatrix> m_ke;
};

} // namespace tangle::assembly
