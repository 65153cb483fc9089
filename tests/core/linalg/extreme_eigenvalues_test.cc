// LanczosExtremeEigenvalues against Eigen's dense eigensolver: random
// symmetric matrices, semidefinite ones with a kernel (the tr-heu case of a
// Hessian confined to kron(1^perp, span z_s)), clustered and repeated
// extremes, the zero operator, tiny sizes, and a run stopped by the
// iteration cap.
#include "core/linalg/extreme_eigenvalues.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include <Eigen/Eigenvalues>

#include "absl/status/status.h"
#include "gtest/gtest.h"
#include "tests/support/random_matrix.h"

namespace crirl {
namespace {

using testutil::RandomMatrix;
using testutil::RandomVector;

ExtremeEigenvalues RunLanczos(const Matrix& a, const LanczosOptions& options = {}, uint64_t seed = 3) {
  return LanczosExtremeEigenvalues(
      static_cast<int32_t>(a.rows()),
      [&a](ConstVectorRef v, Eigen::Ref<Vector> out) { out.noalias() = a * v; },
      RandomVector(a.rows(), seed), options);
}

void ExpectMatchesDense(const Matrix& a, double tolerance) {
  const Vector lambda = Eigen::SelfAdjointEigenSolver<Matrix>(a, Eigen::EigenvaluesOnly).eigenvalues();
  const double scale = lambda.cwiseAbs().maxCoeff();
  const ExtremeEigenvalues ev = RunLanczos(a);
  EXPECT_TRUE(ev.converged) << "after " << ev.iterations << " products, residual " << ev.residual;
  EXPECT_NEAR(ev.min, lambda(0), tolerance * scale) << "expected " << lambda(0);
  EXPECT_NEAR(ev.max, lambda(lambda.size() - 1), tolerance * scale)
      << "expected " << lambda(lambda.size() - 1);
  EXPECT_LE(ev.residual, 1e-12 * scale);
}

TEST(LanczosExtremeEigenvalues, MatchesDenseOnRandomSymmetricMatrices) {
  for (int64_t n : {1, 2, 3, 10, 60, 150}) {
    SCOPED_TRACE(testing::Message() << "n " << n);
    const Matrix b = RandomMatrix(n, n, 100 + n);
    ExpectMatchesDense(b + b.transpose(), 1e-13);
  }
}

// A k x k matrix confined to a d-dimensional subspace: k - d zero
// eigenvalues. Indefinite, negative semidefinite (lambda_max = 0 comes from
// the kernel) and positive semidefinite.
TEST(LanczosExtremeEigenvalues, MatchesDenseWithAKernel) {
  const int64_t k = 120, d = 90;
  Eigen::HouseholderQR<Matrix> qr(RandomMatrix(k, d, 7));
  const Matrix q = qr.householderQ() * Matrix::Identity(k, d);
  const Matrix c = RandomMatrix(d, d, 8);
  const Matrix indefinite = q * (c + c.transpose()) * q.transpose();
  const Matrix psd = q * (c * c.transpose()) * q.transpose();
  {
    SCOPED_TRACE("indefinite");
    ExpectMatchesDense(indefinite, 1e-13);
  }
  {
    SCOPED_TRACE("negative semidefinite");
    ExpectMatchesDense(-psd, 1e-12);
    EXPECT_NEAR(RunLanczos(-psd).max, 0.0, 1e-12 * psd.norm());
  }
  {
    SCOPED_TRACE("positive semidefinite");
    ExpectMatchesDense(psd, 1e-12);
  }
}

TEST(LanczosExtremeEigenvalues, MatchesDenseWithRepeatedAndClusteredExtremes) {
  const int64_t n = 80;
  Eigen::HouseholderQR<Matrix> qr(RandomMatrix(n, n, 11));
  const Matrix q = qr.householderQ();
  Vector lambda = Vector::LinSpaced(n, -1.0, 1.0);
  lambda(0) = lambda(1) = -1.0;                 // repeated minimum
  lambda(n - 2) = 1.0 - 1e-9, lambda(n - 1) = 1.0;  // clustered maximum
  ExpectMatchesDense(q * lambda.asDiagonal() * q.transpose(), 1e-12);
}

TEST(LanczosExtremeEigenvalues, ZeroOperatorStopsAtOnce) {
  const ExtremeEigenvalues ev = RunLanczos(Matrix::Zero(30, 30));
  EXPECT_TRUE(ev.converged);
  EXPECT_EQ(ev.iterations, 1);
  EXPECT_EQ(ev.min, 0.0);
  EXPECT_EQ(ev.max, 0.0);
}

// An invariant Krylov space (a diagonal matrix with 3 distinct values) ends
// the run with the exact extremes.
TEST(LanczosExtremeEigenvalues, InvariantKrylovSpaceEndsTheRun) {
  Vector diag(50);
  for (int i = 0; i < 50; ++i) diag(i) = (i % 3) - 1.0;
  const ExtremeEigenvalues ev = RunLanczos(Matrix(diag.asDiagonal()));
  EXPECT_TRUE(ev.converged);
  EXPECT_LE(ev.iterations, 4);
  EXPECT_NEAR(ev.min, -1.0, 1e-14);
  EXPECT_NEAR(ev.max, 1.0, 1e-14);
}

TEST(LanczosExtremeEigenvalues, IterationCapReportsNotConverged) {
  const Matrix b = RandomMatrix(100, 100, 5);
  LanczosOptions options;
  options.max_iterations = 4;
  const ExtremeEigenvalues ev = RunLanczos(b + b.transpose(), options);
  EXPECT_FALSE(ev.converged);
  EXPECT_EQ(ev.iterations, 4);
  EXPECT_GT(ev.residual, 1e-12 * std::max(std::abs(ev.min), std::abs(ev.max)));
}

TEST(LanczosOptions, RejectsOutOfRangeValues) {
  LanczosOptions options;
  EXPECT_TRUE(options.Validate().ok());
  options.relative_tolerance = 0.0;
  EXPECT_EQ(options.Validate().code(), absl::StatusCode::kInvalidArgument);
  options = {};
  options.max_iterations = -1;
  EXPECT_EQ(options.Validate().code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace crirl
