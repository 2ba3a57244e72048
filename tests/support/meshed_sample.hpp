#pragma once
// The sample of a run's settings meshed as the quasi-static driver meshes it (quadratic
// elements), with its reference configuration: what the load cases' test suites check a run's
// final configuration against.

#include <tangle/assembly/elastic_fibres.hpp>
#include <tangle/beam/enriched_beam.hpp>
#include <tangle/beam/two_law_kirchhoff.hpp>
#include <tangle/core/types.hpp>
#include <tangle/experiment/settings.hpp>
#include <tangle/sample/periodic_sample.hpp>
#include <tangle/sample/random_sample.hpp>

namespace tangle::test {

struct MeshedSample {
    sample::RandomSample smp;
    assembly::ElasticFibres<beam::QuadraticBeam> fibres;
    Vector ref;

    explicit MeshedSample(const experiment::CompressionSettings& s)
        : smp(sample::generate_sample(s.sample)),
          fibres(sample::mesh_sample<beam::QuadraticBeam>(
              smp, s.element_length, beam::TwoLawKirchhoff<double>(s.young, s.poisson))),
          ref(fibres.reference()) {}
};

} // namespace tangle::test
