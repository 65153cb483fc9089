#include "core/eval/girl.h"

#include <cmath>
#include <cstdio>

#include "absl/status/status.h"
#include "core/base/types.h"
#include "core/continuous/gaussian_policy.h"
#include "core/envs/lqg.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace crirl::eval {
namespace {

using ::testing::HasSubstr;

Matrix Scalar(double x) { return Matrix::Constant(1, 1, x); }

// d/dk of E[sum_t gamma^t psi_i] for psi = (-s^2, -a^2), exactly: the
// closed form ExpectedReturn is linear in (Q, R).
Vector ExactFeatureGradients(const lqg::LqgSpec& base, double k, double variance) {
  const auto j = [&](double q, double r, double kk) {
    lqg::LqgSpec spec = base;
    spec.Q = Scalar(q);
    spec.R = Scalar(r);
    return *lqg::ExpectedReturn(spec, Scalar(kk), Scalar(variance));
  };
  const double h = 1e-5;
  const double ja = (j(0, 1, k + h) - j(0, 1, k - h)) / (2 * h);        // d(-J_a)
  const double jsa = (j(1, 1, k + h) - j(1, 1, k - h)) / (2 * h);       // d(-J_s - J_a)
  Vector g(2);
  g << jsa - ja, ja;
  return g;
}

struct Expert {
  ContinuousDataset data;
  GaussianLinearPolicy policy;
  Vector theta;
};

Expert SampleExpert(const lqg::LqgSpec& spec, double k, double variance, int episodes,
                    uint64_t seed) {
  lqg::SamplingOptions opts;
  opts.num_episodes = episodes;
  opts.seed = seed;
  ContinuousDataset data = *lqg::SampleEpisodes(spec, Scalar(k), Scalar(variance), opts);
  GaussianLinearPolicy policy = *GaussianLinearPolicy::Create(Scalar(variance), 1);
  Vector theta = *FitGaussianLinearPolicy(policy, data);
  return {std::move(data), std::move(policy), std::move(theta)};
}

// GIRL-square on 1D-LQG: the planted reward -0.9 s^2 - 0.9 a^2 is w = (0.5,
// 0.5) on the features (-s^2, -a^2). GIRL is noisy with few trajectories
// (the thesis: "very sensitive to the available expert's trajectories");
// measured GIRL ratios w_s / w_a over seeds 1-3 (G(PO)MDP): sigma^2 = 0.01:
// 0.47-1.90 (20 episodes), 0.68-1.26 (100), 0.93-1.22 (1000); sigma^2 = 1:
// 0.56-1.05 (20), 0.71-1.04 (100), 0.99-1.16 (1000). The test uses
// sigma^2 = 1 with 1000 episodes.
TEST(Girl, RecoversPlantedLqgWeightsFromExpertData) {
  const lqg::LqgSpec spec = lqg::Spec1D();
  const double k_star = (*lqg::OptimalGain(spec))(0, 0);
  const double variance = 1.0;
  // The exact GIRL solution at k*: w_s / w_a = -g_a / g_s. (k* is the
  // infinite-horizon gain, so over 100 steps it is almost, not exactly,
  // stationary: the exact ratio is 1.0078, not 1.)
  const Vector g = ExactFeatureGradients(spec, k_star, variance);
  const double exact_ratio = -g(1) / g(0);
  const Expert expert = SampleExpert(spec, k_star, variance, 1000, 3);
  const Matrix psi = *LqgRewardFeatures(expert.data.StackedStates(), expert.data.StackedActions(),
                                        LqgGirlFeatures::kSquare);
  const GirlResult r = *Girl(expert.data, expert.policy, expert.theta, psi);
  const double ratio = r.weights(0) / r.weights(1);
  const Vector est = r.feature_gradients.row(0).transpose();
  const Vector se = r.feature_standard_errors.row(0).transpose();
  const double ratio_se = std::abs(ratio) * std::hypot(se(0) / est(0), se(1) / est(1));
  std::printf("k_ML %.4f (k* %.4f); exact grads (%.3f, %.3f) ratio %.4f; estimated (%.3f +- %.3f, "
              "%.3f +- %.3f); GIRL w = (%.4f, %.4f) ratio %.4f +- %.4f; residual %.3g\n",
              expert.theta(0), k_star, g(0), g(1), exact_ratio, est(0), se(0), est(1), se(1),
              r.weights(0), r.weights(1), ratio, ratio_se, r.residual_gradient_norm);
  EXPECT_NEAR(exact_ratio, 1.0, 0.01);
  for (int i = 0; i < 2; ++i) EXPECT_LT(std::abs(est(i) - g(i)), 3 * se(i)) << "feature " << i;
  EXPECT_LT(std::abs(ratio - exact_ratio), 3 * ratio_se);
  EXPECT_NEAR(ratio, 1.0, 0.25);
  EXPECT_NEAR(r.weights.sum(), 1.0, 1e-12);
  // One parameter, two features with opposite gradients: exactly zero.
  EXPECT_LT(r.residual_gradient_norm, 1e-9 * r.feature_gradients.norm());
  // The reward per sample is psi w.
  EXPECT_NEAR(r.reward(0), psi.row(0).dot(r.weights), 1e-12);
  EXPECT_EQ(r.reward.size(), expert.data.NumSteps());
}

TEST(Girl, AbsoluteValueFeaturesAndTwoDimensionalLqg) {
  // 2D independent LQG, diagonal Gaussian policy (5.3.5): the planted
  // reward -0.9 |s|^2 - 0.9 |a|^2 again gives w = (0.5, 0.5) with the
  // square features; the absolute-value family gets some simplex point with
  // a small residual. k = 2 parameters, q = 2 features: the residual is not
  // zero in general.
  const lqg::LqgSpec spec = lqg::Spec2DIndependent();
  const Matrix k_star = *lqg::OptimalGain(spec);
  const Matrix sigma = Matrix::Identity(2, 2);
  lqg::SamplingOptions opts;
  opts.num_episodes = 1000;
  opts.seed = 8;
  const ContinuousDataset data = *lqg::SampleEpisodes(spec, k_star, sigma, opts);
  const GaussianLinearPolicy policy =
      *GaussianLinearPolicy::Create(sigma, 2, GainStructure::kDiagonal);
  const Vector theta = *FitGaussianLinearPolicy(policy, data);
  for (LqgGirlFeatures kind : {LqgGirlFeatures::kSquare, LqgGirlFeatures::kAbsoluteValue}) {
    const Matrix psi = *LqgRewardFeatures(data.StackedStates(), data.StackedActions(), kind);
    const GirlResult r = *Girl(data, policy, theta, psi);
    const double relative = r.residual_gradient_norm /
                            std::min(r.feature_gradients.col(0).norm(),
                                     r.feature_gradients.col(1).norm());
    std::printf("%s: w = (%.4f, %.4f), residual / min |grad J_i| = %.4f\n",
                kind == LqgGirlFeatures::kSquare ? "square" : "abs", r.weights(0), r.weights(1),
                relative);
    // Measured (seed 8, 1000 episodes, sigma^2 = 1): square w = (0.468,
    // 0.532), relative residual 0.023; abs w = (0.429, 0.571), 0.033.
    EXPECT_LT(relative, 0.1);
    if (kind == LqgGirlFeatures::kSquare) EXPECT_NEAR(r.weights(0) / r.weights(1), 1.0, 0.25);
  }
}

TEST(Girl, FeaturesAndShapeChecks) {
  Matrix s(2, 1), a(2, 1);
  s << -2.0, 3.0;
  a << 0.5, -1.0;
  const Matrix sq = *LqgRewardFeatures(s, a, LqgGirlFeatures::kSquare);
  EXPECT_EQ(sq(0, 0), -4.0);
  EXPECT_EQ(sq(1, 1), -1.0);
  const Matrix ab = *LqgRewardFeatures(s, a, LqgGirlFeatures::kAbsoluteValue);
  EXPECT_EQ(ab(1, 0), -3.0);
  EXPECT_EQ(ab(0, 1), -0.5);
  EXPECT_EQ(LqgRewardFeatures(s, Matrix(3, 1), LqgGirlFeatures::kSquare).status().code(),
            absl::StatusCode::kInvalidArgument);
  const lqg::LqgSpec spec = lqg::Spec1D();
  const Expert e = SampleExpert(spec, -0.6, 0.01, 3, 1);
  EXPECT_THAT(Girl(e.data, e.policy, e.theta, Matrix::Zero(5, 2)).status().message(),
              HasSubstr("features"));
  EXPECT_THAT(GirlFromScores({Matrix::Zero(2, 1)}, {Matrix::Zero(3, 2)}, 0.9).status().message(),
              HasSubstr("episode_features[0]"));
}

}  // namespace
}  // namespace crirl::eval
