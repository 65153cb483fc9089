#include "core/continuous/gaussian_policy.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/random_matrix.h"
#include "tests/support/status_matchers.h"

namespace crirl {
namespace {

using ::crirl::testutil::ExpectInvalid;
using ::crirl::testutil::RandomMatrix;
using ::crirl::testutil::RandomVector;

constexpr double kStep = 1e-5;  // central-difference step
// log pi is quadratic in theta, so central differences are exact up to
// round-off (~eps |log pi| / kStep).
constexpr double kFdTolerance = 1e-7;

// A well-conditioned correlated SPD matrix: B B^T / n + 0.5 I.
Matrix RandomSpd(int64_t n, uint64_t seed) {
  const Matrix b = RandomMatrix(n, n, seed);
  return b * b.transpose() / static_cast<double>(n) + 0.5 * Matrix::Identity(n, n);
}

double RelativeError(const Matrix& expected, const Matrix& actual) {
  return (expected - actual).norm() / std::max(1.0, expected.norm());
}

// Generic central differences: `f(theta)` scalar or vector valued.
template <typename F>
Matrix FiniteDifference(const F& f, const Vector& theta) {
  const Matrix f0 = f(theta);
  Matrix out(f0.size(), theta.size());
  for (Eigen::Index i = 0; i < theta.size(); ++i) {
    Vector plus = theta, minus = theta;
    plus(i) += kStep;
    minus(i) -= kStep;
    const Matrix fp = f(plus), fm = f(minus);
    out.col(i) = Eigen::Map<const Vector>(fp.data(), fp.size()) -
                 Eigen::Map<const Vector>(fm.data(), fm.size());
    out.col(i) /= 2 * kStep;
  }
  return out;
}

GaussianLinearPolicy MakeLinear(int32_t state_dim, int32_t action_dim, GainStructure structure,
                                uint64_t seed = 5) {
  auto policy = GaussianLinearPolicy::Create(RandomSpd(action_dim, seed), state_dim, structure);
  EXPECT_TRUE(policy.ok()) << policy.status();
  return *std::move(policy);
}

GaussianRbfPolicy MakeRbf(bool bias, double variance = 0.3) {
  auto centres =
      GaussianRbfPolicy::GridCentres(Vector::Constant(2, -1.0), Vector::Constant(2, 1.0), {3, 3});
  EXPECT_TRUE(centres.ok()) << centres.status();
  auto policy = GaussianRbfPolicy::Create(*centres, Vector::Constant(1, 0.8), variance, bias);
  EXPECT_TRUE(policy.ok()) << policy.status();
  return *std::move(policy);
}

// ---------------------------------------------------------------------------
// GaussianLinearPolicy: layout and values

TEST(GaussianLinearPolicyTest, ThetaIsColumnMajorVecOfK) {
  const GaussianLinearPolicy policy = MakeLinear(3, 2, GainStructure::kFull);
  EXPECT_EQ(policy.num_params(), 6);
  Vector theta(6);
  theta << 1, 2, 3, 4, 5, 6;
  Matrix k(2, 3);
  k << 1, 3, 5, 2, 4, 6;
  EXPECT_EQ(policy.Gain(theta), k);
  EXPECT_EQ(policy.ThetaFromGain(k), theta);
  Vector s(3);
  s << 1, -1, 2;
  EXPECT_TRUE(policy.Mean(theta, s).isApprox(k * s, 1e-15));
}

TEST(GaussianLinearPolicyTest, DiagonalGainHasMinDimsParameters) {
  const GaussianLinearPolicy wide = MakeLinear(3, 2, GainStructure::kDiagonal);
  const GaussianLinearPolicy tall = MakeLinear(2, 3, GainStructure::kDiagonal);
  EXPECT_EQ(wide.num_params(), 2);
  EXPECT_EQ(tall.num_params(), 2);
  Vector theta(2);
  theta << -0.5, 0.25;
  Matrix k = Matrix::Zero(3, 2);
  k(0, 0) = -0.5;
  k(1, 1) = 0.25;
  EXPECT_EQ(tall.Gain(theta), k);
  EXPECT_EQ(tall.ThetaFromGain(k), theta);
  Vector s(2);
  s << 2, 4;
  Vector mean(3);
  mean << -1, 1, 0;
  EXPECT_EQ(tall.Mean(theta, s), mean);
}

TEST(GaussianLinearPolicyTest, OneDimensionalMatchesClosedForm) {
  // B.4.1: log pi = -1/2 log(2 pi sigma^2) - (a - k s)^2 / (2 sigma^2),
  // score s (a - k s) / sigma^2, Hessian -s^2 / sigma^2.
  auto policy = GaussianLinearPolicy::Create(Matrix::Constant(1, 1, 0.25), 1);
  ASSERT_TRUE(policy.ok()) << policy.status();
  const Vector theta = Vector::Constant(1, -0.6);
  const Vector s = Vector::Constant(1, 2.0);
  const Vector a = Vector::Constant(1, 0.3);
  const double r = 0.3 + 1.2;
  EXPECT_NEAR(policy->LogDensity(theta, s, a),
              -0.5 * std::log(2 * std::numbers::pi * 0.25) - r * r / 0.5, 1e-14);
  EXPECT_NEAR(policy->Score(theta, s, a)(0), 2.0 * r / 0.25, 1e-13);
  EXPECT_NEAR(policy->LogHessian(theta, s, a)(0, 0), -4.0 / 0.25, 1e-13);
}

TEST(GaussianLinearPolicyTest, LogDensityMatchesMultivariateNormal) {
  const GaussianLinearPolicy policy = MakeLinear(3, 2, GainStructure::kFull);
  const Vector theta = RandomVector(6, 1);
  const Vector s = RandomVector(3, 2), a = RandomVector(2, 3);
  const Matrix& sigma = policy.covariance();
  const Vector r = a - policy.Gain(theta) * s;
  const double expected = -0.5 * r.dot(sigma.inverse() * r) -
                          0.5 * std::log(std::pow(2 * std::numbers::pi, 2) * sigma.determinant());
  EXPECT_NEAR(policy.LogDensity(theta, s, a), expected, 1e-13);
}

// ---------------------------------------------------------------------------
// Finite differences (full and diagonal gains, several samples)

struct LinearCase {
  int32_t state_dim;
  int32_t action_dim;
  GainStructure structure;
};

// A point (theta, s, a) at which derivatives are compared.
struct Point {
  Vector theta;
  Vector s;
  Vector a;
};

class LinearDerivativesTest : public ::testing::TestWithParam<LinearCase> {
 protected:
  // theta, s and a drawn with seeds `seed`, seed + 100 and seed + 200.
  Point RandomPoint(uint64_t seed) const {
    return {RandomVector(policy.num_params(), seed), RandomVector(c.state_dim, seed + 100),
            RandomVector(c.action_dim, seed + 200)};
  }

