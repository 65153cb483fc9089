#include "core/linalg/pivoted_qr.h"

#include <algorithm>
#include <vector>

#include <Eigen/QR>

#include "core/linalg/thin_householder_q.h"
#include "gtest/gtest.h"
#include "tests/support/random_matrix.h"

namespace crirl {
namespace {

struct Case {
  Eigen::Index rows, cols, rank, block;
};

// A P = Q R with Q orthogonal (its first min(m, n) columns, from the packed
// reflectors), R upper triangular, |R_kk| non-increasing (the largest
// remaining column is pivoted in each time) and every trailing column's
// norm below the diagonal entry before it: what Businger-Golub pivoting
// guarantees, whatever the blocking.
void ExpectPivotedFactorization(const Matrix& a, const PivotedQr& qr, Eigen::Index block) {
  const Eigen::Index m = a.rows(), n = a.cols(), k = std::min(m, n);
  ASSERT_EQ(qr.packed.rows(), m);
  ASSERT_EQ(qr.packed.cols(), n);
  ASSERT_EQ(qr.tau.size(), k);
  std::vector<int> sorted = qr.permutation;
  std::sort(sorted.begin(), sorted.end());
  for (Eigen::Index j = 0; j < n; ++j) ASSERT_EQ(sorted[j], j);
  Matrix ap(m, n);
  for (Eigen::Index j = 0; j < n; ++j) ap.col(j) = a.col(qr.permutation[j]);
  const Matrix q = ThinHouseholderQ(qr.packed, qr.tau, k);
  const Matrix r = qr.packed.topRows(k).triangularView<Eigen::Upper>();
  const double scale = a.cwiseAbs().maxCoeff();
  EXPECT_LT((q * r - ap).cwiseAbs().maxCoeff(), 1e-13 * scale * std::sqrt(double(m)))
      << m << " x " << n << " block " << block;
  EXPECT_LT((q.transpose() * q - Matrix::Identity(k, k)).cwiseAbs().maxCoeff(), 1e-13);
  for (Eigen::Index i = 0; i < k; ++i) {
    const double rii = std::abs(r(i, i));
    for (Eigen::Index j = i + 1; j < n; ++j) {
      // ||R(i:k, j)|| <= |R_ii| (up to round-off): column j was a candidate at step i.
      EXPECT_LE(r.col(j).segment(i, std::min(j + 1, k) - i).norm(), rii * (1 + 1e-10) + 1e-14 * scale)
          << "step " << i << " column " << j << " block " << block;
    }
  }
  EXPECT_DOUBLE_EQ(qr.max_pivot, r.diagonal().cwiseAbs().maxCoeff());
}

TEST(BlockedPivotedQr, FactorsWithBusingerGolubPivotsForEveryBlockSize) {
  for (const Case& c : {Case{40, 12, 12, 1}, Case{40, 12, 12, 5}, Case{60, 60, 45, 8},
                        Case{327, 195, 183, 32}, Case{327, 186, 186, 16}, Case{30, 50, 30, 7},
                        Case{9, 3, 3, 64}}) {
    const Matrix a = testutil::RandomMatrix(c.rows, c.rank, 11) *
                     testutil::RandomMatrix(c.rank, c.cols, 12);
    ExpectPivotedFactorization(a, BlockedPivotedQr(a, c.block), c.block);
  }
}

// The same pivots, R and reflectors as Eigen's unblocked ColPivHouseholderQR
// to round-off on well-separated pivots (a graded random matrix: no near
// ties for the largest remaining column), and the same numerical rank.
TEST(BlockedPivotedQr, MatchesEigensColPivHouseholderQr) {
  for (const Case& c : {Case{327, 195, 183, 32}, Case{100, 40, 40, 16}, Case{50, 80, 50, 8}}) {
    Matrix a = testutil::RandomMatrix(c.rows, c.rank, 21) *
               testutil::RandomMatrix(c.rank, c.cols, 22);
    for (Eigen::Index j = 0; j < c.cols; ++j) a.col(j) *= std::pow(0.9, double(j));
    Eigen::ColPivHouseholderQR<Matrix> reference(a);
    reference.setThreshold(1e-10);
    const PivotedQr qr = BlockedPivotedQr(a, c.block);
    // Pivots agree while the remaining columns have norms well above round-off.
    for (Eigen::Index j = 0; j < c.rank; ++j)
      ASSERT_EQ(qr.permutation[j], reference.colsPermutation().indices()(j)) << j;
    const double scale = a.cwiseAbs().maxCoeff();
    // R11 (the columns pivoted in before the rank; the rest are round-off
    // and their order is not determined) and the reflectors below it.
    const Eigen::Index p = c.rank;
    EXPECT_LT((qr.packed.leftCols(p) - reference.matrixQR().leftCols(p)).cwiseAbs().maxCoeff(),
              1e-11 * scale);
    EXPECT_LT((qr.tau.head(c.rank) - reference.hCoeffs().head(c.rank)).cwiseAbs().maxCoeff(), 1e-11);
    EXPECT_EQ(qr.Rank(1e-10), reference.rank());
    EXPECT_EQ(qr.Rank(1e-10), c.rank);
    EXPECT_NEAR(qr.max_pivot, reference.maxPivot(), 1e-12 * reference.maxPivot());
  }
}

// Columns that become dependent partway (norm downdates cancel): their
// norms are recomputed, the rank is still found.
TEST(BlockedPivotedQr, RecomputesCancelledNormsAndFindsTheRank) {
  Matrix a = testutil::RandomMatrix(80, 30, 31);
  // Columns 30..39 are near-copies of the first ten (relative 1e-9 apart).
  a.conservativeResize(80, 40);
  const Matrix noise = testutil::RandomMatrix(80, 10, 32);
  for (Eigen::Index j = 0; j < 10; ++j) a.col(30 + j) = a.col(j) + 1e-9 * noise.col(j);
  const PivotedQr qr = BlockedPivotedQr(a, 16);
  ExpectPivotedFactorization(a, qr, 16);
  EXPECT_EQ(qr.Rank(1e-6), 30);
  EXPECT_EQ(qr.Rank(1e-12), 40);
}

TEST(BlockedPivotedQr, ZeroAndEmptyMatrices) {
  const PivotedQr zero = BlockedPivotedQr(Matrix::Zero(5, 3));
  EXPECT_EQ(zero.Rank(1e-10), 0);
  EXPECT_EQ(zero.max_pivot, 0.0);
  const PivotedQr empty = BlockedPivotedQr(Matrix(4, 0));
  EXPECT_EQ(empty.tau.size(), 0);
  EXPECT_EQ(empty.packed.rows(), 4);
}

}  // namespace
}  // namespace crirl
