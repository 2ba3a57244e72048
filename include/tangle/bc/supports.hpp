#pragma once
/// @file
/// @brief Supports of beam nodes: clamps and single prescribed components.

#include <tangle/assembly/dof_map.hpp>
#include <tangle/assembly/elastic_fibres.hpp>
#include <tangle/core/types.hpp>

#include <initializer_list>

namespace tangle::bc {

/// Node components, in the order of the 9 nodal DOFs.
enum Component : int { x = 0, y = 1, z = 2, g1x = 3, g1y = 4, g1z = 5, g2x = 6, g2y = 7, g2z = 8 };

/// Fixes the listed components of node @p node of fibre @p f at their reference values.
template<class Element>
void fix_components(
    assembly::DofMap& dofs,
    const assembly::ElasticFibres<Element>& fibres,
    const Vector& reference,
    std::size_t f,
    int node,
    std::initializer_list<int> components) {
    for (const int c : components) {
        const Index i = fibres.dof(f, node, c);
        dofs.fix(i, reference[i]);
    }
}

/// Clamps a node: its centre and both section vectors keep their reference values.
template<class Element>
void clamp(
    assembly::DofMap& dofs,
    const assembly::ElasticFibres<Element>& fibres,
    const Vector& reference,
    std::size_t f,
    int node) {
    fix_components(dofs, fibres, reference, f, node, {0, 1, 2, 3, 4, 5, 6, 7, 8});
}

} // namespace tangle::bc
