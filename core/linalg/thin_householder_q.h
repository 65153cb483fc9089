// The first p columns of a Householder QR's Q, Q [I_p; 0], without applying
// the reflectors to the identity's zero blocks: the thin Q's cost for the
// bootstrap replicates' ECO-Q range (core/steps/eco_q.cc) and the ECO-R
// projector's complement (core/steps/eco_r_projector.cc).
#ifndef CRIRL_CORE_LINALG_THIN_HOUSEHOLDER_Q_H_
#define CRIRL_CORE_LINALG_THIN_HOUSEHOLDER_Q_H_

#include <algorithm>

#include <Eigen/Householder>

#include "core/base/types.h"

namespace crirl {

// `packed` holds the reflectors below its diagonal (Eigen's and LAPACK's
// layout: matrixQR() of HouseholderQR / ColPivHouseholderQR), `coeffs` their
// tau; Q = H_0 ... H_{p-1} on the first p. Returns the n x p matrix
// householderSequence(packed, coeffs).setLength(p) * Matrix::Identity(n, p)
// with the same reflector blocks Eigen uses for that product (blocks of 48
// from the last, halves below 96, one by one below 48), but each block
// applied only to the (n - k) x (p - k) corner it can change: rows < k are
// untouched by H_k..., and columns < k of rows >= k are still the
// identity's zeros when those reflectors run (they are applied last to
// first). The skipped products are of exact zeros, so the result is that
// product's up to the kernels' blocking, which on the sizes checked
// (docs/benchmarks.md "Bootstrap intervals") gave it bit for bit; about
// half the flops.
template <typename Packed, typename Coeffs>
Matrix ThinHouseholderQ(const Packed& packed, const Coeffs& coeffs, Eigen::Index p) {
  constexpr Eigen::Index kEigenBlock = 48;  // HouseholderSequence::BlockSize
  const Eigen::Index n = packed.rows();
  Matrix q = Matrix::Identity(n, p);
  if (p >= kEigenBlock && p > 1) {
    const Eigen::Index block = p < 2 * kEigenBlock ? (p + 1) / 2 : kEigenBlock;
    for (Eigen::Index i = 0; i < p; i += block) {
      const Eigen::Index end = p - i;
      const Eigen::Index k = std::max<Eigen::Index>(0, end - block);
      auto corner = q.block(k, k, n - k, p - k);
      Eigen::internal::apply_block_householder_on_the_left(
          corner, packed.block(k, k, n - k, end - k), coeffs.segment(k, end - k), true);
    }
  } else {
    Vector workspace(p);
    for (Eigen::Index k = p - 1; k >= 0; --k) {
      q.block(k, k, n - k, p - k)
          .applyHouseholderOnTheLeft(packed.col(k).tail(n - k - 1), coeffs(k), workspace.data());
    }
  }
  return q;
}

}  // namespace crirl

#endif  // CRIRL_CORE_LINALG_THIN_HOUSEHOLDER_Q_H_
