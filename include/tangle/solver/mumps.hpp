#pragma once
/// @file
/// @brief MUMPS as a LinearSolver model: the multifrontal sparse LU with threshold pivoting
/// (P. R. Amestoy, I. S. Duff, J. Koster and J.-Y. L'Excellent, SIAM J. Matrix Anal. Appl.
/// 23(1), 2001) that a distributed run uses, here its sequential double-precision library.
///
/// Optional: this header needs MUMPS (Debian's libmumps-seq-dev). The CMake option
/// TANGLE_WITH_MUMPS (on by default) finds it with find_package(MUMPS) and provides the target
/// tangle::mumps, which links it and defines TANGLE_HAVE_MUMPS; the rest of the library never
/// includes this header.

#include <tangle/core/error.hpp>
#include <tangle/solver/concepts.hpp>

#include <algorithm>
#include <dmumps_c.h>
#include <string>
#include <vector>

namespace tangle::solver {

/// A = L U by MUMPS (unsymmetric, threshold partial pivoting, CNTL(1) = 0.01), in Eigen's
/// interface: analyzePattern() (MUMPS's analysis, with the ordering of ordering()),
/// factorize() on the analysed pattern, solve(). Not copyable (it owns a MUMPS instance); one
/// thread at a time per object. MUMPS's own threads follow OMP_NUM_THREADS where its build has
/// them.
class Mumps {
  public:
    /// MUMPS's orderings (ICNTL(7)); the Debian build has AMD, AMF, QAMD and PORD.
    enum class Ordering { amd = 0, amf = 2, pord = 4, qamd = 6, automatic = 7 };

    explicit Mumps(Ordering ordering = Ordering::automatic) {
        m_id.comm_fortran = -987654; // USE_COMM_WORLD of MUMPS's examples
        m_id.par = 1;
        m_id.sym = 0;
        m_id.job = -1;
        dmumps_c(&m_id);
        m_initialised = m_id.infog[0] >= 0;
        m_id.icntl[0] = -1; // no messages on the streams
        m_id.icntl[1] = -1;
        m_id.icntl[2] = -1;
        m_id.icntl[3] = 0;
        m_id.icntl[6] = static_cast<MUMPS_INT>(ordering);
    }
    Mumps(const Mumps&) = delete;
    Mumps& operator=(const Mumps&) = delete;
    ~Mumps() {
        if (m_initialised) {
            m_id.job = -2;
            dmumps_c(&m_id);
        }
    }

    /// MUMPS's analysis of a's pattern (the values are not read).
    void analyzePattern(const SparseMatrix& a) {
        m_info = Eigen::InvalidInput;
        m_analyzed = false;
        if (!m_initialised || a.rows() != a.cols()) {
            m_message = m_initialised ? "not square" : "MUMPS did not initialise";
            return;
        }
        const auto nnz = static_cast<std::size_t>(a.nonZeros());
        m_irn.resize(nnz);
        m_jcn.resize(nnz);
        m_values.assign(nnz, 0.0);
        std::size_t k = 0;
        for (Index c = 0; c < a.outerSize(); ++c) {
            for (SparseMatrix::InnerIterator it(a, c); it; ++it, ++k) {
                m_irn[k] = static_cast<MUMPS_INT>(it.row() + 1);
                m_jcn[k] = static_cast<MUMPS_INT>(c + 1);
            }
        }
        m_id.n = static_cast<MUMPS_INT>(a.rows());
        m_id.nnz = static_cast<MUMPS_INT8>(nnz);
        m_id.irn = m_irn.data();
        m_id.jcn = m_jcn.data();
        m_id.a = m_values.data();
        m_id.job = 1;
        dmumps_c(&m_id);
        m_analyzed = check("analysis");
        m_info = m_analyzed ? Eigen::Success : Eigen::NumericalIssue;
    }

    /// Factorises a, whose pattern is the analysed one (InvalidInput in info() otherwise).
    void factorize(const SparseMatrix& a) {
        if (!m_analyzed || a.rows() != m_id.n
            || a.nonZeros() != static_cast<Index>(m_values.size())) {
            m_info = Eigen::InvalidInput;
            m_message = "the pattern is not the analysed one";
            return;
        }
        std::size_t k = 0;
        for (Index c = 0; c < a.outerSize(); ++c) {
            for (SparseMatrix::InnerIterator it(a, c); it; ++it, ++k) {
                if (m_irn[k] != it.row() + 1 || m_jcn[k] != c + 1) {
                    m_info = Eigen::InvalidInput;
                    m_message = "the pattern is not the analysed one";
                    return;
                }
                m_values[k] = it.value();
            }
        }
        // More working space than MUMPS's estimate when it asks for it (INFOG(1) = -9).
        for (int attempt = 0; attempt < 4; ++attempt) {
            m_id.job = 2;
            dmumps_c(&m_id);
            if (m_id.infog[0] != -9) {
                break;
            }
            m_id.icntl[13] += 40; // ICNTL(14): percentage of extra working space
        }
        m_info = check("factorisation") ? Eigen::Success : Eigen::NumericalIssue;
    }

    void compute(const SparseMatrix& a) {
        analyzePattern(a);
        if (m_info == Eigen::Success) {
            factorize(a);
        }
    }

    Eigen::ComputationInfo info() const noexcept { return m_info; }

    /// x = A^-1 b (NumericalIssue in info() when MUMPS's solve fails).
    Vector solve(const Vector& b) {
        Vector x = b;
        if (m_info != Eigen::Success || b.size() != m_id.n) {
            m_info = Eigen::InvalidInput;
            return x;
        }
        m_id.rhs = x.data();
        m_id.nrhs = 1;
        m_id.lrhs = m_id.n;
        m_id.job = 3;
        dmumps_c(&m_id);
        if (!check("solve")) {
            m_info = Eigen::NumericalIssue;
        }
        return x;
    }

    /// MUMPS's last error, with INFOG(1) and INFOG(2) (empty after a success).
    const std::string& message() const noexcept { return m_message; }
    /// Entries of the factors (INFOG(29)), once factorised.
    double factor_entries() const noexcept { return static_cast<double>(m_id.infog[28]); }

  private:
    bool check(const char* phase) {
        if (m_id.infog[0] >= 0) {
            m_message.clear();
            return true;
        }
        m_message = tangle::detail::concat(
            "MUMPS ", phase, ": INFOG(1) = ", m_id.infog[0], ", INFOG(2) = ", m_id.infog[1]);
        return false;
    }

    DMUMPS_STRUC_C m_id{};
    bool m_initialised = false;
    bool m_analyzed = false;
    Eigen::ComputationInfo m_info = Eigen::InvalidInput;
    std::vector<MUMPS_INT> m_irn, m_jcn;
    std::vector<double> m_values;
    std::string m_message;
};

static_assert(LinearSolver<Mumps>);

} // namespace tangle::solver
