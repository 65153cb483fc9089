#include "core/eval/car_on_hill_fqi.h"

#include <cmath>
#include <cstdint>
#include <cstdio>

#include "absl/status/status.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace crirl::car_on_hill {
namespace {

using ::testing::HasSubstr;

// The DP expert's return from s0 (core/envs/car_on_hill.h): the top in 19
// steps, 0.95^18.
const double kExpertReturn = std::pow(0.95, 18);

// A reduced version of the thesis setting (1000 episodes, 50 trees) that
// keeps this test at ~1 s; bench/fqi_bench.cc runs the full one.
CarOnHillFqiOptions SmallOptions() {
  CarOnHillFqiOptions options;
  options.num_random_episodes = 200;
  options.fqi.trees.num_trees = 10;
  return options;
}

// Still smaller, for tests of plumbing rather than of learning.
CarOnHillFqiOptions TinyOptions(int32_t episodes, int32_t iterations, int32_t trees) {
  CarOnHillFqiOptions options;
  options.num_random_episodes = episodes;
  options.fqi.iterations = iterations;
  options.fqi.trees.num_trees = trees;
  return options;
}

TEST(CarOnHillFqi, TrueRewardGreedyPolicyReachesTheTop) {
  const CarOnHillSpec spec;
  auto result = RunCarOnHillFqi(spec, TrueRewardFunction(), SmallOptions());
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_EQ(result->average_return.size(), 20u);
  ASSERT_EQ(result->fqi.size(), 20u);
  EXPECT_EQ(result->num_evaluation_states, 1);  // s0 alone by default
  EXPECT_EQ(result->average_return, result->initial_state_return);
  const ContinuousEpisode& path = result->greedy_trajectory;
  std::printf("%lld transitions (%d episodes terminated, %lld into the goal); "
              "final greedy from s0: %lld steps, return %.4f (expert %.4f)\n",
              static_cast<long long>(result->num_transitions),
              result->num_terminated_episodes,
              static_cast<long long>(result->num_goal_transitions),
              static_cast<long long>(path.num_steps()),
              result->initial_state_return.back(), kExpertReturn);
  // Measured over random-episode / FQI seeds 1..5 of this setting: final
  // return 0.3972 (19 steps, the DP expert's), 0.3406, 0.3774, 0.3774,
  // 0.3972; seed 1 here. So: at most 3 steps slower than the expert (the
  // 0.3406 of seed 2 is 0.95^21), and never better than it (up to the DP's
  // own 1.2e-3 interpolation error). Q_1 is 0 from s0 (no +1 in one step).
  EXPECT_GE(result->initial_state_return.back(), std::pow(0.95, 21) - 1e-12);
  EXPECT_LE(result->initial_state_return.back(), kExpertReturn + 1.2e-3);
  EXPECT_LE(path.num_steps(), 22);
  EXPECT_EQ(result->initial_state_return[0], 0.0);
  // The trajectory: from s0, true rewards, ends by entering the +1 region.
  ASSERT_GT(path.num_steps(), 0);
  EXPECT_EQ(path.states(0, 0), -0.5);
  EXPECT_EQ(path.states(0, 1), 0.0);
  EXPECT_TRUE(path.terminated);
  EXPECT_EQ(path.rewards(path.num_steps() - 1), 1.0);
  EXPECT_GT(result->greedy_trajectory_end.position, 1.0);
  EXPECT_NEAR(DiscountedReturn(path, spec.gamma), result->initial_state_return.back(),
              1e-15);
  for (Eigen::Index t = 0; t + 1 < path.num_steps(); ++t) {
    const Transition step = Step(spec, {path.states(t, 0), path.states(t, 1)},
                                 path.actions(t, 0));
    EXPECT_EQ(step.next.position, path.states(t + 1, 0));
    EXPECT_EQ(step.next.velocity, path.states(t + 1, 1));
  }
}

TEST(CarOnHillFqi, EvaluationUsesTheTrueRewardWhateverTheTrainingReward) {
  // A zero training reward makes every Q_n identically 0, so the greedy
  // policy always takes the first action (-4); its score must still be the
  // true return of that policy, computed here directly.
  const CarOnHillSpec spec;
  CarOnHillFqiOptions options = TinyOptions(/*episodes=*/20, /*iterations=*/3, /*trees=*/2);
  options.evaluation_initial_states = ErnstGridInitialStates();
  auto zero = [](ConstMatrixRef states, ConstMatrixRef, ConstMatrixRef)
      -> absl::StatusOr<Vector> { return Vector::Zero(states.rows()); };
  auto result = RunCarOnHillFqi(spec, zero, options);
  ASSERT_TRUE(result.ok()) << result.status();
  double total = 0.0;
  const Matrix grid = ErnstGridInitialStates();
  for (Eigen::Index i = 0; i < grid.rows(); ++i) {
    State s{grid(i, 0), grid(i, 1)};
    double discount = 1.0;
    for (int32_t t = 0; t < spec.horizon; ++t) {
      const Transition step = Step(spec, s, -kMaxAction);
      total += discount * step.reward;
      discount *= spec.gamma;
      if (step.terminal) break;
      s = step.next;
    }
  }
  const double expected = total / static_cast<double>(grid.rows());
  std::printf("always -4 over the Ernst grid: average return %.4f\n", expected);
  EXPECT_LT(expected, 0.0);  // pushing left mostly ends in the -1 region
  for (const double r : result->average_return) EXPECT_NEAR(r, expected, 1e-12);
  EXPECT_EQ(result->num_evaluation_states, 289);
  for (const FqiIterationSummary& it : result->fqi) EXPECT_EQ(it.trees.num_nodes, 2);
}

TEST(CarOnHillFqi, ScaledRewardGivesTheSamePolicies) {
  // Scaling the training reward by 2 scales every target exactly (a power
  // of 2), so the trees make the same splits and every greedy policy, hence
  // every true return, is identical. Also checks determinism.
  CarOnHillFqiOptions options = TinyOptions(/*episodes=*/60, /*iterations=*/8, /*trees=*/4);
  const TransitionRewardFunction truth = TrueRewardFunction();
  auto doubled = [&truth](ConstMatrixRef s, ConstMatrixRef a,
                          ConstMatrixRef next) -> absl::StatusOr<Vector> {
    absl::StatusOr<Vector> r = truth(s, a, next);
    if (!r.ok()) return r.status();
    return Vector(2.0 * *r);
  };
  auto a = RunCarOnHillFqi(CarOnHillSpec{}, truth, options);
  auto b = RunCarOnHillFqi(CarOnHillSpec{}, doubled, options);
  auto c = RunCarOnHillFqi(CarOnHillSpec{}, truth, options);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  EXPECT_EQ(a->average_return, b->average_return);
  EXPECT_EQ(a->average_return, c->average_return);
  EXPECT_EQ(a->greedy_trajectory.actions, b->greedy_trajectory.actions);
  for (size_t n = 0; n < a->fqi.size(); ++n) {
    EXPECT_EQ(2.0 * a->fqi[n].mean_target, b->fqi[n].mean_target);
    EXPECT_EQ(a->fqi[n].trees.num_nodes, b->fqi[n].trees.num_nodes);
  }
}

TEST(CarOnHillFqi, ErnstGridIsTheTwoHundredEightyNineNonTerminalStates) {
  const Matrix grid = ErnstGridInitialStates();
  ASSERT_EQ(grid.rows(), 289);
  ASSERT_EQ(grid.cols(), 2);
  bool has_s0 = false;
  for (Eigen::Index i = 0; i < grid.rows(); ++i) {
    EXPECT_FALSE(IsTerminal({grid(i, 0), grid(i, 1)}));
    has_s0 = has_s0 || (grid(i, 0) == -0.5 && grid(i, 1) == 0.0);
  }
  EXPECT_TRUE(has_s0);
  EXPECT_EQ(grid.col(0).minCoeff(), -1.0);
  EXPECT_EQ(grid.col(1).maxCoeff(), 3.0);
}

TEST(CarOnHillFqi, ErrorsAreReported) {
  const CarOnHillSpec spec;
  CarOnHillFqiOptions options = TinyOptions(/*episodes=*/5, /*iterations=*/2, /*trees=*/1);

  CarOnHillFqiOptions bad = options;
  bad.num_random_episodes = 0;
  EXPECT_THAT(RunCarOnHillFqi(spec, TrueRewardFunction(), bad).status().message(),
              HasSubstr("num_random_episodes"));
  bad = options;
  bad.evaluation_initial_states = (Matrix(1, 2) << 1.5, 0.0).finished();
  EXPECT_THAT(RunCarOnHillFqi(spec, TrueRewardFunction(), bad).status().message(),
              HasSubstr("evaluation_initial_states"));
  bad = options;
  bad.action_set = Vector(0);
  EXPECT_EQ(RunCarOnHillFqi(spec, TrueRewardFunction(), bad).status().code(),
            absl::StatusCode::kInvalidArgument);

  auto short_reward = [](ConstMatrixRef s, ConstMatrixRef, ConstMatrixRef)
      -> absl::StatusOr<Vector> { return Vector::Zero(s.rows() - 1); };
  EXPECT_THAT(RunCarOnHillFqi(spec, short_reward, options).status().message(),
              HasSubstr("reward: returned"));
  auto failing = [](ConstMatrixRef, ConstMatrixRef, ConstMatrixRef)
      -> absl::StatusOr<Vector> { return absl::UnavailableError("model gone"); };
  EXPECT_EQ(RunCarOnHillFqi(spec, failing, options).status().code(),
            absl::StatusCode::kUnavailable);
  EXPECT_EQ(RunCarOnHillFqi(spec, nullptr, options).status().code(),
            absl::StatusCode::kInvalidArgument);

  int32_t reports = 0;
  auto cancel = [&reports](const Progress& p) {
    ++reports;
    EXPECT_EQ(p.phase, "fqi");
    return false;
  };
  EXPECT_EQ(RunCarOnHillFqi(spec, TrueRewardFunction(), options, cancel).status().code(),
            absl::StatusCode::kCancelled);
  EXPECT_EQ(reports, 1);
}

}  // namespace
}  // namespace crirl::car_on_hill
