#pragma once
/// @file
/// @brief A random sample meshed with beam elements, with its periodic conditions and face
/// conditions as multi-point constraints.

#include <tangle/assembly/dof_map.hpp>
#include <tangle/assembly/elastic_fibres.hpp>
#include <tangle/beam/fibre.hpp>
#include <tangle/core/error.hpp>
#include <tangle/sample/random_sample.hpp>

#include <algorithm>
#include <cmath>
#include <span>
#include <utility>
#include <vector>

namespace tangle::sample {

/// Meshes every fibre of a sample with n = max(1, round(length / element_length)) elements of
/// equal length (nodes at equal arc length along the walk). A fibre shorter than one element
/// (a corner cut) still gets one element: dropping it would break the periodic chain. Section
/// vectors are parallel-transported along each fibre, starting for a linked fibre from the
/// section vector its predecessor ends with, so that matched ends carry the same sections up
/// to the small difference of the two discrete tangents.
template<beam::BeamElement Element, class Material>
std::vector<beam::Fibre<Element>> mesh_sample(
    const RandomSample& sample,
    double element_length,
    const Material& material,
    beam::BeamIntegration integration = {}) {
    require(
        std::isfinite(element_length) && element_length > 0, "mesh_sample: element length",
        element_length, "> 0");
    constexpr int P = Element::order;
    std::vector<beam::Fibre<Element>> out;
    out.reserve(sample.fibres.size());
    Vec3<double> g1 = Vec3<double>::Zero();
    for (std::size_t f = 0; f < sample.fibres.size(); ++f) {
        const auto& path = sample.fibres[f];
        const double len = path.length();
        require(len > 0, "mesh_sample: length of fibre", len, "> 0 (a fibre of zero length)");
        const int n_el = std::max(1, static_cast<int>(std::lround(len / element_length)));
        const auto nodes = resample(path.points, n_el * P);
        Vec3<double> start = Vec3<double>::Zero();
        if (f > 0 && !out.empty()) {
            const Vec3<double> t = (nodes[1] - nodes[0]).normalized();
            start = g1 - g1.dot(t) * t;
            if (!(start.norm() > 1e-6)) {
                start = Vec3<double>::Zero();
            }
        }
        out.push_back(beam::make_fibre_from_nodes<Element>(
            std::span<const Vec3<double>>(nodes), sample.parameters.radius, material, start,
            integration));
        const auto& ref = out.back().reference();
        g1 = ref.template segment<3>(ref.size() - 6).normalized();
    }
    return out;
}

/// Applies the sample's boundary conditions to a DOF map (Durville 2004, "Boundary
/// conditions"):
///  - at every periodic link, the end of one fibre and the start of the next (on opposite
///    faces) get equal in-plane displacements and equal section-vector variations (ties
///    q_next = q_previous + reference difference);
///  - every fibre end stays on its face: its normal coordinate is frozen, or, on the top face
///    z = box.z, follows it down: z = box.z (1 - c lambda), c = `compression` at lambda = 1;
///  - the line's two unmatched extremities keep only that face condition.
///
/// With @p tie_links false (rigid lateral walls in place of the periodic conditions) no end is
/// tied: every fibre is the part of the line inside the box, its ends held in the normal
/// coordinate of their faces and free to slide on them.
template<class Element>
void apply_sample_conditions(
    assembly::DofMap& dofs,
    const assembly::ElasticFibres<Element>& fibres,
    const Vector& reference,
    const RandomSample& sample,
    double compression,
    bool tie_links = true) {
    require(
        std::isfinite(compression) && compression >= 0 && compression < 1,
        "apply_sample_conditions: compression", compression, "in [0, 1)");
    require(
        fibres.fibres() == sample.fibres.size(), "apply_sample_conditions: fibres", fibres.fibres(),
        "one per fibre of the sample");
    const double height = sample.parameters.box.z();
    auto face_condition = [&](std::size_t f, int node, const Face& face) {
        const Index i = fibres.dof(f, node, face.axis);
        const double rate = (face.axis == 2 && face.side == 1) ? -compression * height : 0.0;
        dofs.fix(i, reference[i], rate);
    };
    for (std::size_t f = 0; f < sample.fibres.size(); ++f) {
        const int last = fibres.fibre(f).nodes() - 1;
        face_condition(f, 0, sample.fibres[f].start_face);
        face_condition(f, last, sample.fibres[f].end_face);
    }
    if (!tie_links) {
        return;
    }
    for (const auto& link : sample.links) {
        const int last = fibres.fibre(link.previous).nodes() - 1;
        for (int c = 0; c < 9; ++c) {
            if (c == link.face.axis) {
                continue; // the normal coordinate: the face condition above
            }
            const Index master = fibres.dof(link.previous, last, c);
            const Index slave = fibres.dof(link.next, 0, c);
            dofs.tie(slave, master, reference[slave] - reference[master]);
        }
    }
}

/// The chains of a sample's fibres for the self-exclusion of the contact detection
/// (contact::FibreContact::set_chains(), contact::closest_approach()): the fibres are parts of
/// one line, joined at the periodic links whose ends @p dofs ties (every link with periodic
/// conditions, none between rigid walls). Each run of fibres joined so is one chain, with no
/// contact across its junctions; each fibre gets its chain and the arc length of its start
/// along it.
template<class Element>
std::vector<std::pair<int, double>> line_chains(
    const RandomSample& sample,
    const assembly::ElasticFibres<Element>& fibres,
    const assembly::DofMap& dofs) {
    require(
        fibres.fibres() == sample.fibres.size(), "line_chains: fibres", fibres.fibres(),
        "one per fibre of the sample");
    std::vector<char> joined(sample.fibres.size(), 0);
    for (const auto& link : sample.links) {
        const Index next = fibres.dof(link.next, 0, (link.face.axis + 1) % 3);
        if (link.next == link.previous + 1 && dofs.kind(next) == assembly::DofMap::Kind::tied) {
            joined[link.next] = 1;
        }
    }
    std::vector<std::pair<int, double>> chains;
    chains.reserve(sample.fibres.size());
    int chain = -1;
    double start = 0;
    for (std::size_t f = 0; f < sample.fibres.size(); ++f) {
        if (joined[f] == 0) {
            ++chain;
            start = sample.fibres[f].line_offset;
        }
        chains.emplace_back(chain, sample.fibres[f].line_offset - start);
    }
    return chains;
}

} // namespace tangle::sample
