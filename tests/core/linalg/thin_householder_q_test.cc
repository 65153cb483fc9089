#include "core/linalg/thin_householder_q.h"

#include <Eigen/QR>

#include "gtest/gtest.h"
#include "tests/support/random_matrix.h"

namespace crirl {
namespace {

// The thin Q against the explicit product it replaces, on each of Eigen's
// blocking regimes: one reflector at a time (p < 48), two halves
// (48 <= p < 96), blocks of 48 with a partial first block (p >= 96), and
// a rank below the column count (only the first p reflectors count).
TEST(ThinHouseholderQ, EqualsTheSequenceTimesTheIdentitysFirstColumns) {
  struct Case {
    Eigen::Index rows, cols, rank;
  };
  for (const Case& c : {Case{40, 12, 12}, Case{200, 60, 60}, Case{300, 150, 130},
                        Case{327, 195, 182}, Case{97, 96, 96}}) {
    const Matrix a = testutil::RandomMatrix(c.rows, c.rank, 1) *
                     testutil::RandomMatrix(c.rank, c.cols, 2);
    Eigen::ColPivHouseholderQR<Matrix> qr(a);
    const Matrix expected =
        qr.householderQ().setLength(c.rank) * Matrix::Identity(c.rows, c.rank);
    const Matrix q = ThinHouseholderQ(qr.matrixQR(), qr.hCoeffs(), c.rank);
    ASSERT_EQ(q.rows(), c.rows);
    ASSERT_EQ(q.cols(), c.rank);
    EXPECT_LT((q - expected).cwiseAbs().maxCoeff(), 1e-14) << c.rows << " x " << c.rank;
    EXPECT_LT((q.transpose() * q - Matrix::Identity(c.rank, c.rank)).cwiseAbs().maxCoeff(),
              1e-12);
    // Its columns span a's range: a = Q Q^T a.
    EXPECT_LT((a - q * (q.transpose() * a)).cwiseAbs().maxCoeff(),
              1e-10 * a.cwiseAbs().maxCoeff());
  }
}

TEST(ThinHouseholderQ, NoColumnsGiveAnEmptyMatrixWithTheRows) {
  Eigen::HouseholderQR<Matrix> qr(testutil::RandomMatrix(7, 3, 3));
  const Matrix q = ThinHouseholderQ(qr.matrixQR(), qr.hCoeffs(), 0);
  EXPECT_EQ(q.rows(), 7);
  EXPECT_EQ(q.cols(), 0);
}

}  // namespace
}  // namespace crirl
