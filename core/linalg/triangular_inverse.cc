#include "core/linalg/triangular_inverse.h"

namespace crirl {
namespace {

// Below this size a block is inverted column by column (X(0:j, j) =
// -X(0:j, 0:j) R(0:j, j) / R_jj, triangular matrix-vector products).
constexpr Eigen::Index kLeafSize = 32;

void InvertBlock(Eigen::Ref<Matrix> r) {
  const Eigen::Index n = r.rows();
  if (n <= kLeafSize) {
    for (Eigen::Index j = 0; j < n; ++j) {
      const double inv = 1.0 / r(j, j);
      r(j, j) = inv;
      if (j > 0) {
        Vector col = r.col(j).head(j);
        col = r.topLeftCorner(j, j).triangularView<Eigen::Upper>() * col;
        r.col(j).head(j) = -inv * col;
      }
    }
    return;
  }
  const Eigen::Index n1 = n / 2;
  const Eigen::Index n2 = n - n1;
  InvertBlock(r.topLeftCorner(n1, n1));
  InvertBlock(r.bottomRightCorner(n2, n2));
  // X12 = -X11 R12 X22.
  Matrix x12 = r.topLeftCorner(n1, n1).triangularView<Eigen::Upper>() * r.topRightCorner(n1, n2);
  r.topRightCorner(n1, n2).noalias() =
      x12 * r.bottomRightCorner(n2, n2).triangularView<Eigen::Upper>();
  r.topRightCorner(n1, n2) *= -1.0;
}

}  // namespace

void InvertUpperTriangular(Matrix* r) {
  r->triangularView<Eigen::StrictlyLower>().setZero();
  InvertBlock(*r);
}

}  // namespace crirl
