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
#include <bit>
#include <cstdint>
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
        // The reference frames' orientations at the samples of inadmissibility().
        data->first_sample.reserve(data->fibres.size() + 1);
        for (const auto& f : data->fibres) {
            data->first_sample.push_back(data->reference_frame.size());
            for (int e = 0; e < f.elements(); ++e) {
                const auto& ref =
                    f.reference().template segment<Element::dofs>(9 * FibreType::first_node(e));
                for (int k = 0; k < frame_samples; ++k) {
                    data->reference_frame.push_back(
                        frame_determinant(f.element(e), ref, frame_sample(k)));
                }
            }
        }
        data->first_sample.push_back(data->reference_frame.size());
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
        // Each fibre on the threads (its first inverted sample, if any), the first in the
        // fibres' order reported.
        m_inverted.assign(fibres(), -1);
        parallel::for_each(
            static_cast<Index>(fibres()),
            [&](Index fi) {
                const auto f = static_cast<std::size_t>(fi);
                const auto& fib = fibre(f);
                const double* d0 = m_data->reference_frame.data() + m_data->first_sample[f];
                for (int e = 0; e < fib.elements(); ++e) {
                    const auto qe = element_vector(q, f, e);
                    for (int k = 0; k < frame_samples; ++k, ++d0) {
                        if (!(frame_determinant(fib.element(e), qe, frame_sample(k)) * *d0 > 0)) {
                            m_inverted[f] = static_cast<std::ptrdiff_t>(e) * frame_samples + k;
                            return;
                        }
                    }
                }
            },
            4);
        for (std::size_t f = 0; f < fibres(); ++f) {
            const std::ptrdiff_t at = m_inverted[f];
            if (at < 0) {
                continue;
            }
            const auto e = static_cast<int>(at / frame_samples);
            const double zeta = frame_sample(static_cast<int>(at % frame_samples));
            const double d = frame_determinant(fibre(f).element(e), element_vector(q, f, e), zeta);
            const double d0 =
                m_data->reference_frame[m_data->first_sample[f] + static_cast<std::size_t>(at)];
            return tangle::detail::concat(
                "fibre ", f, ", element ", e, " inverted at zeta = ", zeta,
                ": det[g1, g2, x0'] = ", d, " (", d0, " in the reference)");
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

    /// Registers one block per element, and cuts each fibre into runs of at most run_length
    /// consecutive elements coloured for add_to(): greedily, in the fibres' order, each run the
    /// first colour that no run met before with a DOF of its own (full or, through ties,
    /// reduced) has.
    void declare(SparseSystem& sys) {
        m_blocks.clear();
        m_items.clear();
        std::array<Index, Element::dofs> d{};
        const DofMap& map = sys.dofs();
        std::vector<std::uint64_t> used_full(static_cast<std::size_t>(dofs()), 0);
        std::vector<std::uint64_t> used_reduced(static_cast<std::size_t>(map.free_size()), 0);
        std::vector<int> colour;   // of each run
        std::vector<Index> starts; // first block of each run, then the block count
        auto each_dof = [&](Index first, Index last, auto&& f) {
            for (Index b = first; b < last; ++b) {
                const auto [fb, e] = m_items[static_cast<std::size_t>(b)];
                for (int i = 0; i < Element::dofs; ++i) {
                    const Index full = dof(fb, FibreType::first_node(e), 0) + i;
                    f(used_full[static_cast<std::size_t>(full)]);
                    if (const Index r = map.reduced(full); r >= 0) {
                        f(used_reduced[static_cast<std::size_t>(r)]);
                    }
                }
            }
        };
        for (std::size_t f = 0; f < fibres(); ++f) {
            for (int e = 0; e < fibre(f).elements(); ++e) {
                std::iota(d.begin(), d.end(), dof(f, FibreType::first_node(e), 0));
                m_blocks.push_back(sys.add_block(d));
                m_items.push_back({f, e});
            }
            const auto end = static_cast<Index>(m_items.size());
            for (Index first = end - fibre(f).elements(); first < end; first += run_length) {
                const Index last = std::min(first + run_length, end);
                std::uint64_t taken = 0;
                each_dof(first, last, [&](std::uint64_t m) { taken |= m; });
                const int c = std::countr_one(taken);
                const std::uint64_t bit = c < 64 ? std::uint64_t{1} << static_cast<unsigned>(c) : 0;
                each_dof(first, last, [&](std::uint64_t& m) { m |= bit; });
                colour.push_back(c);
                starts.push_back(first);
            }
        }
        starts.push_back(static_cast<Index>(m_items.size()));
        // The runs colour by colour, each colour's in the fibres' order (a counting sort).
        const int colours =
            colour.empty() ? 0 : *std::max_element(colour.begin(), colour.end()) + 1;
        m_colour_conflict = colours > 64;
        m_colour_start.assign(static_cast<std::size_t>(colours) + 1, 0);
        for (const int c : colour) {
            ++m_colour_start[static_cast<std::size_t>(c) + 1];
        }
        std::partial_sum(m_colour_start.begin(), m_colour_start.end(), m_colour_start.begin());
        std::vector<Index> fill(m_colour_start.begin(), m_colour_start.end() - 1);
        m_runs.resize(colour.size());
        for (std::size_t k = 0; k < colour.size(); ++k) {
            const auto at = fill[static_cast<std::size_t>(colour[k])]++;
            m_runs[static_cast<std::size_t>(at)] = {starts[k], starts[k + 1]};
        }
    }

    /// Forces (and tangents) of the elements, added to the system run by run (declare()),
    /// colour by colour: the runs of one colour share no DOF, so they go on the threads at once
    /// (parallel::for_each), each run's elements computed and added in their order into entries
    /// of its own. Every entry of the system then sums its elements in the same order for any
    /// number of threads (for entries that two elements share, in the same bits as the
    /// elements' order), and the elements along a run keep the locality of that order. With
    /// tracked reaction rows (SparseSystem::track_reaction_rows(), lists that add() appends
    /// to), or when 64 colours do not suffice, the elements' order on the calling thread.
    void add_to(const Vector& q, double /*lambda*/, SparseSystem& sys) const {
        const bool matrix = sys.wants_matrix();
        auto run = [&](const Run& r) {
            typename Element::NodalVector fe;
            typename Element::NodalMatrix ke;
            for (Index b = r.first; b < r.last; ++b) {
                compute(q, b, matrix, fe, ke);
                add(sys, b, matrix, fe, ke);
            }
        };
        if (sys.tracks_reaction_rows() || m_colour_conflict) {
            run({0, static_cast<Index>(m_items.size())});
            return;
        }
        for (std::size_t c = 0; c + 1 < m_colour_start.size(); ++c) {
            const Index first = m_colour_start[c];
            parallel::for_each(
                m_colour_start[c + 1] - first,
                [&](Index k) { run(m_runs[static_cast<std::size_t>(first + k)]); }, 2, 1);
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

    /// The samples of inadmissibility() in an element: 4 P + 1 evenly spaced, its ends included.
    static constexpr int frame_samples = 4 * Element::order + 1;
    static constexpr double frame_sample(int k) noexcept {
        return -1.0 + 2.0 * k / (frame_samples - 1);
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
        /// det[g1, g2, x0'] of the reference at each sample of inadmissibility(), fibre by
        /// fibre (fibre f's from first_sample[f]).
        std::vector<double> reference_frame;
        std::vector<std::size_t> first_sample;
    };
    std::shared_ptr<const Data> m_data;
    std::vector<BlockId> m_blocks;
    struct Item {
        std::size_t fibre;
        int element;
    };
    std::vector<Item> m_items; ///< (fibre, element) of each block, in the blocks' order
    /// Consecutive elements of one fibre (blocks first to last - 1) that add_to() computes and
    /// adds on one thread, in their order.
    struct Run {
        Index first;
        Index last;
    };
    /// The most elements in a run: enough for the elements' order to keep its locality (two
    /// neighbours share a node's entries; the paper sample's fibres, of about 23 elements, are
    /// one run each, and one thread takes as long as in the elements' order, where runs of 16
    /// took 10 % longer), few enough for a long fibre to give the threads several runs.
    static constexpr Index run_length = 64;
    // The runs by colour (declare()): colour c's are m_runs[m_colour_start[c]] to
    // m_runs[m_colour_start[c + 1] - 1].
    std::vector<Run> m_runs;
    std::vector<Index> m_colour_start;
    bool m_colour_conflict = false;                 ///< more than 64 colours needed
    mutable std::vector<std::ptrdiff_t> m_inverted; ///< inadmissibility(): per fibre, or -1
};

} // namespace tangle::assembly