  const LinearCase c = GetParam();
  const GaussianLinearPolicy policy = MakeLinear(c.state_dim, c.action_dim, c.structure);
};

TEST_P(LinearDerivativesTest, ScoreMatchesFiniteDifferencesOfLogDensity) {
  for (uint64_t sample = 0; sample < 5; ++sample) {
    const auto [theta, s, a] = RandomPoint(100 + sample);
    const Matrix fd = FiniteDifference(
        [&](const Vector& t) { return Matrix::Constant(1, 1, policy.LogDensity(t, s, a)); }, theta);
    const Vector score = policy.Score(theta, s, a);
    ASSERT_EQ(score.size(), policy.num_params());
    EXPECT_LT(RelativeError(fd.transpose(), score), kFdTolerance) << "sample " << sample;
  }
}

TEST_P(LinearDerivativesTest, LogHessianMatchesFiniteDifferencesOfScore) {
  for (uint64_t sample = 0; sample < 5; ++sample) {
    const auto [theta, s, a] = RandomPoint(400 + sample);
    const Matrix fd =
        FiniteDifference([&](const Vector& t) { return Matrix(policy.Score(t, s, a)); }, theta);
    const Matrix h = policy.LogHessian(theta, s, a);
    EXPECT_LT(RelativeError(fd, h), kFdTolerance) << "sample " << sample;
    EXPECT_LT((h - h.transpose()).norm(), 1e-12);
  }
}

TEST_P(LinearDerivativesTest, BatchMethodsMatchPerSample) {
  const Vector theta = RandomVector(policy.num_params(), 7);
  const Matrix states = RandomMatrix(6, c.state_dim, 8);
  const Matrix actions = RandomMatrix(6, c.action_dim, 9);
  const Vector log_densities = policy.LogDensities(theta, states, actions);
  const Matrix scores = policy.ScoreMatrix(theta, states, actions);
  ASSERT_EQ(scores.rows(), 6);
  ASSERT_EQ(scores.cols(), policy.num_params());
  Matrix hessian_sum = Matrix::Zero(policy.num_params(), policy.num_params());
  for (int j = 0; j < 6; ++j) {
    const Vector s = states.row(j).transpose(), a = actions.row(j).transpose();
    EXPECT_NEAR(log_densities(j), policy.LogDensity(theta, s, a), 1e-12);
    EXPECT_LT((scores.row(j).transpose() - policy.Score(theta, s, a)).norm(), 1e-12);
    hessian_sum += policy.LogHessian(theta, s, a);
  }
  EXPECT_LT((policy.LogHessianSum(states) - hessian_sum).norm(), 1e-12);
}

INSTANTIATE_TEST_SUITE_P(Shapes, LinearDerivativesTest,
                         ::testing::Values(LinearCase{3, 2, GainStructure::kFull},
                                           LinearCase{2, 3, GainStructure::kFull},
                                           LinearCase{3, 2, GainStructure::kDiagonal},
                                           LinearCase{2, 3, GainStructure::kDiagonal},
                                           LinearCase{2, 2, GainStructure::kDiagonal}),
                         [](const ::testing::TestParamInfo<LinearCase>& info) {
                           return std::string(info.param.structure == GainStructure::kFull
                                                  ? "Full"
                                                  : "Diagonal") +
                                  "S" + std::to_string(info.param.state_dim) + "A" +
                                  std::to_string(info.param.action_dim);
                         });

TEST(GaussianLinearPolicyTest, SampleHasTheRequestedMeanAndCovariance) {
  const GaussianLinearPolicy policy = MakeLinear(3, 2, GainStructure::kFull);
  const Vector theta = RandomVector(6, 1);
  const Vector s = RandomVector(3, 2);
  std::mt19937_64 rng(3);
  constexpr int kN = 40000;
  Matrix draws(kN, 2);
  for (int i = 0; i < kN; ++i) draws.row(i) = policy.Sample(theta, s, &rng).transpose();
  const Vector mean = draws.colwise().mean().transpose();
  const Matrix centred = draws.rowwise() - mean.transpose();
  const Matrix cov = centred.transpose() * centred / (kN - 1.0);
  // Standard errors ~ sqrt(Sigma_ii / kN) < 0.01.
  EXPECT_LT((mean - policy.Mean(theta, s)).cwiseAbs().maxCoeff(), 0.05);
  EXPECT_LT((cov - policy.covariance()).cwiseAbs().maxCoeff(), 0.06);
}

// ---------------------------------------------------------------------------
// GaussianRbfPolicy

TEST(GaussianRbfPolicyTest, GridCentresAreLexicographicWithLastDimensionFastest) {
  Vector lower(2), upper(2);
  lower << -4, -3;
  upper << 4, 3;
  auto centres = GaussianRbfPolicy::GridCentres(lower, upper, {3, 2});
  ASSERT_TRUE(centres.ok()) << centres.status();
  Matrix expected(6, 2);
  expected << -4, -3, -4, 3, 0, -3, 0, 3, 4, -3, 4, 3;
  EXPECT_EQ(*centres, expected);
  auto single = GaussianRbfPolicy::GridCentres(lower, upper, {1, 1});
  ASSERT_TRUE(single.ok());
  EXPECT_EQ(single->row(0), Eigen::RowVector2d(0, 0));
  auto thesis = GaussianRbfPolicy::GridCentres(lower, upper, {40, 40});
  ASSERT_TRUE(thesis.ok());
  EXPECT_EQ(thesis->rows(), 1600);
}

TEST(GaussianRbfPolicyTest, FeaturesMatchDefinition) {
  Matrix centres(2, 2);
  centres << 0, 0, 1, 2;
  Vector deltas(2);
  deltas << 0.5, 0.01;
  auto policy = GaussianRbfPolicy::Create(centres, deltas, 0.01, /*bias_feature=*/true);
  ASSERT_TRUE(policy.ok()) << policy.status();
  EXPECT_EQ(policy->num_params(), 3);
  Vector s(2);
  s << 1, 1;
  const Vector phi = policy->Features(s);
  EXPECT_NEAR(phi(0), std::exp(-0.5 * 2.0), 1e-15);
  EXPECT_NEAR(phi(1), std::exp(-0.01 * 1.0), 1e-15);
  EXPECT_EQ(phi(2), 1.0);
  const Matrix states = RandomMatrix(5, 2, 4);
  const Matrix table = policy->FeatureMatrix(states);
  for (int j = 0; j < 5; ++j)
    EXPECT_LT((table.row(j).transpose() - policy->Features(states.row(j).transpose())).norm(),
              1e-14);
  Vector theta(3);
  theta << 1.0, -2.0, 0.5;
  EXPECT_NEAR(policy->Mean(theta, s), phi.dot(theta), 1e-15);
  const double r = 0.2 - phi.dot(theta);
  EXPECT_NEAR(policy->LogDensity(theta, s, 0.2),
              -0.5 * std::log(2 * std::numbers::pi * 0.01) - r * r / 0.02, 1e-10);
}

class RbfDerivativesTest : public ::testing::TestWithParam<bool> {
 protected:
  // theta, s and the action drawn with seeds `seed`, seed + 10 and seed + 20.
  Point RandomPoint(uint64_t seed) const {
    return {RandomVector(policy.num_params(), seed), RandomVector(2, seed + 10),
            RandomVector(1, seed + 20)};
  }

