#pragma once
/// @file
/// @brief The strain energy of a set of fibres as an assembly term, with the global numbering
/// of their nodes.

#include <tangle/assembly/concepts.hpp>
#include <tangle/assembly/sparse_system.hpp>
#include <tangle/beam/concepts.hpp>
#include <tangle/beam/fibre.hpp>
#include <tangle/core/types.hpp>

#include <array>
#include <numeric>
#include <vector>

namespace tangle::assembly {

/// The fibres of a model. Node n of fibre f is global node first_node(f) + n; its 9 DOFs
/// (x0, g1, g2) are 9 (first_node(f) + n) + 0..8.
template<beam::BeamElement Element>
class ElasticFibres {
  public:
    using FibreType = beam::Fibre<Element>;

    explicit ElasticFibres(std::vector<FibreType> fibres) : m_fibres(std::move(fibres)) {
        m_first_node.reserve(m_fibres.size() + 1);
        Index n = 0;
        for (const auto& f : m_fibres) {
            m_first_node.push_back(n);
            n += f.nodes();
        }
        m_first_node.push_back(n);
    }

    std::size_t fibres() const noexcept { return m_fibres.size(); }
    const FibreType& fibre(std::size_t f) const noexcept { return m_fibres[f]; }
    Index nodes() const noexcept { return m_first_node.back(); }
    Index dofs() const noexcept { return 9 * nodes(); }
    Index first_node(std::size_t f) const noexcept { return m_first_node[f]; }
    /// Global DOF of component c (0..8) of node n of fibre f.
    Index dof(std::size_t f, int node, int c) const noexcept {
        return 9 * (m_first_node[f] + node) + c;
    }

    /// Reference placement of all nodes as one full vector.
    Vector reference() const {
        Vector q(dofs());
        for (std::size_t f = 0; f < m_fibres.size(); ++f) {
            q.segment(9 * m_first_node[f], m_fibres[f].reference().size()) =
                m_fibres[f].reference();
        }
        return q;
    }

    /// Nodal vector of element e of fibre f, read off the full vector q.
    typename Element::NodalVector element_vector(const Vector& q, std::size_t f, int e) const {
        return q.segment<Element::dofs>(dof(f, FibreType::first_node(e), 0));
    }

    void declare(SparseSystem& sys) {
        m_blocks.clear();
        std::array<Index, Element::dofs> d{};
        for (std::size_t f = 0; f < m_fibres.size(); ++f) {
            for (int e = 0; e < m_fibres[f].elements(); ++e) {
                std::iota(d.begin(), d.end(), dof(f, FibreType::first_node(e), 0));
                m_blocks.push_back(sys.add_block(d));
            }
        }
    }

    void add_to(const Vector& q, double /*lambda*/, SparseSystem& sys) const {
        typename Element::NodalVector fe;
        typename Element::NodalMatrix ke;
        std::size_t b = 0;
        for (std::size_t f = 0; f < m_fibres.size(); ++f) {
            for (int e = 0; e < m_fibres[f].elements(); ++e, ++b) {
                const auto qe = element_vector(q, f, e);
                if (sys.wants_matrix()) {
                    m_fibres[f].element(e).tangent(qe, fe, ke);
                    sys.add(m_blocks[b], fe, ke);
                } else {
                    m_fibres[f].element(e).internal_forces(qe, fe);
                    sys.add_vector(m_blocks[b], fe);
                }
            }
        }
    }

    double energy(const Vector& q, double /*lambda*/) const {
        double w = 0;
        for (std::size_t f = 0; f < m_fibres.size(); ++f) {
            for (int e = 0; e < m_fibres[f].elements(); ++e) {
                w += m_fibres[f].element(e).energy(element_vector(q, f, e));
            }
        }
        return w;
    }

  private:
    std::vector<FibreType> m_fibres;
    std::vector<Index> m_first_node;
    std::vector<BlockId> m_blocks;
};

} // namespace tangle::assembly
