#pragma once
// The sample of a run's settings and load case meshed as the quasi-static driver meshes it
// (quadratic elements), with its reference configuration: what the load cases' test suites
// check a run's final configuration against.

#include <tangle/assembly/elastic_fibres.hpp>
#include <tangle/beam/enriched_beam.hpp>
#include <tangle/beam/two_law_kirchhoff.hpp>
#include <tangle/core/types.hpp>
#include <tangle/experiment/settings.hpp>
#include <tangle/sample/periodic_sample.hpp>
#include <tangle/sample/random_sample.hpp>

#include <algorithm>
#include <cmath>

namespace tangle::test {

struct MeshedSample {
    sample::RandomSample smp;
    assembly::ElasticFibres<beam::QuadraticBeam> fibres;
    Vector ref;

    template<class Case>
    MeshedSample(const experiment::CompressionSettings& s, const Case& load_case)
        : smp(load_case.loaded_sample(sample::generate_sample(s.sample))),
          fibres(sample::mesh_sample<beam::QuadraticBeam>(
              smp, s.element_length, beam::TwoLawKirchhoff<double>(s.young, s.poisson))),
          ref(fibres.reference()) {}

    /// The largest change, from the reference to @p q, of the difference between the two ends
    /// of a periodic link, over the links and their first @p coordinates coordinates but the
    /// link's normal one: 0 where the links are tied.
    double largest_tie_gap(const Vector& q, int coordinates) const {
        double gap = 0;
        for (const auto& link : smp.links) {
            const int last = fibres.fibre(link.previous).nodes() - 1;
            for (int c = 0; c < coordinates; ++c) {
                if (c == link.face.axis) {
                    continue;
                }
                const Index a = fibres.dof(link.previous, last, c);
                const Index b = fibres.dof(link.next, 0, c);
                gap = std::max(gap, std::abs((q[b] - ref[b]) - (q[a] - ref[a])));
            }
        }
        return gap;
    }
};

} // namespace tangle::test