  const GaussianRbfPolicy policy = MakeRbf(GetParam());
};

TEST_P(RbfDerivativesTest, ScoreMatchesFiniteDifferencesOfLogDensity) {
  for (uint64_t sample = 0; sample < 5; ++sample) {
    const auto [theta, s, action] = RandomPoint(10 + sample);
    const double a = action(0);
    const Matrix fd = FiniteDifference(
        [&](const Vector& t) { return Matrix::Constant(1, 1, policy.LogDensity(t, s, a)); }, theta);
    EXPECT_LT(RelativeError(fd.transpose(), policy.Score(theta, s, a)), kFdTolerance);
  }
}

TEST_P(RbfDerivativesTest, LogHessianMatchesFiniteDifferencesOfScore) {
  for (uint64_t sample = 0; sample < 5; ++sample) {
    const auto [theta, s, action] = RandomPoint(40 + sample);
    const double a = action(0);
    const Matrix fd =
        FiniteDifference([&](const Vector& t) { return Matrix(policy.Score(t, s, a)); }, theta);
    const Matrix h = policy.LogHessian(theta, s, a);
    EXPECT_LT(RelativeError(fd, h), kFdTolerance);
    // -phi phi^T / sigma^2, not B.6's (a - y) phi phi^T / sigma^2.
    const Vector phi = policy.Features(s);
    EXPECT_LT((h + phi * phi.transpose() / policy.variance()).norm(), 1e-12);
  }
}

TEST_P(RbfDerivativesTest, BatchMethodsMatchPerSample) {
  const Vector theta = RandomVector(policy.num_params(), 1);
  const Matrix states = RandomMatrix(7, 2, 2);
  const Vector actions = RandomVector(7, 3);
  const Vector log_densities = policy.LogDensities(theta, states, actions);
  const Matrix scores = policy.ScoreMatrix(theta, states, actions);
  Matrix hessian_sum = Matrix::Zero(policy.num_params(), policy.num_params());
  for (int j = 0; j < 7; ++j) {
    const Vector s = states.row(j).transpose();
    EXPECT_NEAR(log_densities(j), policy.LogDensity(theta, s, actions(j)), 1e-12);
    EXPECT_LT((scores.row(j).transpose() - policy.Score(theta, s, actions(j))).norm(), 1e-12);
    hessian_sum += policy.LogHessian(theta, s, actions(j));
  }
  EXPECT_LT(RelativeError(hessian_sum, policy.LogHessianSum(states)), 1e-13);
}

INSTANTIATE_TEST_SUITE_P(Bias, RbfDerivativesTest, ::testing::Bool(),
                         [](const ::testing::TestParamInfo<bool>& info) {
                           return info.param ? std::string("WithBias") : std::string("NoBias");
                         });

// ---------------------------------------------------------------------------
// Behavioural cloning

struct LinearData {
  Matrix states;
  Matrix actions;
};

LinearData SampleLinear(const GaussianLinearPolicy& policy, const Vector& theta, int n,
                        uint64_t seed) {
  LinearData d{RandomMatrix(n, policy.state_dim(), seed), Matrix(n, policy.action_dim())};
  std::mt19937_64 rng(seed + 1);
  for (int j = 0; j < n; ++j)
    d.actions.row(j) = policy.Sample(theta, d.states.row(j).transpose(), &rng).transpose();
  return d;
}

TEST(GaussianBcTest, FullGainRecoversKnownK) {
  auto policy = GaussianLinearPolicy::Create(0.01 * RandomSpd(2, 3), 3);
  ASSERT_TRUE(policy.ok()) << policy.status();
  Matrix k(2, 3);
  k << -0.6, 0.2, 0.1, 0.3, -0.7, 0.5;
  const LinearData d = SampleLinear(*policy, policy->ThetaFromGain(k), 5000, 11);
  auto theta = FitGaussianLinearPolicy(*policy, d.states, d.actions);
  ASSERT_TRUE(theta.ok()) << theta.status();
  // Standard error ~ sigma / sqrt(n) ~ 0.12 / 70 < 2e-3.
  EXPECT_LT((policy->Gain(*theta) - k).cwiseAbs().maxCoeff(), 0.01) << policy->Gain(*theta);
  // The ML estimate zeroes the summed score.
  const Vector total_score = policy->ScoreMatrix(*theta, d.states, d.actions).colwise().sum();
  EXPECT_LT(total_score.norm(), 1e-8 * policy->ScoreMatrix(*theta, d.states, d.actions).norm());
}

TEST(GaussianBcTest, DiagonalGainRecoversKnownDiagonal) {
  // Thesis 5.3.5: Sigma = 0.01 I, K = diag(k).
  auto policy =
      GaussianLinearPolicy::Create(0.01 * Matrix::Identity(2, 2), 2, GainStructure::kDiagonal);
  ASSERT_TRUE(policy.ok()) << policy.status();
  const Vector k = Eigen::Vector2d(-0.618, -0.69);
  const LinearData d = SampleLinear(*policy, k, 2000, 21);
  auto theta = FitGaussianLinearPolicy(*policy, d.states, d.actions);
  ASSERT_TRUE(theta.ok()) << theta.status();
  EXPECT_LT((*theta - k).cwiseAbs().maxCoeff(), 0.01) << theta->transpose();
  // Per component: k_i = sum s_i a_i / sum s_i^2.
  for (int i = 0; i < 2; ++i) {
    EXPECT_NEAR((*theta)(i), d.states.col(i).dot(d.actions.col(i)) / d.states.col(i).squaredNorm(),
                1e-12);
  }
}

TEST(GaussianBcTest, DiagonalGainWithCorrelatedSigmaIsTheExactMl) {
  auto policy = GaussianLinearPolicy::Create(RandomSpd(3, 8), 2, GainStructure::kDiagonal);
  ASSERT_TRUE(policy.ok()) << policy.status();
  const Matrix states = RandomMatrix(300, 2, 31);
  const Matrix actions = RandomMatrix(300, 3, 32);  // not from the model class
  auto theta = FitGaussianLinearPolicy(*policy, states, actions);
  ASSERT_TRUE(theta.ok()) << theta.status();
  const Vector total_score = policy->ScoreMatrix(*theta, states, actions).colwise().sum();
  EXPECT_LT(total_score.norm(), 1e-10);
  // And it is a maximum: the summed Hessian is negative definite.
  Eigen::SelfAdjointEigenSolver<Matrix> eig(policy->LogHessianSum(states));
  EXPECT_LT(eig.eigenvalues().maxCoeff(), 0.0);
}

TEST(GaussianBcTest, RidgeShrinksAndMatchesClosedForm) {
  auto policy = GaussianLinearPolicy::Create(RandomSpd(2, 4), 3);
  ASSERT_TRUE(policy.ok()) << policy.status();
  const Matrix states = RandomMatrix(50, 3, 41);
  const Matrix actions = RandomMatrix(50, 2, 42);
  double previous = std::numeric_limits<double>::infinity();
  for (double ridge : {0.0, 1.0, 10.0, 100.0, 1e6}) {
    auto theta = FitGaussianLinearPolicy(*policy, states, actions, ridge);
    ASSERT_TRUE(theta.ok()) << theta.status();
    const Matrix expected_kt =
        (states.transpose() * states + ridge * Matrix::Identity(3, 3)).inverse() *
        states.transpose() * actions;
    EXPECT_LT((policy->Gain(*theta) - expected_kt.transpose()).norm(), 1e-12);
    EXPECT_LT(theta->norm(), previous) << "ridge " << ridge;
    previous = theta->norm();
  }
  EXPECT_LT(previous, 1e-3);

  auto diagonal = GaussianLinearPolicy::Create(Vector(Eigen::Vector2d(0.5, 2.0)).asDiagonal(), 2,
                                               GainStructure::kDiagonal);
  ASSERT_TRUE(diagonal.ok());
  auto theta = FitGaussianLinearPolicy(*diagonal, states.leftCols(2), actions, 7.0);
  ASSERT_TRUE(theta.ok()) << theta.status();
  for (int i = 0; i < 2; ++i) {
    EXPECT_NEAR((*theta)(i),
                states.col(i).dot(actions.col(i)) / (states.col(i).squaredNorm() + 7.0), 1e-12);
  }
}

// n two-dimensional states (x, y) and an action for each: per sample, x and
// y are drawn from `rng` with `draw_x` and `draw_y`, then the action is
// act(state, rng).
struct StateActions {
  Matrix states;
  Vector actions;
};

template <typename DrawX, typename DrawY, typename Act>
StateActions SampleStateActions(int n, DrawX draw_x, DrawY draw_y, const Act& act,
                                std::mt19937_64* rng) {
  StateActions sa{Matrix(n, 2), Vector(n)};
  for (int j = 0; j < n; ++j) {
    sa.states(j, 0) = draw_x(*rng);
    sa.states(j, 1) = draw_y(*rng);
    sa.actions(j) = act(Vector(sa.states.row(j).transpose()), rng);
  }
  return sa;
}

TEST(GaussianBcTest, RbfRecoversKnownWeights) {
  const GaussianRbfPolicy policy = MakeRbf(/*bias=*/true, /*variance=*/0.01);
  const Vector w = RandomVector(policy.num_params(), 77);
  std::mt19937_64 rng(78);
  std::uniform_real_distribution<double> uniform(-1.5, 1.5);
  constexpr int kN = 4000;
  const auto [states, actions] = SampleStateActions(
      kN, uniform, uniform,
      [&](const Vector& s, std::mt19937_64* r) { return policy.Sample(w, s, r); }, &rng);
  auto fit = FitGaussianRbfPolicy(policy, states, actions);
  ASSERT_TRUE(fit.ok()) << fit.status();
  // The weights are correlated (overlapping RBFs), so compare the means: the
  // error of the fitted mean is ~ sigma sqrt(k / n) ~ 0.005.
  const Vector mean_error = policy.FeatureMatrix(states) * (*fit - w);
  EXPECT_LT(std::sqrt(mean_error.squaredNorm() / kN), 0.01);
  EXPECT_LT((*fit - w).cwiseAbs().maxCoeff(), 0.2);
  // Closed form (B.7).
  const Matrix phi = policy.FeatureMatrix(states);
  const Vector expected = (phi.transpose() * phi).ldlt().solve(phi.transpose() * actions);
  EXPECT_LT(RelativeError(expected, *fit), 1e-9);
}

TEST(GaussianBcTest, RbfRidgeHandlesIllConditionedThesisFeatures) {
  // Thesis 5.4: centres on [-4,4] x [-3,3], delta = 0.01 (nearly collinear
  // features), sigma^2 = 0.01; 15 x 15 instead of the thesis's 40 x 40 to
  // keep the test quick (the conditioning is just as bad).
  Vector lower(2), upper(2);
  lower << -4, -3;
  upper << 4, 3;
  auto centres = GaussianRbfPolicy::GridCentres(lower, upper, {15, 15});
  ASSERT_TRUE(centres.ok());
  auto policy = GaussianRbfPolicy::Create(*centres, Vector::Constant(1, 0.01), 0.01);
  ASSERT_TRUE(policy.ok()) << policy.status();
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> position(-1.0, 1.0), speed(-3.0, 3.0);
  const auto [states, actions] = SampleStateActions(
      1000, position, speed,
      [](const Vector& s, std::mt19937_64*) { return s(1) > 0 ? 4.0 : -4.0; }, &rng);
  auto unregularised = FitGaussianRbfPolicy(*policy, states, actions, 0.0);
  ExpectInvalid(unregularised, "ridge");

  double previous = std::numeric_limits<double>::infinity();
  for (double ridge : {1e-6, 1e-3, 1.0}) {
    auto w = FitGaussianRbfPolicy(*policy, states, actions, ridge);
    ASSERT_TRUE(w.ok()) << w.status();
    EXPECT_TRUE(w->allFinite());
    EXPECT_LT(w->norm(), previous);
    previous = w->norm();
    // The fit still explains most of the (bang-bang) action variance.
    const Vector residual = actions - policy->FeatureMatrix(states) * *w;
    EXPECT_LT(residual.squaredNorm(), 0.5 * actions.squaredNorm()) << "ridge " << ridge;
  }
}

TEST(GaussianBcTest, FitsFromContinuousDataset) {
  auto policy = GaussianLinearPolicy::Create(Matrix::Constant(1, 1, 0.01), 1);
  ASSERT_TRUE(policy.ok());
  ContinuousDataset data;
  data.state_dim = 1;
  data.action_dim = 1;
  ContinuousEpisode e;
  e.states = (Matrix(3, 1) << 1.0, 2.0, -1.0).finished();
  e.actions = (Matrix(3, 1) << -0.5, -1.0, 0.5).finished();
  data.episodes = {e, e};
  auto theta = FitGaussianLinearPolicy(*policy, data);
  ASSERT_TRUE(theta.ok()) << theta.status();
  EXPECT_NEAR((*theta)(0), -0.5, 1e-14);
  data.gamma = 2.0;
  EXPECT_EQ(FitGaussianLinearPolicy(*policy, data).status().code(),
            absl::StatusCode::kInvalidArgument);
}

// ---------------------------------------------------------------------------
// Errors

TEST(GaussianPolicyErrorsTest, LinearCreateRejectsBadCovarianceAndDims) {
  Matrix not_spd(2, 2);
  not_spd << 1, 2, 2, 1;  // eigenvalues 3, -1
  ExpectInvalid(GaussianLinearPolicy::Create(not_spd, 2), {"covariance", "positive definite"});
  Matrix asymmetric(2, 2);
  asymmetric << 1, 0.5, 0, 1;
  ExpectInvalid(GaussianLinearPolicy::Create(asymmetric, 2).status(), "covariance");
  ExpectInvalid(GaussianLinearPolicy::Create(Matrix::Identity(2, 3), 2).status(), "covariance");
  ExpectInvalid(GaussianLinearPolicy::Create(Matrix(0, 0), 2).status(), "covariance");
  Matrix nan = Matrix::Identity(2, 2);
  nan(1, 1) = std::numeric_limits<double>::quiet_NaN();
  ExpectInvalid(GaussianLinearPolicy::Create(nan, 2).status(), "covariance");
  ExpectInvalid(GaussianLinearPolicy::Create(Matrix::Zero(2, 2), 2).status(), "covariance");
  ExpectInvalid(GaussianLinearPolicy::Create(Matrix::Identity(2, 2), 0).status(), "state_dim");
}

TEST(GaussianPolicyErrorsTest, RbfCreateRejectsBadArguments) {
  const Matrix centres = RandomMatrix(4, 2, 1);
  ExpectInvalid(GaussianRbfPolicy::Create(Matrix(0, 2), Vector::Ones(1), 0.1).status(), "centres");
  Matrix nan_centres = centres;
  nan_centres(2, 1) = std::numeric_limits<double>::quiet_NaN();
  ExpectInvalid(GaussianRbfPolicy::Create(nan_centres, Vector::Ones(1), 0.1).status(), "centres");
  ExpectInvalid(GaussianRbfPolicy::Create(centres, Vector::Ones(3), 0.1).status(), "deltas");
  Vector bad_deltas = Vector::Ones(4);
  bad_deltas(2) = -1.0;
  ExpectInvalid(GaussianRbfPolicy::Create(centres, bad_deltas, 0.1).status(), "deltas[2]");
  ExpectInvalid(GaussianRbfPolicy::Create(centres, Vector::Ones(1), 0.0).status(), "variance");
  ExpectInvalid(
      GaussianRbfPolicy::Create(centres, Vector::Ones(1), std::numeric_limits<double>::quiet_NaN())
          .status(),
      "variance");
  ExpectInvalid(GaussianRbfPolicy::GridCentres(Vector::Zero(2), Vector::Ones(2), {2}).status(),
                "counts");
  ExpectInvalid(GaussianRbfPolicy::GridCentres(Vector::Zero(2), Vector::Ones(2), {2, 0}).status(),
                "counts[1]");
  ExpectInvalid(GaussianRbfPolicy::GridCentres(Vector::Ones(2), Vector::Zero(2), {2, 2}).status(),
                "upper[0]");
}

TEST(GaussianPolicyErrorsTest, FitsRejectBadSamples) {
  const GaussianLinearPolicy policy = MakeLinear(3, 2, GainStructure::kFull);
  const Matrix states = RandomMatrix(10, 3, 1), actions = RandomMatrix(10, 2, 2);
  ExpectInvalid(FitGaussianLinearPolicy(policy, RandomMatrix(10, 2, 1), actions).status(),
                "states");
  ExpectInvalid(FitGaussianLinearPolicy(policy, states, RandomMatrix(9, 2, 2)).status(), "actions");
  ExpectInvalid(FitGaussianLinearPolicy(policy, states, RandomMatrix(10, 3, 2)).status(),
                "actions");
  ExpectInvalid(FitGaussianLinearPolicy(policy, Matrix(0, 3), Matrix(0, 2)).status(), "states");
  Matrix nan_states = states;
  nan_states(4, 2) = std::numeric_limits<double>::quiet_NaN();
  ExpectInvalid(FitGaussianLinearPolicy(policy, nan_states, actions).status(), "states");
  Matrix inf_actions = actions;
  inf_actions(0, 0) = std::numeric_limits<double>::infinity();
  ExpectInvalid(FitGaussianLinearPolicy(policy, states, inf_actions).status(), "actions");
  ExpectInvalid(FitGaussianLinearPolicy(policy, states, actions, -1.0).status(), "ridge");
  ExpectInvalid(
      FitGaussianLinearPolicy(policy, states, actions, std::numeric_limits<double>::quiet_NaN())
          .status(),
      "ridge");
  // Rank-deficient states (a zero column) without ridge.
  Matrix deficient = states;
  deficient.col(1).setZero();
  ExpectInvalid(FitGaussianLinearPolicy(policy, deficient, actions).status(), "ridge");
  EXPECT_TRUE(FitGaussianLinearPolicy(policy, deficient, actions, 1e-3).ok());

  const GaussianRbfPolicy rbf = MakeRbf(false);
  ExpectInvalid(FitGaussianRbfPolicy(rbf, RandomMatrix(10, 2, 3), RandomMatrix(10, 2, 4)).status(),
                "actions");
  ExpectInvalid(FitGaussianRbfPolicy(rbf, RandomMatrix(10, 3, 3), RandomMatrix(10, 1, 4)).status(),
                "states");
}

}  // namespace
}  // namespace crirl
