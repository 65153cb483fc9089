#include "core/linalg/pivoted_qr.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <utility>

#include <Eigen/Householder>

namespace crirl {

Eigen::Index PivotedQr::Rank(double relative_threshold) const {
  const double threshold = relative_threshold * max_pivot;
  Eigen::Index rank = 0;
  for (Eigen::Index k = 0; k < tau.size(); ++k) rank += std::abs(packed(k, k)) > threshold;
  return rank;
}

// dgeqp3's loop over dlaqps, 0-based. Block b starts at column (and row)
// j0; F (n - j0 rows, one column per reflector of the block) accumulates
// F = A(j0:, j0:)^T V T, so that the reflectors of the block applied so far
// are A(:, j0:) - V F^T: a column is brought up to date only when it is
// pivoted in (one GEMV), the pivot row only once per column (one GEMV),
// and the rest once per block (one GEMM).
PivotedQr BlockedPivotedQr(Matrix a, Eigen::Index block_size) {
  using Index = Eigen::Index;
  const Index m = a.rows();
  const Index n = a.cols();
  const Index kmax = std::min(m, n);
  block_size = std::max<Index>(1, block_size);
  PivotedQr out;
  out.tau = Vector::Zero(kmax);
  out.permutation.resize(static_cast<size_t>(n));
  std::iota(out.permutation.begin(), out.permutation.end(), 0);
  // vn1: the downdated norms of the trailing columns' remaining rows; vn2:
  // each one's value when last computed directly (ColPivHouseholderQR's
  // m_colNormsUpdated / m_colNormsDirect).
  Vector vn1(n), vn2(n);
  for (Index j = 0; j < n; ++j) vn1(j) = a.col(j).norm();
  vn2 = vn1;
  // Eigen's threshold (LAPACK's tol3z is sqrt of half of it).
  const double downdate_threshold = std::sqrt(Eigen::NumTraits<double>::epsilon());
  Matrix f(n, block_size);
  Vector aux(block_size);
  std::vector<Index> recompute;
  Index j0 = 0;
  while (j0 < kmax) {
    const Index jb = std::min(block_size, kmax - j0);
    const Index nn = n - j0;  // columns from j0 on; F's rows are these
    Index k = 0;
    recompute.clear();
    while (k < jb && recompute.empty()) {
      const Index rk = j0 + k;  // this reflector's row and column
      Index pivot = 0;
      vn1.tail(n - rk).maxCoeff(&pivot);
      pivot += rk;
      if (pivot != rk) {
        a.col(pivot).swap(a.col(rk));
        f.row(pivot - j0).head(k).swap(f.row(k).head(k));
        std::swap(out.permutation[static_cast<size_t>(pivot)],
                  out.permutation[static_cast<size_t>(rk)]);
        vn1(pivot) = vn1(rk);
        vn2(pivot) = vn2(rk);
      }
      const Index rows = m - rk;
      // The block's earlier reflectors on the pivot column.
      if (k > 0) {
        a.col(rk).tail(rows).noalias() -=
            a.block(rk, j0, rows, k) * f.row(k).head(k).transpose();
      }
      double tau = 0.0, beta = 0.0;
      a.col(rk).tail(rows).makeHouseholderInPlace(tau, beta);
      out.tau(rk) = tau;
      a(rk, rk) = 1.0;  // v's leading 1, for the products below
      // F(k+1:, k) = tau A(rk:, rk+1:)^T v, then the correction for the
      // block's earlier reflectors: F(:, k) -= tau F(:, :k) V(rk:, :k)^T v.
      f.col(k).head(k + 1).setZero();
      if (k + 1 < nn) {
        f.col(k).segment(k + 1, nn - k - 1).noalias() =
            tau * (a.block(rk, rk + 1, rows, nn - k - 1).transpose() * a.col(rk).tail(rows));
      }
      if (k > 0) {
        aux.head(k).noalias() = -tau * (a.block(rk, j0, rows, k).transpose() * a.col(rk).tail(rows));
        f.col(k).head(nn).noalias() += f.topLeftCorner(nn, k) * aux.head(k);
      }
      // Row rk of the trailing columns, with all k + 1 reflectors so far:
      // the next norm downdates read it.
      if (k + 1 < nn) {
        a.row(rk).segment(rk + 1, nn - k - 1).noalias() -=
            a.row(rk).segment(j0, k + 1) * f.block(k + 1, 0, nn - k - 1, k + 1).transpose();
      }
      if (rk + 1 < kmax) {
        for (Index j = rk + 1; j < n; ++j) {
          if (vn1(j) == 0.0) continue;
          double t = std::abs(a(rk, j)) / vn1(j);
          t = std::max(0.0, (1.0 + t) * (1.0 - t));
          const double ratio = vn1(j) / vn2(j);
          if (t * ratio * ratio <= downdate_threshold) {
            recompute.push_back(j);  // after the block's update (dlaqps ends the block)
          } else {
            vn1(j) *= std::sqrt(t);
          }
        }
      }
      a(rk, rk) = beta;
      out.max_pivot = std::max(out.max_pivot, std::abs(beta));
      ++k;
    }
    const Index rk = j0 + k;
    if (rk < m && k < nn) {
      a.block(rk, rk, m - rk, nn - k).noalias() -=
          a.block(rk, j0, m - rk, k) * f.block(k, 0, nn - k, k).transpose();
    }
    for (Index j : recompute) {
      vn1(j) = rk < m ? a.col(j).tail(m - rk).norm() : 0.0;
      vn2(j) = vn1(j);
    }
    j0 = rk;
  }
  out.packed = std::move(a);
  return out;
}

}  // namespace crirl
