#include "core/envs/lqg.h"

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

#include <Eigen/Eigenvalues>

#include "absl/status/status.h"
#include "core/base/types.h"
#include "core/continuous/continuous_dataset.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/same_bits.h"
#include "tests/support/status_matchers.h"

namespace crirl::lqg {
namespace {

using ::crirl::testutil::ExpectValidateNames;
using ::crirl::testutil::StatusIs;

using ::testing::HasSubstr;

Matrix Scalar(double x) { return Matrix::Constant(1, 1, x); }

struct MonteCarlo {
  double mean = 0.0;
  double standard_error = 0.0;
};

MonteCarlo MeanReturn(const ContinuousDataset& dataset) {
  const double n = static_cast<double>(dataset.episodes.size());
  double sum = 0.0, sum_sq = 0.0;
  for (const auto& e : dataset.episodes) {
    const double g = DiscountedReturn(e, dataset.gamma);
    sum += g;
    sum_sq += g * g;
  }
  MonteCarlo mc;
  mc.mean = sum / n;
  const double var = (sum_sq - n * mc.mean * mc.mean) / (n - 1.0);
  mc.standard_error = std::sqrt(var / n);
  return mc;
}

// The closed form of B.5.1 for the discounted scalar problem: the discounted
// ARE is the undiscounted one for a' = sqrt(gamma) a, b' = sqrt(gamma) b, and
// k = -gamma b a x / (r + gamma b^2 x).
double ClosedFormGain1D(double a, double b, double q, double r, double gamma) {
  const double a2 = gamma * a * a, b2 = gamma * b * b;
  const double c = (1.0 - a2) * r - b2 * q;
  const double x = (-c + std::sqrt(c * c + 4.0 * b2 * q * r)) / (2.0 * b2);
  return -gamma * b * a * x / (r + gamma * b * b * x);
}

TEST(Lqg, PresetsAreValid) {
  EXPECT_TRUE(Spec1D().Validate().ok());
  EXPECT_TRUE(Spec2DIndependent().Validate().ok());
  EXPECT_TRUE(Spec2DCoupled().Validate().ok());
  const LqgSpec spec = Spec1D();
  EXPECT_EQ(spec.state_dim(), 1);
  EXPECT_EQ(spec.action_dim(), 1);
  EXPECT_DOUBLE_EQ(spec.noise_std * spec.noise_std, 0.1);  // lambda^2
  EXPECT_EQ(spec.gamma, 0.99);
  EXPECT_EQ(spec.horizon, 100);
  EXPECT_EQ(spec.initial_state()(0), -4.0);
  EXPECT_EQ(spec.action_clip, 8.0);
  EXPECT_EQ(spec.state_clip, 10.0);
}

TEST(Lqg, EmptyInitialStateDefaultsToMinusFour) {
  LqgSpec spec = Spec2DCoupled();
  spec.s0.resize(0);
  ASSERT_TRUE(spec.Validate().ok());
  EXPECT_EQ(spec.initial_state(), Vector::Constant(2, -4.0));
}

TEST(Lqg, ValidateNamesTheField) {
  LqgSpec spec = Spec2DCoupled();
  spec.B = Matrix::Identity(3, 2);
  EXPECT_THAT(spec.Validate().message(), HasSubstr("B: has 3 rows"));

  spec = Spec1D();
  spec.R = Scalar(0.0);
  EXPECT_THAT(spec.Validate(), StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(spec.Validate().message(), HasSubstr("R: is not positive definite"));

  spec = Spec2DIndependent();
  spec.Q(0, 1) = 0.3;
  EXPECT_THAT(spec.Validate().message(), HasSubstr("Q: is not symmetric"));

  ExpectValidateNames(Spec1D(), {
      {"gamma", [](LqgSpec& s) { s.gamma = 0.0; }},
      {"noise_std", [](LqgSpec& s) { s.noise_std = -1.0; }},
      {"horizon", [](LqgSpec& s) { s.horizon = 0; }},
      {"action_clip", [](LqgSpec& s) { s.action_clip = 0.0; }},
      {"s0: has size 2", [](LqgSpec& s) { s.s0 = Vector::Constant(2, -4.0); }},
      {"s0[0]", [](LqgSpec& s) { s.s0(0) = 11.0; }},
      {"A(0, 0)", [](LqgSpec& s) { s.A(0, 0) = std::numeric_limits<double>::quiet_NaN(); }},
  });

  // Clipping may be disabled with +inf.
  spec = Spec1D();
  spec.action_clip = std::numeric_limits<double>::infinity();
  spec.state_clip = std::numeric_limits<double>::infinity();
  EXPECT_TRUE(spec.Validate().ok());
}

TEST(Lqg, Table51GainIsMinus061525) {
  absl::StatusOr<RiccatiSolution> solution = SolveRiccati(Spec1D());
  ASSERT_TRUE(solution.ok()) << solution.status();
  // Table 5.1: k* = -0.61525 (gamma = 0.99).
  EXPECT_NEAR(solution->K(0, 0), -0.61525, 1e-5);
  EXPECT_NEAR(solution->K(0, 0), ClosedFormGain1D(1, 1, 0.9, 0.9, 0.99), 1e-12);
  EXPECT_NEAR(solution->P(0, 0), 1.4537261210967, 1e-10);
  absl::StatusOr<Matrix> gain = OptimalGain(Spec1D());
  ASSERT_TRUE(gain.ok());
  EXPECT_EQ((*gain)(0, 0), solution->K(0, 0));
}

TEST(Lqg, UndiscountedGainIsOneMinusGoldenRatio) {
  LqgSpec spec = Spec1D();
  spec.gamma = 1.0;
  absl::StatusOr<RiccatiSolution> solution = SolveRiccati(spec);
  ASSERT_TRUE(solution.ok()) << solution.status();
  // B.5.1: k = 1 - phi = (1 - sqrt(5)) / 2 ~ -0.618.
  EXPECT_NEAR(solution->K(0, 0), 0.5 * (1.0 - std::sqrt(5.0)), 1e-12);
  // x = (q + sqrt(q^2 + 4 q r)) / 2 for a = b = 1.
  EXPECT_NEAR(solution->P(0, 0), 0.5 * (0.9 + std::sqrt(0.81 + 4 * 0.81)), 1e-12);
}

TEST(Lqg, GeneralScalarGainMatchesClosedForm) {
  LqgSpec spec = Spec1D();
  spec.A = Scalar(1.3);
  spec.B = Scalar(0.7);
  spec.Q = Scalar(2.0);
  spec.R = Scalar(0.5);
  spec.gamma = 0.9;
  absl::StatusOr<Matrix> gain = OptimalGain(spec);
  ASSERT_TRUE(gain.ok()) << gain.status();
  EXPECT_NEAR((*gain)(0, 0), ClosedFormGain1D(1.3, 0.7, 2.0, 0.5, 0.9), 1e-12);
}

TEST(Lqg, IndependentTwoDimensionalGainIsDiagonal) {
  absl::StatusOr<Matrix> gain = OptimalGain(Spec2DIndependent());
  ASSERT_TRUE(gain.ok()) << gain.status();
  const double k = ClosedFormGain1D(1, 1, 0.9, 0.9, 0.99);
  EXPECT_NEAR((*gain)(0, 0), k, 1e-12);
  EXPECT_NEAR((*gain)(1, 1), k, 1e-12);
  EXPECT_NEAR((*gain)(0, 1), 0.0, 1e-15);
  EXPECT_NEAR((*gain)(1, 0), 0.0, 1e-15);
}

TEST(Lqg, CoupledTwoDimensionalGainIsSymmetricAndNotDiagonal) {
  const LqgSpec spec = Spec2DCoupled();
  absl::StatusOr<RiccatiSolution> solution = SolveRiccati(spec);
  ASSERT_TRUE(solution.ok()) << solution.status();
  const Matrix& K = solution->K;
  // A = [[1, c], [c, 1]], B = I, Q = R = 0.9 I decouple along (1, 1) and
  // (1, -1) into scalar problems with a = 1 + c and a = 1 - c, so
  // K = [[k+ + k-, k+ - k-], [k+ - k-, k+ + k-]] / 2.
  const double k_plus = ClosedFormGain1D(1.5, 1, 0.9, 0.9, 0.99);
  const double k_minus = ClosedFormGain1D(0.5, 1, 0.9, 0.9, 0.99);
  EXPECT_NEAR(K(0, 0), 0.5 * (k_plus + k_minus), 1e-12);
  EXPECT_NEAR(K(1, 1), 0.5 * (k_plus + k_minus), 1e-12);
  EXPECT_NEAR(K(0, 1), 0.5 * (k_plus - k_minus), 1e-12);
  EXPECT_NEAR(K(1, 0), 0.5 * (k_plus - k_minus), 1e-12);
  EXPECT_NEAR(K(0, 0), -0.67370, 1e-5);
  EXPECT_NEAR(K(0, 1), -0.40946, 1e-5);

  // P solves the discounted ARE.
  const Matrix& P = solution->P;
  const double g = spec.gamma;
  const Matrix M = spec.R + g * spec.B.transpose() * P * spec.B;
  const Matrix rhs =
      spec.Q + g * spec.A.transpose() * P * spec.A -
      g * g * spec.A.transpose() * P * spec.B * M.inverse() *
          spec.B.transpose() * P * spec.A;
  EXPECT_LT((rhs - P).cwiseAbs().maxCoeff(), 1e-11);
}

TEST(Lqg, RectangularInputMatrixIsSupported) {
  LqgSpec spec = Spec2DIndependent();
  spec.B = Matrix(2, 1);
  spec.B << 0.0, 1.0;  // double integrator-like: control the second state
  spec.A << 1.0, 0.1, 0.0, 1.0;
  spec.R = Scalar(0.9);
  absl::StatusOr<RiccatiSolution> solution = SolveRiccati(spec);
  ASSERT_TRUE(solution.ok()) << solution.status();
  EXPECT_EQ(solution->K.rows(), 1);
  EXPECT_EQ(solution->K.cols(), 2);
  // The closed loop is stable: spectral radius of sqrt(gamma) (A + B K) < 1.
  const Matrix closed = spec.A + spec.B * solution->K;
  Eigen::EigenSolver<Matrix> eig(closed);
  EXPECT_LT(eig.eigenvalues().cwiseAbs().maxCoeff(), 1.0);
}

TEST(Lqg, UnstabilisableSystemFails) {
  LqgSpec spec = Spec1D();
  spec.A = Scalar(2.0);
  spec.B = Scalar(0.0);  // no control: P grows by gamma a^2 = 3.96 per step
  absl::StatusOr<Matrix> gain = OptimalGain(spec);
  EXPECT_THAT(gain.status(), StatusIs(absl::StatusCode::kFailedPrecondition));
  EXPECT_THAT(gain.status().message(), HasSubstr("stabilisable"));

  RiccatiOptions options;
  options.max_iterations = 0;
  EXPECT_THAT(OptimalGain(Spec1D(), options).status().message(),
              HasSubstr("max_iterations"));
}

TEST(Lqg, RewardAndDynamicsClip) {
  const LqgSpec spec = Spec1D();
  Vector s(1), a(1), noise(1);
  s << 3.0;
  a << 10.0;  // clipped to 8
  noise << 0.0;
  EXPECT_DOUBLE_EQ(Reward(spec, s, a), -0.9 * 9.0 - 0.9 * 64.0);
  EXPECT_EQ(ClipAction(spec, a)(0), 8.0);
  EXPECT_EQ(NextState(spec, s, a, noise)(0), 10.0);  // 3 + 8 clipped to 10
  a << -1.5;
  noise << 0.25;
  EXPECT_DOUBLE_EQ(NextState(spec, s, a, noise)(0), 3.0 - 1.5 + 0.25);
  EXPECT_DOUBLE_EQ(Reward(spec, s, a), -0.9 * 9.0 - 0.9 * 2.25);
  s << -9.0;
  a << -9.0;
  EXPECT_EQ(NextState(spec, s, a, noise)(0), -10.0);
}

TEST(Lqg, SamplingIsReproducibleAndConsistentWithTheDynamics) {
  const LqgSpec spec = Spec2DCoupled();
  absl::StatusOr<Matrix> K = OptimalGain(spec);
  ASSERT_TRUE(K.ok());
  const Matrix sigma = 0.01 * Matrix::Identity(2, 2);
  SamplingOptions options;
  options.num_episodes = 20;
  options.seed = 7;
  ContinuousDataset a;
  ASSERT_NO_FATAL_FAILURE(testutil::ExpectReproducibleSample(
      [&] { return SampleEpisodes(spec, *K, sigma, options); }, 2, 2, 0.99, &a));
  ASSERT_EQ(a.episodes.size(), 20u);
  EXPECT_EQ(a.NumSteps(), 20 * 100);
  for (const ContinuousEpisode& e : a.episodes) EXPECT_FALSE(e.terminated);
  options.seed = 8;
  absl::StatusOr<ContinuousDataset> c = SampleEpisodes(spec, *K, sigma, options);
  ASSERT_TRUE(c.ok());
  EXPECT_NE(a.episodes[0].actions, c->episodes[0].actions);

  // Every episode starts at s0, rewards are Reward(s_t, a_t), and the
  // increments s_{t+1} - A s_t - B clip(a_t) are the state noise.
  const ContinuousEpisode& e = a.episodes[3];
  EXPECT_EQ(Vector(e.states.row(0).transpose()), spec.initial_state());
  for (Eigen::Index t = 0; t < e.num_steps(); ++t) {
    EXPECT_DOUBLE_EQ(e.rewards(t), Reward(spec, e.states.row(t).transpose(),
                                          e.actions.row(t).transpose()));
  }
}

TEST(Lqg, SampledNoiseHasTheRequestedMoments) {
  // 1D, 400 episodes x 100 steps = 40000 draws of each noise.
  const LqgSpec spec = Spec1D();
  const double k = -0.5, sigma2 = 0.25;
  SamplingOptions options;
  options.num_episodes = 400;
  options.seed = 3;
  absl::StatusOr<ContinuousDataset> d =
      SampleEpisodes(spec, Scalar(k), Scalar(sigma2), options);
  ASSERT_TRUE(d.ok()) << d.status();
  double xi_sum = 0, xi_sq = 0, eta_sum = 0, eta_sq = 0;
  int64_t n_xi = 0, n_eta = 0;
  for (const auto& e : d->episodes) {
    for (Eigen::Index t = 0; t < e.num_steps(); ++t) {
      const double xi = e.actions(t, 0) - k * e.states(t, 0);
      xi_sum += xi;
      xi_sq += xi * xi;
      ++n_xi;
      if (t + 1 < e.num_steps()) {
        const double eta =
            e.states(t + 1, 0) - e.states(t, 0) - e.actions(t, 0);
        eta_sum += eta;
        eta_sq += eta * eta;
        ++n_eta;
      }
    }
  }
  // Standard error of a variance estimate ~ var * sqrt(2 / n) ~ 0.7% here.
  EXPECT_NEAR(xi_sum / n_xi, 0.0, 4 * std::sqrt(sigma2 / n_xi));
  EXPECT_NEAR(xi_sq / n_xi, sigma2, 4 * sigma2 * std::sqrt(2.0 / n_xi));
  EXPECT_NEAR(eta_sum / n_eta, 0.0, 4 * std::sqrt(0.1 / n_eta));
  EXPECT_NEAR(eta_sq / n_eta, 0.1, 4 * 0.1 * std::sqrt(2.0 / n_eta));
}

TEST(Lqg, DeterministicPolicyWithoutNoiseFollowsTheClosedLoop) {
  LqgSpec spec = Spec1D();
  spec.noise_std = 0.0;
  const double k = -0.61525;
  SamplingOptions options;
  options.num_episodes = 1;
  absl::StatusOr<ContinuousDataset> d =
      SampleEpisodes(spec, Scalar(k), Scalar(0.0), options);
  ASSERT_TRUE(d.ok()) << d.status();
  const ContinuousEpisode& e = d->episodes[0];
  double s = -4.0, expected = 0.0, discount = 1.0;
  for (Eigen::Index t = 0; t < e.num_steps(); ++t) {
    EXPECT_NEAR(e.states(t, 0), s, 1e-12);
    EXPECT_NEAR(e.actions(t, 0), k * s, 1e-12);
    expected -= discount * (0.9 * s * s + 0.9 * k * k * s * s);
    discount *= 0.99;
    s = (1.0 + k) * s;
  }
  absl::StatusOr<double> j = ExpectedReturn(spec, Scalar(k), Scalar(0.0));
  ASSERT_TRUE(j.ok());
  EXPECT_NEAR(*j, expected, 1e-10);
  EXPECT_NEAR(DiscountedReturn(e, spec.gamma), expected, 1e-10);
}

TEST(Lqg, ExpectedReturnMatchesMonteCarlo1D) {
  const LqgSpec spec = Spec1D();
  absl::StatusOr<Matrix> K = OptimalGain(spec);
  ASSERT_TRUE(K.ok());
  for (const double sigma2 : {1.0, 0.01}) {
    SCOPED_TRACE(sigma2);
    absl::StatusOr<double> j = ExpectedReturn(spec, *K, Scalar(sigma2));
    ASSERT_TRUE(j.ok()) << j.status();
    SamplingOptions options;
    options.num_episodes = 4000;
    options.seed = 11;
    absl::StatusOr<ContinuousDataset> d =
        SampleEpisodes(spec, *K, Scalar(sigma2), options);
    ASSERT_TRUE(d.ok());
    const MonteCarlo mc = MeanReturn(*d);
    EXPECT_NEAR(mc.mean, *j, 4.0 * mc.standard_error)
        << "J = " << *j << ", MC = " << mc.mean << " +- " << mc.standard_error;
    // The MC estimate is informative: its error bar is < 1% of |J|.
    EXPECT_LT(mc.standard_error, 0.01 * std::abs(*j));
  }
}

TEST(Lqg, ExpectedReturnMatchesMonteCarlo2DCoupled) {
  const LqgSpec spec = Spec2DCoupled();
  absl::StatusOr<Matrix> K = OptimalGain(spec);
  ASSERT_TRUE(K.ok());
  Matrix sigma(2, 2);
  sigma << 0.3, 0.1, 0.1, 0.2;  // a general (non-diagonal) covariance
  absl::StatusOr<double> j = ExpectedReturn(spec, *K, sigma);
  ASSERT_TRUE(j.ok()) << j.status();
  SamplingOptions options;
  options.num_episodes = 4000;
  options.seed = 5;
  absl::StatusOr<ContinuousDataset> d = SampleEpisodes(spec, *K, sigma, options);
  ASSERT_TRUE(d.ok());
  const MonteCarlo mc = MeanReturn(*d);
  EXPECT_NEAR(mc.mean, *j, 4.0 * mc.standard_error)
      << "J = " << *j << ", MC = " << mc.mean << " +- " << mc.standard_error;
}

TEST(Lqg, LongHorizonReturnIsTheInfiniteHorizonValue) {
  // V(s0) = -s0^T P s0 - (tr(Sigma (R + g B^T P B)) + g lambda^2 tr P) / (1 - g)
  // for K = K*, with P the Riccati solution; gamma^5000 ~ 1e-22.
  for (LqgSpec spec : {Spec1D(), Spec2DCoupled()}) {
    spec.horizon = 5000;
    absl::StatusOr<RiccatiSolution> sol = SolveRiccati(spec);
    ASSERT_TRUE(sol.ok());
    const int32_t m = spec.action_dim();
    const Matrix sigma = 0.5 * Matrix::Identity(m, m);
    const Matrix& P = sol->P;
    const double g = spec.gamma;
    const Vector s0 = spec.initial_state();
    const double lambda2 = spec.noise_std * spec.noise_std;
    const double expected =
        -s0.dot(P * s0) -
        ((sigma * (spec.R + g * spec.B.transpose() * P * spec.B)).trace() +
         g * lambda2 * P.trace()) /
            (1.0 - g);
    absl::StatusOr<double> j = ExpectedReturn(spec, sol->K, sigma);
    ASSERT_TRUE(j.ok());
    EXPECT_NEAR(*j, expected, 1e-9 * std::abs(expected));
  }
}

TEST(Lqg, OptimalGainMaximisesTheInfiniteHorizonReturn) {
  LqgSpec spec = Spec1D();
  spec.horizon = 5000;
  absl::StatusOr<Matrix> K = OptimalGain(spec);
  ASSERT_TRUE(K.ok());
  const double k = (*K)(0, 0), h = 1e-3;
  auto J = [&](double kk) {
    return *ExpectedReturn(spec, Scalar(kk), Scalar(0.01));
  };
  EXPECT_GT(J(k), J(k + h));
  EXPECT_GT(J(k), J(k - h));
  EXPECT_GT(J(k), J(-0.2));  // REINFORCE's starting point in 5.3.1
  // Stationary: the central difference is O(h^2) relative to the curvature.
  const double slope = (J(k + h) - J(k - h)) / (2 * h);
  const double curvature = (J(k + h) - 2 * J(k) + J(k - h)) / (h * h);
  EXPECT_LT(std::abs(slope), 1e-4 * std::abs(curvature));
}

TEST(Lqg, PolicyShapesAreValidated) {
  const LqgSpec spec = Spec2DCoupled();
  SamplingOptions options;
  EXPECT_THAT(SampleEpisodes(spec, Matrix::Zero(1, 2), Matrix::Identity(2, 2),
                             options)
                  .status()
                  .message(),
              HasSubstr("K: has 1 rows, expected action_dim = 2"));
  EXPECT_THAT(
      ExpectedReturn(spec, Matrix::Zero(2, 2), -Matrix::Identity(2, 2))
          .status()
          .message(),
      HasSubstr("Sigma: is not positive semidefinite"));
  options.num_episodes = 0;
  EXPECT_THAT(SampleEpisodes(spec, Matrix::Zero(2, 2), Matrix::Identity(2, 2),
                             options)
                  .status()
                  .message(),
              HasSubstr("num_episodes"));
}

}  // namespace
}  // namespace crirl::lqg
