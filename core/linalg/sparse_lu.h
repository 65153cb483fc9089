// The three sparse LU back ends of the ECO-R projector (SparseLuBackend in
// core/steps/eco_r_projector.h) behind one small interface: Factorize(m,
// what, &lu), then lu.solve(b). KLU and UMFPACK through their C APIs,
// Eigen's SparseLU as the reference. Internal to crirl_core: this header
// includes SuiteSparse's C headers (private include directories).
#ifndef CRIRL_CORE_LINALG_SPARSE_LU_H_
#define CRIRL_CORE_LINALG_SPARSE_LU_H_

#include <utility>

#include <Eigen/SparseLU>
#include <klu.h>
#include <umfpack.h>

#include "absl/status/status.h"
#include "core/base/types.h"

namespace crirl {

using EigenLu = Eigen::SparseLU<SparseMatrix, Eigen::COLAMDOrdering<int>>;

// UMFPACK through its C API, the calls Eigen's UmfPackLU makes (defaults,
// symbolic, numeric, solve with the default iterative refinement), so that
// every backend has the same small interface here. `m` must outlive it: the
// refinement reads A.
class UmfpackLu {
 public:
  UmfpackLu() {
    umfpack_di_defaults(control_);
    // A = I - T has a diagonal 1 - T_jj that can be tiny next to its
    // off-diagonal entries (a sample that dominates its own neighbour
    // average); UMFPACK's symmetric strategy would prefer those diagonal
    // pivots (residuals ~1e-8 measured on 2D LQG); the unsymmetric strategy
    // pivots by column and keeps residuals at round-off.
    control_[UMFPACK_STRATEGY] = UMFPACK_STRATEGY_UNSYMMETRIC;
  }
  ~UmfpackLu() {
    if (numeric_ != nullptr) umfpack_di_free_numeric(&numeric_);
  }
  UmfpackLu(const UmfpackLu&) = delete;
  UmfpackLu& operator=(const UmfpackLu&) = delete;

  // status: UMFPACK's return code (UMFPACK_OK = 0 on success; a singular
  // matrix is a warning, 1, and counts as failure as it did through Eigen).
  int Factorize(const SparseMatrix& m) {
    matrix_ = &m;
    const int n = static_cast<int>(m.rows());
    void* symbolic = nullptr;
    int status = umfpack_di_symbolic(n, n, m.outerIndexPtr(), m.innerIndexPtr(), m.valuePtr(),
                                     &symbolic, control_, info_);
    if (status == UMFPACK_OK) {
      status = umfpack_di_numeric(m.outerIndexPtr(), m.innerIndexPtr(), m.valuePtr(), symbolic,
                                  &numeric_, control_, info_);
    }
    if (symbolic != nullptr) umfpack_di_free_symbolic(&symbolic);
    return status;
  }
  Matrix solve(const Matrix& b) const {
    Matrix x(b.rows(), b.cols());
    for (Eigen::Index j = 0; j < b.cols(); ++j) {
      umfpack_di_solve(UMFPACK_A, matrix_->outerIndexPtr(), matrix_->innerIndexPtr(),
                       matrix_->valuePtr(), x.col(j).data(), b.col(j).data(), numeric_, control_,
                       info_);
    }
    return x;
  }

 private:
  const SparseMatrix* matrix_ = nullptr;
  void* numeric_ = nullptr;
  double control_[UMFPACK_CONTROL];
  mutable double info_[UMFPACK_INFO];
};

// KLU (SuiteSparse): a block triangular form, AMD per block and a
// left-looking LU. The transient blocks of the kNN operators have almost no
// fill (nnz(L + U) ~ nnz(A)), which is KLU's case: measured at 1e6 1D LQG
// samples it factorises in about half UMFPACK's time and solves in a third.
// tol = 1: plain partial pivoting, no preference for the diagonal (the
// reason UMFPACK runs its unsymmetric strategy, see UmfpackLu).
class KluLu {
 public:
  KluLu() {
    klu_defaults(&common_);
    common_.tol = 1.0;
  }
  ~KluLu() {
    if (numeric_ != nullptr) klu_free_numeric(&numeric_, &common_);
    if (symbolic_ != nullptr) klu_free_symbolic(&symbolic_, &common_);
  }
  KluLu(const KluLu&) = delete;
  KluLu& operator=(const KluLu&) = delete;

  // Factorise in the matrix's own order: no BTF, no AMD (see
  // CreateFromTransition's banded_order).
  void UseGivenOrder() { given_order_ = true; }

  // 0 on success, else KLU's status (KLU_SINGULAR = 1, negative = error).
  int Factorize(const SparseMatrix& m) {
    const int n = static_cast<int>(m.rows());
    // KLU takes non-const pointers and does not write through them.
    int* ap = const_cast<int*>(m.outerIndexPtr());
    int* ai = const_cast<int*>(m.innerIndexPtr());
    if (given_order_) {
      common_.btf = 0;
      symbolic_ = klu_analyze_given(n, ap, ai, nullptr, nullptr, &common_);
    } else {
      symbolic_ = klu_analyze(n, ap, ai, &common_);
    }
    if (symbolic_ == nullptr) return common_.status != KLU_OK ? common_.status : -1;
    numeric_ = klu_factor(ap, ai, const_cast<double*>(m.valuePtr()), symbolic_, &common_);
    if (numeric_ == nullptr) return common_.status != KLU_OK ? common_.status : -1;
    return common_.status == KLU_OK ? 0 : common_.status;
  }
  Matrix solve(const Matrix& b) const { return solve(Matrix(b)); }
  // In b's storage (KLU solves in place): no second |rows| x |cols| matrix.
  Matrix solve(Matrix&& b) const {
    Matrix x = std::move(b);
    klu_solve(symbolic_, numeric_, static_cast<int>(x.rows()), static_cast<int>(x.cols()),
              x.data(), &common_);
    return x;
  }

 private:
  bool given_order_ = false;
  klu_symbolic* symbolic_ = nullptr;
  klu_numeric* numeric_ = nullptr;
  mutable klu_common common_;  // klu_solve reports through it
};

// m = A factorised into *lu; InternalError naming `what` when the LU fails
// (singular or invalid matrix). `m` must outlive `lu` (UMFPACK keeps a
// reference for its solves).
absl::Status Factorize(const SparseMatrix& m, const char* what, KluLu* lu);
absl::Status Factorize(const SparseMatrix& m, const char* what, EigenLu* lu);
absl::Status Factorize(const SparseMatrix& m, const char* what, UmfpackLu* lu);

// Only KLU is told to keep a given order; UMFPACK and Eigen order as always.
inline bool UseGivenOrder(KluLu* lu) {
  lu->UseGivenOrder();
  return true;
}
template <class Lu>
bool UseGivenOrder(Lu*) {
  return false;
}

}  // namespace crirl

#endif  // CRIRL_CORE_LINALG_SPARSE_LU_H_
