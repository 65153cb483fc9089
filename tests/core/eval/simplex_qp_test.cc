#include "core/eval/simplex_qp.h"

#include <cmath>
#include <cstdio>
#include <random>

#include "absl/status/status.h"
#include "core/base/types.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/status_matchers.h"

namespace crirl::eval {
namespace {

using ::crirl::testutil::StatusIs;

using Method = SimplexQpOptions::Method;

SimplexQpOptions With(Method m) {
  SimplexQpOptions o;
  o.method = m;
  return o;
}

TEST(SimplexQp, ProjectionMatchesHandCases) {
  Vector v(3);
  v << 0.2, 0.3, 0.5;  // already on the simplex
  EXPECT_LT((ProjectOntoSimplex(v) - v).norm(), 1e-15);
  v << 2.0, 0.0, 0.0;
  EXPECT_LT((ProjectOntoSimplex(v) - Vector::Unit(3, 0)).norm(), 1e-15);
  v << 1.0, 1.0, -5.0;  // -> (0.5, 0.5, 0)
  Vector expected(3);
  expected << 0.5, 0.5, 0.0;
  EXPECT_LT((ProjectOntoSimplex(v) - expected).norm(), 1e-15);
}

TEST(SimplexQp, DiagonalAndRankOneHandSolutions) {
  for (Method m : {Method::kEnumerate, Method::kProjectedGradient}) {
    // diag(1, 2): w proportional to (1/1, 1/2) -> (2/3, 1/3), objective 2/3.
    Matrix h = Matrix::Zero(2, 2);
    h.diagonal() << 1.0, 2.0;
    SimplexQpResult r = *MinimiseOnSimplex(h, With(m));
    EXPECT_NEAR(r.w(0), 2.0 / 3.0, 1e-9);
    EXPECT_NEAR(r.objective, 2.0 / 3.0, 1e-12);
    EXPECT_LT(r.kkt_violation, 1e-8);
    // Rank one, g = (1, -3): g^T w = 0 at w = (0.75, 0.25).
    Vector g(2);
    g << 1.0, -3.0;
    r = *MinimiseOnSimplex(g * g.transpose(), With(m));
    EXPECT_NEAR(r.w(0), 0.75, 1e-9);
    EXPECT_NEAR(r.objective, 0.0, 1e-15);
    // Same-sign gradients: the smaller one's vertex.
    g << 1.0, 3.0;
    r = *MinimiseOnSimplex(g * g.transpose(), With(m));
    EXPECT_NEAR(r.w(0), 1.0, 1e-9);
  }
}

TEST(SimplexQp, EnumerationAndProjectedGradientAgreeOnRandomProblems) {
  std::mt19937_64 rng(4);
  std::normal_distribution<double> normal;
  double worst = 0.0;
  for (int trial = 0; trial < 20; ++trial) {
    const int q = 2 + trial % 6, k = 1 + trial % 4;  // often rank deficient
    Matrix g(k, q);
    for (int i = 0; i < k; ++i)
      for (int j = 0; j < q; ++j) g(i, j) = normal(rng);
    const Matrix h = g.transpose() * g;
    const SimplexQpResult e = *MinimiseOnSimplex(h, With(Method::kEnumerate));
    const SimplexQpResult p = *MinimiseOnSimplex(h, With(Method::kProjectedGradient));
    EXPECT_NEAR(e.w.sum(), 1.0, 1e-12);
    EXPECT_GE(e.w.minCoeff(), 0.0);
    EXPECT_LT(e.kkt_violation, 1e-8) << "trial " << trial;
    EXPECT_NEAR(e.objective, p.objective, 1e-9 * std::max(1.0, e.objective)) << "trial " << trial;
    worst = std::max(worst, std::abs(e.objective - p.objective));
    // No vertex or random simplex point beats the optimum.
    for (int j = 0; j < q; ++j) EXPECT_LE(e.objective, h(j, j) + 1e-12);
  }
  std::printf("max |objective(enumerate) - objective(FISTA)| = %.3g\n", worst);
}

TEST(SimplexQp, RejectsBadMatrices) {
  Matrix asym(2, 2);
  asym << 1, 2, 0, 1;
  EXPECT_THAT(MinimiseOnSimplex(asym).status(), StatusIs(absl::StatusCode::kInvalidArgument));
  Matrix neg = -Matrix::Identity(2, 2);
  EXPECT_THAT(MinimiseOnSimplex(neg).status(), StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(MinimiseOnSimplex(Matrix(2, 3)).status(), StatusIs(absl::StatusCode::kInvalidArgument));
  SimplexQpOptions o = With(Method::kEnumerate);
  o.max_enumerate_dim = 3;
  EXPECT_EQ(MinimiseOnSimplex(Matrix::Identity(4, 4), o).status().code(),
            absl::StatusCode::kInvalidArgument);
  // Auto switches to the projected gradient above the limit.
  o.method = Method::kAuto;
  const SimplexQpResult r = *MinimiseOnSimplex(Matrix::Identity(4, 4), o);
  EXPECT_EQ(r.method, Method::kProjectedGradient);
  EXPECT_NEAR(r.objective, 0.25, 1e-12);
}

}  // namespace
}  // namespace crirl::eval
