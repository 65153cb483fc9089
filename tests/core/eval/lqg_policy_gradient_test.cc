#include "core/eval/lqg_policy_gradient.h"

#include <cmath>
#include <cstdio>

#include "absl/status/status.h"
#include "core/base/types.h"
#include "core/envs/lqg.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace crirl::eval {
namespace {

using ::testing::HasSubstr;

// Thesis 5.3.1: REINFORCE + Adam(0.002), 100 episodes, 600 iterations from
// k0 = -0.2, sigma^2 = 0.01, true reward.
TEST(LqgPolicyGradient, TrueRewardMovesGainToOptimum) {
  const lqg::LqgSpec spec = lqg::Spec1D();
  LqgPolicyGradientOptions opts;
  opts.seed = 11;
  const LqgPolicyGradientResult r = *TrainLqgPolicyGradient(spec, LqgTrueReward(spec), opts);
  ASSERT_EQ(r.curve.size(), 601u);
  EXPECT_NEAR(r.optimal_gain(0, 0), -0.61525, 1e-4);
  EXPECT_NEAR(r.curve[0].gain(0, 0), -0.2, 1e-15);
  for (int it : {0, 100, 200, 300, 400, 500, 600}) {
    std::printf("it %3d k %.4f |k-k*| %.4f J %.3f (J* %.3f)\n", it, r.curve[it].gain(0, 0),
                r.curve[it].gain_error, r.curve[it].expected_return, r.optimal_return);
  }
  // Measured (seed 11): k = -0.5778 after 600 iterations, |k - k*| = 0.037
  // (0.415 at k0), J within 0.26% of J*; over seeds 1-5 and both estimators
  // |k - k*| after 600 iterations was 0.024-0.044.
  EXPECT_LT(r.curve.back().gain_error, 0.06);
  EXPECT_LT(r.optimal_return - r.curve.back().expected_return,
            0.02 * std::abs(r.optimal_return));
  EXPECT_LT(r.curve.back().gain_error, 0.1 * r.curve[0].gain_error);
}

TEST(LqgPolicyGradient, GpomdpDiagonalGainOn2DIndependentLqg) {
  const lqg::LqgSpec spec = lqg::Spec2DIndependent();
  LqgPolicyGradientOptions opts;
  opts.estimator = GradientEstimator::kGpomdp;
  opts.structure = GainStructure::kDiagonal;
  opts.iterations = 300;
  opts.learning_rate = 0.004;
  opts.seed = 2;
  const LqgPolicyGradientResult r = *TrainLqgPolicyGradient(spec, LqgTrueReward(spec), opts);
  const Matrix k = r.curve.back().gain;
  std::printf("2D: K = [%.4f %.4f; %.4f %.4f], |K-K*| %.4f (from %.4f)\n", k(0, 0), k(0, 1),
              k(1, 0), k(1, 1), r.curve.back().gain_error, r.curve[0].gain_error);
  // Measured (seed 2): |K - K*| 0.587 -> 0.039 in 300 iterations.
  EXPECT_EQ(k(0, 1), 0.0);
  EXPECT_LT(r.curve.back().gain_error, 0.05);
}

TEST(LqgPolicyGradient, TrainingRewardDrivesTheLearner) {
  // A reward that only penalises the action pushes k towards 0 (from -0.2),
  // while the true-reward curve is still measured with the LQG reward.
  const lqg::LqgSpec spec = lqg::Spec1D();
  const BatchReward action_only = [](ConstMatrixRef, ConstMatrixRef a) -> absl::StatusOr<Vector> {
    return Vector(-a.col(0).array().square().matrix());
  };
  LqgPolicyGradientOptions opts;
  opts.iterations = 100;
  const LqgPolicyGradientResult r = *TrainLqgPolicyGradient(spec, action_only, opts);
  std::printf("action-only reward: k %.4f -> %.4f, J %.2f -> %.2f\n", r.curve[0].gain(0, 0),
              r.curve.back().gain(0, 0), r.curve[0].expected_return, r.curve.back().expected_return);
  // Measured: k -0.2 -> -0.0205, J -58.8 -> -392.0.
  EXPECT_GT(r.curve.back().gain(0, 0), -0.05);
  EXPECT_LT(r.curve.back().expected_return, r.curve[0].expected_return);
}

TEST(LqgPolicyGradient, RejectsBadInputAndPropagatesRewardErrors) {
  const lqg::LqgSpec spec = lqg::Spec1D();
  LqgPolicyGradientOptions opts;
  opts.policy_variance = 0.0;
  EXPECT_THAT(TrainLqgPolicyGradient(spec, LqgTrueReward(spec), opts).status().message(),
              HasSubstr("policy_variance"));
  opts = {};
  opts.k0 = Matrix::Zero(2, 2);
  EXPECT_THAT(TrainLqgPolicyGradient(spec, LqgTrueReward(spec), opts).status().message(),
              HasSubstr("k0"));
  opts = {};
  const BatchReward failing = [](ConstMatrixRef, ConstMatrixRef) -> absl::StatusOr<Vector> {
    return absl::UnavailableError("model gone");
  };
  EXPECT_EQ(TrainLqgPolicyGradient(spec, failing, opts).status().code(),
            absl::StatusCode::kUnavailable);
  const BatchReward short_reward = [](ConstMatrixRef, ConstMatrixRef) -> absl::StatusOr<Vector> {
    return Vector::Zero(3);
  };
  EXPECT_THAT(TrainLqgPolicyGradient(spec, short_reward, opts).status().message(),
              HasSubstr("training_reward"));
}

}  // namespace
}  // namespace crirl::eval
