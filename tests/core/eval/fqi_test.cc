#include "core/eval/fqi.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "absl/status/status.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/status_matchers.h"

namespace crirl {
namespace {

using ::crirl::testutil::StatusIs;

using ::testing::HasSubstr;

// A chain of cells 0..9 with a continuous coordinate: cell c is the interval
// [c - 0.3, c + 0.3]. Action +1 moves one cell right, -1 one cell left.
// Leaving on the right (from cell 9 with +1) pays +1, leaving on the left
// (from cell 0 with -1) pays -1; both are terminal; every other step pays 0.
// With discount g the optimal values are
//   Q*(c, +1) = g^(9 - c),   Q*(c, -1) = -1 for c = 0, g^(11 - c) otherwise,
// and Q_n = Q* once n exceeds the longest optimal path (10 steps).
constexpr int32_t kCells = 10;
constexpr double kGamma = 0.9;

double OptimalQ(int32_t cell, double action) {
  if (action > 0) return std::pow(kGamma, kCells - 1 - cell);
  return cell == 0 ? -1.0 : std::pow(kGamma, kCells + 1 - cell);
}

FqiTransitions ChainTransitions(int32_t samples_per_pair, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> jitter(-0.3, 0.3);
  const int64_t n = int64_t{kCells} * 2 * samples_per_pair;
  FqiTransitions t;
  t.states.resize(n, 1);
  t.next_states.resize(n, 1);
  t.actions.resize(n);
  t.rewards.resize(n);
  t.terminal.resize(n);
  int64_t i = 0;
  for (int32_t c = 0; c < kCells; ++c) {
    for (const double a : {-1.0, 1.0}) {
      for (int32_t k = 0; k < samples_per_pair; ++k, ++i) {
        const int32_t next = c + static_cast<int32_t>(a);
        t.states(i, 0) = c + jitter(rng);
        t.actions(i) = a;
        t.next_states(i, 0) = next + jitter(rng);
        t.terminal[i] = next < 0 || next >= kCells;
        t.rewards(i) = next >= kCells ? 1.0 : (next < 0 ? -1.0 : 0.0);
      }
    }
  }
  return t;
}

FqiOptions ChainOptions() {
  FqiOptions options;
  options.gamma = kGamma;
  options.iterations = 15;
  options.trees.num_trees = 20;
  return options;
}

const Vector kChainActions = (Vector(2) << -1.0, 1.0).finished();

TEST(Fqi, RecoversTheOptimalQOnAContinuousChain) {
  const FqiTransitions transitions = ChainTransitions(20, 1);
  auto result = FittedQIteration(transitions, kChainActions, ChainOptions());
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_EQ(result->iterations.size(), 15u);
  auto policy = GreedyPolicy::Create(&result->q, 1, kChainActions);
  ASSERT_TRUE(policy.ok()) << policy.status();

  // Fresh test points across each cell.
  Matrix states(kCells * 7, 1);
  for (int32_t c = 0; c < kCells; ++c)
    for (int32_t k = 0; k < 7; ++k) states(c * 7 + k, 0) = c - 0.3 + 0.1 * k;
  const Matrix q = policy->QValues(states);
  const Vector greedy = policy->Actions(states);
  double worst = 0.0, total = 0.0;
  for (Eigen::Index i = 0; i < states.rows(); ++i) {
    const int32_t cell = static_cast<int32_t>(std::lround(states(i, 0)));
    const double e_left = std::abs(q(i, 0) - OptimalQ(cell, -1.0));
    const double e_right = std::abs(q(i, 1) - OptimalQ(cell, 1.0));
    worst = std::max({worst, e_left, e_right});
    total += e_left + e_right;
    EXPECT_EQ(greedy(i), 1.0) << "at " << states(i, 0);
    const double s[1] = {states(i, 0)};
    EXPECT_EQ(policy->Action(s), greedy(i));
  }
  // Leaves that straddle two cells (nodes under min_samples_split = 5 are
  // not split) blur Q across cell boundaries; the error is largest where Q*
  // jumps most, Q*(0, -1) = -1 next to Q*(1, -1) = 0.35, at the edge of
  // cell 0's support. Measured: max |Q_15 - Q*| = 0.254 (at s = 0.3, a = -1),
  // mean 0.0082 over the 140 (state, action) test pairs.
  const double mean = total / (2.0 * states.rows());
  std::printf("chain: max |Q - Q*| = %.4f, mean %.4f, sup change at 9: %.3g, at 15: %.3g\n",
              worst, mean, result->iterations[8].max_change,
              result->iterations.back().max_change);
  EXPECT_LT(worst, 0.35);
  EXPECT_LT(mean, 0.012);
}

TEST(Fqi, EachIterationIsOneMoreBellmanBackup) {
  // Q_n(c, a) is the n-step optimal value: after n iterations the +1 has
  // propagated n - 1 cells left of cell 9. Checked through the callback.
  const FqiTransitions transitions = ChainTransitions(20, 2);
  std::vector<double> q_at_cell5_right;
  auto result = FittedQIteration(
      transitions, kChainActions, ChainOptions(),
      [&](int32_t iteration, const ExtraTreesRegressor& q) {
        const double input[2] = {5.0, 1.0};
        q_at_cell5_right.push_back(q.PredictOne(input));
        EXPECT_EQ(static_cast<size_t>(iteration), q_at_cell5_right.size());
        return absl::OkStatus();
      });
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_EQ(q_at_cell5_right.size(), 15u);
  // From cell 5, +1 is reached after 5 steps: Q_n = 0 for n <= 4, g^4
  // after. Measured: max deviation 0.087 (n = 4, where cell 4's fresh g^4
  // target leaks in through straddling leaves), and Q_1..Q_3 exactly 0
  // (no non-zero target within reach).
  double worst = 0.0;
  for (int32_t n = 1; n <= 15; ++n) {
    const double expected = n <= 4 ? 0.0 : std::pow(kGamma, 4);
    worst = std::max(worst, std::abs(q_at_cell5_right[n - 1] - expected));
    if (n <= 3) EXPECT_EQ(q_at_cell5_right[n - 1], 0.0) << n;
  }
  std::printf("cell 5, +1: max |Q_n - Q*_n| = %.4f\n", worst);
  EXPECT_LT(worst, 0.12);
  EXPECT_DOUBLE_EQ(result->iterations[0].mean_target, 0.0);  // +1 and -1 balance
}

TEST(Fqi, CallbackErrorStopsIteration) {
  int32_t calls = 0;
  auto result = FittedQIteration(
      ChainTransitions(5, 3), kChainActions, ChainOptions(),
      [&](int32_t iteration, const ExtraTreesRegressor&) {
        ++calls;
        return iteration == 3 ? absl::CancelledError("stop") : absl::OkStatus();
      });
  EXPECT_THAT(result.status(), StatusIs(absl::StatusCode::kCancelled));
  EXPECT_EQ(calls, 3);
}

TEST(Fqi, DeterministicGivenTheSeed) {
  const FqiTransitions transitions = ChainTransitions(5, 4);
  FqiOptions options = ChainOptions();
  options.iterations = 3;
  auto a = FittedQIteration(transitions, kChainActions, options);
  auto b = FittedQIteration(transitions, kChainActions, options);
  ASSERT_TRUE(a.ok() && b.ok());
  const Matrix x = transitions.states;
  Matrix inputs(x.rows(), 2);
  inputs << x, transitions.actions;
  EXPECT_EQ(a->q.Predict(inputs), b->q.Predict(inputs));
}

TEST(Fqi, GreedyTiesGoToTheFirstAction) {
  // Constant rewards, no bootstrap: Q is the same for both actions.
  FqiTransitions t = ChainTransitions(5, 5);
  t.rewards.setConstant(0.5);
  FqiOptions options = ChainOptions();
  options.iterations = 1;
  auto result = FittedQIteration(t, kChainActions, options);
  ASSERT_TRUE(result.ok());
  auto policy = GreedyPolicy::Create(&result->q, 1, kChainActions);
  ASSERT_TRUE(policy.ok());
  EXPECT_EQ(policy->Actions(t.states), Vector::Constant(t.states.rows(), -1.0));
  const double s[1] = {4.0};
  EXPECT_EQ(policy->Action(s), -1.0);
}

TEST(Fqi, RejectsBadInput) {
  const FqiTransitions good = ChainTransitions(3, 6);
  FqiOptions options = ChainOptions();
  options.iterations = 0;
  EXPECT_THAT(FittedQIteration(good, kChainActions, options).status().message(),
              HasSubstr("iterations"));
  options = ChainOptions();
  options.gamma = 1.5;
  EXPECT_THAT(FittedQIteration(good, kChainActions, options).status().message(),
              HasSubstr("gamma"));
  options = ChainOptions();
  options.trees.num_candidate_attributes = 3;
  EXPECT_THAT(FittedQIteration(good, kChainActions, options).status().message(),
              HasSubstr("num_candidate_attributes"));
  EXPECT_EQ(FittedQIteration(good, Vector(0), ChainOptions()).status().code(),
            absl::StatusCode::kInvalidArgument);
  FqiTransitions bad = good;
  bad.terminal.pop_back();
  EXPECT_THAT(FittedQIteration(bad, kChainActions).status().message(),
              HasSubstr("terminal"));
  bad = good;
  bad.next_states.resize(good.num_samples(), 2);
  EXPECT_THAT(FittedQIteration(bad, kChainActions).status().message(),
              HasSubstr("next_states"));
  bad = good;
  bad.rewards(0) = INFINITY;
  EXPECT_THAT(FittedQIteration(bad, kChainActions).status().message(),
              HasSubstr("rewards"));
  auto result = FittedQIteration(good, kChainActions, ChainOptions());
  ASSERT_TRUE(result.ok());
  EXPECT_EQ(GreedyPolicy::Create(&result->q, 2, kChainActions).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(GreedyPolicy::Create(nullptr, 1, kChainActions).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace crirl
