// Column-pivoted Householder QR, A P = Q R, blocked as LAPACK's dgeqp3 /
// dlaqps (Quintana-Orti, Sun and Bischof, "A BLAS-3 version of the QR
// factorization with column pivoting", SIAM J. Sci. Comput. 19, 1998):
// the pivoting is the same as Eigen's ColPivHouseholderQR (Businger-Golub,
// largest remaining column norm, norms downdated and recomputed when
// cancellation makes the downdate inaccurate), but the trailing matrix is
// updated once per block of columns by one GEMM, A -= V F^T, instead of by
// a rank-1 update per column. Per column only one matrix-vector product
// with the trailing matrix remains (F's column). The bootstrap replicates'
// two QRs (ECO-Q's certified range, core/steps/eco_q.cc, and the ECO-R
// projector's complement, core/steps/eco_r_projector.cc) were a third of a
// Taxi-100 replicate with Eigen's unblocked one (docs/benchmarks.md).
#ifndef CRIRL_CORE_LINALG_PIVOTED_QR_H_
#define CRIRL_CORE_LINALG_PIVOTED_QR_H_

#include <vector>

#include "core/base/types.h"

namespace crirl {

struct PivotedQr {
  // Eigen's / LAPACK's packed layout (ColPivHouseholderQR::matrixQR()): R on
  // and above the diagonal, reflector k's essential part below it in column
  // k (its leading 1 implied). ThinHouseholderQ (core/linalg/
  // thin_householder_q.h) forms Q's first columns from it and `tau`.
  Matrix packed;
  Vector tau;  // min(rows, cols) reflector coefficients: H_k = I - tau_k v_k v_k^T
  // Column j of A P is column permutation[j] of A.
  std::vector<int> permutation;
  // max_k |R_kk| (ColPivHouseholderQR::maxPivot()).
  double max_pivot = 0.0;
  // The pivots with |R_kk| > relative_threshold * max_pivot: the numerical
  // rank as ColPivHouseholderQR::rank() counts it after setThreshold.
  Eigen::Index Rank(double relative_threshold) const;
};

// Factors `a` (taken by value: moved in, factored in place). Columns are
// processed in blocks of `block_size` (>= 1; 1 is the unblocked algorithm);
// a block ends early when a column norm must be recomputed, as in dlaqps.
PivotedQr BlockedPivotedQr(Matrix a, Eigen::Index block_size = 16);

}  // namespace crirl

#endif  // CRIRL_CORE_LINALG_PIVOTED_QR_H_
