#include "core/eval/finite_policy_gradient.h"

#include <cmath>
#include <cstdio>

#include "absl/status/status.h"
#include "core/base/types.h"
#include "core/envs/taxi.h"
#include "core/finite/boltzmann_policy.h"
#include "core/finite/finite_mdp.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace crirl::eval {
namespace {

using ::testing::HasSubstr;

TEST(FinitePolicyGradient, TaxiLearnerImprovesOverUniformPolicy) {
  const FiniteMdp env = taxi::Mdp();
  const BoltzmannPolicy policy = *BoltzmannPolicy::Create(taxi::Features(), taxi::kNumActions, 0.0);
  const ValueIterationResult vi = *ValueIteration(env, env.reward);
  const Matrix expert = DeterministicPolicyMatrix(vi.greedy, env.num_actions);
  FinitePolicyGradientOptions opts;
  opts.iterations = 40;
  opts.eval_every = 10;
  opts.seed = 5;
  const FinitePolicyGradientResult r =
      *TrainFinitePolicyGradient(env, env.reward, policy, &expert, opts);
  ASSERT_EQ(r.curve.size(), 5u);  // iterations 0, 10, 20, 30 and the final 40
  EXPECT_EQ(r.curve.back().iteration, 40);
  EXPECT_EQ(r.episodes_sampled, 40 * 100);
  for (const auto& rec : r.curve) {
    std::printf("it %3d  J_H %.3f  undiscounted %.3f  KL %.2f  sampled %.3f  |g| %.3f\n",
                rec.iteration, rec.true_return.discounted, rec.true_return.undiscounted,
                rec.kl_to_expert, rec.sampled_training_return, rec.gradient_norm);
  }
  // theta0 = 0 is the uniform policy.
  const Matrix uniform = Matrix::Constant(env.num_states, env.num_actions, 1.0 / env.num_actions);
  const FiniteHorizonReturn j0 = *ExactFiniteHorizonReturn(env, env.reward, uniform, 100);
  EXPECT_NEAR(r.curve[0].true_return.discounted, j0.discounted, 1e-9);
  // The batch at iteration 0 estimates the uniform policy's return.
  EXPECT_NEAR(r.curve[0].sampled_training_return, j0.discounted, 0.1 * std::abs(j0.discounted));
  // Measured (seed 5): J_H -250.3 (uniform) -> -127.8 after 40 iterations;
  // KL(expert || learned) 23.42 -> 22.46 (the policy first learns to avoid
  // the -10 illegal pick-ups/drop-offs, which the expert's KL barely sees).
  EXPECT_GT(r.curve.back().true_return.discounted, j0.discounted + 60.0);
  EXPECT_LT(r.curve.back().kl_to_expert, r.curve[0].kl_to_expert);
  EXPECT_TRUE(std::isnan(r.curve.back().gradient_norm));
}

TEST(FinitePolicyGradient, ExpertKlIsZeroForTheExpertAndPositiveOtherwise) {
  const FiniteMdp env = taxi::Mdp();
  const ValueIterationResult vi = *ValueIteration(env, env.reward);
  const Matrix expert = DeterministicPolicyMatrix(vi.greedy, env.num_actions);
  EXPECT_EQ(*ExpertKlDivergence(env, expert, expert, 100), 0.0);
  const Matrix uniform = Matrix::Constant(env.num_states, env.num_actions, 1.0 / env.num_actions);
  // Deterministic expert against the uniform policy: log 6 per expert step,
  // times the expected number of expert steps before the drop-off.
  const double kl = *ExpertKlDivergence(env, expert, uniform, 100);
  const FiniteHorizonReturn steps = *ExactFiniteHorizonReturn(
      env, Matrix::Constant(env.num_states, env.num_actions, 1.0), expert, 100);
  EXPECT_NEAR(kl, std::log(6.0) * steps.undiscounted, 1e-9 * kl);
  std::printf("KL(expert || uniform) = %.3f over %.3f expected expert steps\n", kl,
              steps.undiscounted);
  // A policy that never takes an expert action: infinite divergence.
  Matrix never = expert;
  for (Eigen::Index s = 0; s < never.rows(); ++s) never.row(s) = (1.0 - expert.row(s).array()) / 5.0;
  EXPECT_TRUE(std::isinf(*ExpertKlDivergence(env, expert, never, 100)));
}

TEST(FinitePolicyGradient, RejectsBadOptionsAndShapes) {
  const FiniteMdp env = taxi::Mdp();
  const BoltzmannPolicy policy = *BoltzmannPolicy::Create(taxi::Features(), taxi::kNumActions, 0.0);
  FinitePolicyGradientOptions opts;
  opts.episodes_per_iteration = 1;
  EXPECT_THAT(TrainFinitePolicyGradient(env, env.reward, policy, nullptr, opts).status().message(),
              HasSubstr("episodes_per_iteration"));
  opts = {};
  EXPECT_THAT(
      TrainFinitePolicyGradient(env, Matrix::Zero(3, 3), policy, nullptr, opts).status().message(),
      HasSubstr("training_reward"));
  opts.theta0 = Vector::Zero(7);
  EXPECT_EQ(TrainFinitePolicyGradient(env, env.reward, policy, nullptr, opts).status().code(),
            absl::StatusCode::kInvalidArgument);
  opts = {};
  opts.iterations = 3;
  int calls = 0;
  const auto cancel = [&calls](const Progress&) { return ++calls < 2; };
  EXPECT_EQ(TrainFinitePolicyGradient(env, env.reward, policy, nullptr, opts, cancel).status().code(),
            absl::StatusCode::kCancelled);
}

}  // namespace
}  // namespace crirl::eval
