#pragma once
// One assembly term alone over all DOFs (none prescribed), and the check of its tangent against
// central differences of its residual; central differences of a whole model's residual; a term's
// saved state loaded into another model. A term
// whose state follows the configuration (assembly::ConfigurationTerm) is prepared at every
// configuration first, as Model does.

#include <tangle/assembly/concepts.hpp>
#include <tangle/assembly/dof_map.hpp>
#include <tangle/assembly/sparse_system.hpp>
#include <tangle/core/types.hpp>

#include <Eigen/Dense>

#include <algorithm>
#include <sstream>
#include <utility>

namespace tangle::test {

template<class Term>
void prepare(Term& t, const Vector& q, double lambda) {
    if constexpr (assembly::Declares<Term, assembly::Role::configuration>) {
        t.prepare(q, lambda);
    }
}

template<class Term>
struct TermOnly {
    assembly::DofMap dofs;
    assembly::SparseSystem sys;
    TermOnly(Index n, Term& t) : dofs(n) {
        sys.reset(dofs);
        t.declare(sys);
        sys.finalize_pattern();
    }
    Vector residual(Term& t, const Vector& q, double lambda = 0.0) {
        prepare(t, q, lambda);
        sys.set_zero(false);
        t.add_to(q, lambda, sys);
        return sys.residual();
    }
    Eigen::MatrixXd tangent(Term& t, const Vector& q, double lambda = 0.0) {
        prepare(t, q, lambda);
        sys.set_zero(true);
        t.add_to(q, lambda, sys);
        return Eigen::MatrixXd(sys.matrix());
    }
};

/// Largest relative column error of the assembled tangent against central differences of the
/// residual (step h), over the DOFs the term touches, relative to the tangent's largest entry.
/// The term is left prepared at q.
template<class Term>
double tangent_error(Term& t, const Vector& q, double lambda, double h) {
    prepare(t, q, lambda);
    TermOnly<Term> sys(q.size(), t);
    const Eigen::MatrixXd k = sys.tangent(t, q, lambda);
    const double scale = k.cwiseAbs().maxCoeff();
    double err = 0;
    for (Index j = 0; j < q.size(); ++j) {
        if (k.col(j).norm() == 0 && k.row(j).norm() == 0) {
            continue;
        }
        Vector qp = q;
        Vector qm = q;
        qp[j] += h;
        qm[j] -= h;
        const Vector fd = (sys.residual(t, qp, lambda) - sys.residual(t, qm, lambda)) / (2 * h);
        err = std::max(err, (fd - k.col(j)).norm() / scale);
    }
    prepare(t, q, lambda);
    return err;
}

/// The state of the term @p Term of @p model (save_state()) loaded into the same term of @p other
/// (load_state()); both then assembled at @p q moved by 1e-4 in its first unknown: the residual
/// of @p other, with that of @p model beside it to compare.
template<class Term, class Model>
std::pair<Vector, Vector>
restored_residuals(Model& model, Model& other, const Vector& q, double lambda) {
    std::stringstream saved;
    model.template term<Term>().save_state(saved);
    other.template term<Term>().load_state(saved);
    Vector trial = q;
    trial[0] += 1e-4;
    model.assemble(trial, lambda, false);
    other.assemble(trial, lambda, false);
    return {model.residual(), other.residual()};
}

/// The tangent of @p model (an assembly::Model) at the reduced configuration @p q by central
/// differences of its residual, step @p h.
template<class Model>
Eigen::MatrixXd model_tangent_fd(Model& model, const Vector& q, double lambda, double h) {
    Eigen::MatrixXd k(q.size(), q.size());
    for (Index i = 0; i < q.size(); ++i) {
        Vector qp = q;
        Vector qm = q;
        qp[i] += h;
        qm[i] -= h;
        model.assemble(qp, lambda, false);
        const Vector rp = model.residual();
        model.assemble(qm, lambda, false);
        k.col(i) = (rp - model.residual()) / (2 * h);
    }
    return k;
}

} // namespace tangle::test
