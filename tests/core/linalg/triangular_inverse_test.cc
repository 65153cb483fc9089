#include "core/linalg/triangular_inverse.h"

#include <Eigen/QR>

#include "gtest/gtest.h"
#include "tests/support/random_matrix.h"

namespace crirl {
namespace {

// R X = I and X upper triangular, against the triangular solve it replaces,
// on sizes below, at and above the column-by-column leaf (32) and on a
// pivoted QR's R11 size of Taxi-100 (183).
TEST(InvertUpperTriangular, GivesTheTriangularSolveAgainstTheIdentity) {
  for (Eigen::Index n : {1, 5, 32, 33, 100, 183}) {
    // R of a pivoted QR of a random (well-conditioned) matrix, with junk
    // below the diagonal.
    const Matrix a = testutil::RandomMatrix(n + 10, n, 40 + n);
    Eigen::ColPivHouseholderQR<Matrix> qr(a);
    Matrix r = qr.matrixQR().topRows(n);
    const Matrix upper = r.triangularView<Eigen::Upper>();
    const Matrix expected =
        upper.triangularView<Eigen::Upper>().solve(Matrix::Identity(n, n));
    Matrix x = r;  // the strictly lower part is ignored
    InvertUpperTriangular(&x);
    EXPECT_EQ(x.triangularView<Eigen::StrictlyLower>().toDenseMatrix().cwiseAbs().maxCoeff(), 0.0);
    const double scale = expected.cwiseAbs().maxCoeff();
    EXPECT_LT((x - expected).cwiseAbs().maxCoeff(), 1e-12 * scale) << n;
    EXPECT_LT((upper * x - Matrix::Identity(n, n)).cwiseAbs().maxCoeff(), 1e-11) << n;
    EXPECT_NEAR(x.norm(), expected.norm(), 1e-12 * expected.norm()) << n;
  }
}

TEST(InvertUpperTriangular, EmptyMatrixStaysEmpty) {
  Matrix x(0, 0);
  InvertUpperTriangular(&x);
  EXPECT_EQ(x.size(), 0);
}

}  // namespace
}  // namespace crirl
