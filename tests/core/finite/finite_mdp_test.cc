#include "core/finite/finite_mdp.h"

#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <random>
#include <vector>

#include <Eigen/LU>

#include "absl/status/status.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/status_matchers.h"

namespace crirl {
namespace {

using ::crirl::testutil::ExpectInvalid;
using ::crirl::testutil::StatusIs;

using ::testing::ElementsAre;
using ::testing::HasSubstr;

// Two states, two actions, deterministic: action 0 stays, action 1 switches.
// R(0, stay) = 0, R(0, switch) = 1, R(1, stay) = 2, R(1, switch) = 0.
// With gamma = 0.9 the optimum stays in state 1 forever and switches from 0:
//   V(1) = 2 / (1 - gamma) = 20,    V(0) = 1 + gamma V(1) = 19,
//   Q(0, stay) = gamma V(0) = 17.1, Q(0, switch) = 19,
//   Q(1, stay) = 2 + gamma V(1) = 20, Q(1, switch) = gamma V(0) = 17.1.
FiniteMdp TwoStateMdp() {
  FiniteMdp mdp{.num_states = 2, .num_actions = 2, .gamma = 0.9};
  mdp.transitions = {{{0, 1.0}}, {{1, 1.0}},   // state 0: stay, switch
                     {{1, 1.0}}, {{0, 1.0}}};  // state 1: stay, switch
  mdp.reward.resize(2, 2);
  mdp.reward << 0.0, 1.0,
                2.0, 0.0;
  mdp.initial = Vector::Constant(2, 0.5);
  return mdp;
}

// Three states, state 2 absorbing. State 0: action 0 ("risky") pays 1 and
// ends the episode with probability 1/2 (else stays); action 1 ("safe") pays
// 0 and moves to state 1. State 1: action 0 pays 3 and ends the episode;
// action 1 pays 0 and goes back to 0. With gamma = 0.9:
//   V(1) = max(3, gamma V(0)),  V(0) = max(1 + gamma/2 V(0), gamma V(1)).
// Guess V(1) = 3: safe gives 2.7, risky alone gives 1 / (1 - 0.45) = 1.818;
// so V(0) = 2.7, and gamma V(0) = 2.43 < 3 confirms V(1) = 3. Hence
//   Q(0, risky) = 1 + 0.45 * 2.7 = 2.215, Q(0, safe) = 2.7,
//   Q(1, end) = 3, Q(1, back) = 2.43, and the absorbing row is 0.
FiniteMdp RiskyMdp(double gamma = 0.9) {
  FiniteMdp mdp{.num_states = 3, .num_actions = 2, .gamma = gamma};
  mdp.transitions = {{{2, 0.5}, {0, 0.5}}, {{1, 1.0}},  // state 0
                     {{2, 1.0}}, {{0, 1.0}},            // state 1
                     {{2, 1.0}}, {{2, 1.0}}};           // absorbing
  mdp.reward.resize(3, 2);
  mdp.reward << 1.0, 0.0,
                3.0, 0.0,
                0.0, 0.0;
  mdp.initial = Vector::Zero(3);
  mdp.initial << 0.75, 0.25, 0.0;
  mdp.absorbing_state = 2;
  return mdp;
}

// A dense random MDP (every transition row has several successors) without
// an absorbing state.
FiniteMdp RandomMdp(int32_t num_states, int32_t num_actions, double gamma,
                    uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  FiniteMdp mdp{.num_states = num_states, .num_actions = num_actions, .gamma = gamma};
  for (int32_t i = 0; i < num_states * num_actions; ++i) {
    std::vector<std::pair<int32_t, double>> row;
    double total = 0.0;
    for (int32_t next = 0; next < num_states; ++next) {
      if (unit(rng) < 0.5) continue;
      const double w = unit(rng) + 0.01;
      row.emplace_back(next, w);
      total += w;
    }
    if (row.empty()) {
      row.emplace_back(i % num_states, 1.0);
      total = 1.0;
    }
    for (auto& [next, p] : row) p /= total;
    mdp.transitions.push_back(row);
  }
  mdp.reward = Matrix::Random(num_states, num_actions);
  mdp.initial = Vector::Constant(num_states, 1.0 / num_states);
  return mdp;
}

// A random stochastic policy with strictly positive entries.
Matrix RandomPolicy(int32_t num_states, int32_t num_actions) {
  Matrix policy = Matrix::Random(num_states, num_actions).array().abs() + 0.1;
  for (int32_t s = 0; s < num_states; ++s) policy.row(s) /= policy.row(s).sum();
  return policy;
}

// Dense P_pi(s, s') = sum_a pi(a|s) P(s'|s, a), for reference solves.
Matrix DensePolicyTransitions(const FiniteMdp& mdp, const Matrix& policy) {
  Matrix p = Matrix::Zero(mdp.num_states, mdp.num_states);
  for (int32_t s = 0; s < mdp.num_states; ++s)
    for (int32_t a = 0; a < mdp.num_actions; ++a)
      for (const auto& [next, prob] : mdp.transitions[s * mdp.num_actions + a])
        p(s, next) += policy(s, a) * prob;
  return p;
}

// The entries of `actual`, row by row, within `tol` of `expected`.
void ExpectEntriesNear(const Matrix& actual, std::initializer_list<double> expected, double tol) {
  ASSERT_EQ(actual.size(), static_cast<Eigen::Index>(expected.size()));
  const double* want = expected.begin();
  for (Eigen::Index i = 0; i < actual.rows(); ++i) {
    for (Eigen::Index j = 0; j < actual.cols(); ++j) {
      EXPECT_NEAR(actual(i, j), *want++, tol) << "entry (" << i << ", " << j << ")";
    }
  }
}

TEST(ValueIteration, MatchesHandComputedTwoStateMdp) {
  const FiniteMdp mdp = TwoStateMdp();
  ASSERT_TRUE(mdp.Validate().ok());
  const absl::StatusOr<ValueIterationResult> vi = ValueIteration(mdp, mdp.reward);
  ASSERT_TRUE(vi.ok()) << vi.status();
  ExpectEntriesNear(vi->v, {19.0, 20.0}, 1e-8);
  ExpectEntriesNear(vi->q, {17.1, 19.0, 20.0, 17.1}, 1e-8);
  EXPECT_THAT(vi->greedy, ElementsAre(1, 0));
  EXPECT_LT(vi->residual, 1e-10);
  EXPECT_GT(vi->iterations, 1);
}

TEST(ValueIteration, MatchesHandComputedAbsorbingMdp) {
  const FiniteMdp mdp = RiskyMdp();
  ASSERT_TRUE(mdp.Validate().ok());
  const absl::StatusOr<ValueIterationResult> vi = ValueIteration(mdp, mdp.reward);
  ASSERT_TRUE(vi.ok()) << vi.status();
  ExpectEntriesNear(vi->v.head(2), {2.7, 3.0}, 1e-9);
  EXPECT_EQ(vi->v(2), 0.0);
  ExpectEntriesNear(vi->q.topRows(2), {2.215, 2.7, 3.0, 2.43}, 1e-9);
  EXPECT_THAT(vi->greedy, ElementsAre(1, 0, 0));
}

TEST(ValueIteration, IgnoresRewardAtAbsorbingState) {
  const FiniteMdp mdp = RiskyMdp();
  Matrix reward = mdp.reward;
  reward.row(2).setConstant(5.0);  // would be worth 50 if it were collected
  const absl::StatusOr<ValueIterationResult> vi = ValueIteration(mdp, reward);
  ASSERT_TRUE(vi.ok()) << vi.status();
  EXPECT_EQ(vi->v(2), 0.0);
  EXPECT_EQ(vi->q(2, 0), 0.0);
  EXPECT_NEAR(vi->v(0), 2.7, 1e-9);
}

// gamma = 1 on RiskyMdp: V(1) = max(3, V(0)), V(0) = max(1 + V(0)/2, V(1)),
// solved by V(0) = V(1) = 3 (risky alone would give 2). Q(1, back) = V(0) = 3
// ties with Q(1, end) = 3 and the lowest index wins.
TEST(ValueIteration, GammaOneConvergesWhenEpisodesTerminate) {
  const FiniteMdp mdp = RiskyMdp(/*gamma=*/1.0);
  ASSERT_TRUE(mdp.Validate().ok());
  const absl::StatusOr<ValueIterationResult> vi = ValueIteration(mdp, mdp.reward);
  ASSERT_TRUE(vi.ok()) << vi.status();
  EXPECT_NEAR(vi->v(0), 3.0, 1e-9);
  EXPECT_NEAR(vi->v(1), 3.0, 1e-9);
  EXPECT_NEAR(vi->q(0, 0), 2.5, 1e-9);
  EXPECT_EQ(vi->greedy[1], 0);
}

TEST(ValueIteration, GammaOneWithRewardingLoopFailsPrecondition) {
  FiniteMdp mdp{.num_states = 1, .num_actions = 1, .gamma = 1.0};
  mdp.transitions = {{{0, 1.0}}};
  mdp.reward = Matrix::Constant(1, 1, 1.0);
  mdp.initial = Vector::Ones(1);
  ValueIterationOptions options;
  options.max_iterations = 1000;
  const absl::StatusOr<ValueIterationResult> vi =
      ValueIteration(mdp, mdp.reward, options);
  EXPECT_THAT(vi.status(), StatusIs(absl::StatusCode::kFailedPrecondition));
  EXPECT_THAT(vi.status().message(), HasSubstr("max_iterations"));
}

TEST(ValueIteration, TooFewIterationsFailsPrecondition) {
  ValueIterationOptions options;
  options.max_iterations = 5;
  const absl::StatusOr<ValueIterationResult> vi =
      ValueIteration(TwoStateMdp(), TwoStateMdp().reward, options);
  EXPECT_THAT(vi.status(), StatusIs(absl::StatusCode::kFailedPrecondition));
}

TEST(ValueIteration, RejectsBadOptionsAndRewardShape) {
  const FiniteMdp mdp = TwoStateMdp();
  ValueIterationOptions options;
  options.tolerance = 0.0;
  absl::Status status = ValueIteration(mdp, mdp.reward, options).status();
  ExpectInvalid(status, "tolerance");

  options = {};
  options.max_iterations = 0;
  status = ValueIteration(mdp, mdp.reward, options).status();
  ExpectInvalid(status, "max_iterations");

  status = ValueIteration(mdp, Matrix::Zero(3, 2)).status();
  ExpectInvalid(status, "reward");

  Matrix nan_reward = mdp.reward;
  nan_reward(1, 0) = std::nan("");
  status = ValueIteration(mdp, nan_reward).status();
  ExpectInvalid(status, "reward(1, 0)");
}

TEST(EvaluatePolicy, GreedyPolicyMatchesValueIteration) {
  for (const FiniteMdp& mdp : {TwoStateMdp(), RiskyMdp(), RandomMdp(8, 3, 0.95, 7)}) {
    const absl::StatusOr<ValueIterationResult> vi = ValueIteration(mdp, mdp.reward);
    ASSERT_TRUE(vi.ok()) << vi.status();
    const Matrix greedy = DeterministicPolicyMatrix(vi->greedy, mdp.num_actions);
    const absl::StatusOr<PolicyEvaluation> eval =
        EvaluatePolicy(mdp, mdp.reward, greedy);
    ASSERT_TRUE(eval.ok()) << eval.status();
    EXPECT_LT((eval->v - vi->v).lpNorm<Eigen::Infinity>(), 1e-8);
    EXPECT_LT((eval->q - vi->q).lpNorm<Eigen::Infinity>(), 1e-8);
    EXPECT_NEAR(eval->expected_return, mdp.initial.dot(vi->v), 1e-8);
  }
}

TEST(EvaluatePolicy, HandComputedTwoStateValues) {
  // Always switching: V(0) = 1 + gamma V(1), V(1) = gamma V(0), so
  // V(0) = 1 / (1 - gamma^2) = 1 / 0.19, V(1) = 0.9 / 0.19.
  const FiniteMdp mdp = TwoStateMdp();
  const absl::StatusOr<PolicyEvaluation> eval =
      EvaluatePolicy(mdp, mdp.reward, DeterministicPolicyMatrix({1, 1}, 2));
  ASSERT_TRUE(eval.ok()) << eval.status();
  EXPECT_NEAR(eval->v(0), 1.0 / 0.19, 1e-12);
  EXPECT_NEAR(eval->v(1), 0.9 / 0.19, 1e-12);
  EXPECT_NEAR(eval->expected_return, 0.5 * 1.9 / 0.19, 1e-12);
}

TEST(EvaluatePolicy, StochasticPolicyMatchesDenseSolve) {
  const FiniteMdp mdp = RandomMdp(10, 4, 0.9, 3);
  ASSERT_TRUE(mdp.Validate().ok());
  const Matrix policy = RandomPolicy(10, 4);
  const absl::StatusOr<PolicyEvaluation> eval =
      EvaluatePolicy(mdp, mdp.reward, policy);
  ASSERT_TRUE(eval.ok()) << eval.status();

  const Matrix p_pi = DensePolicyTransitions(mdp, policy);
  const Vector r_pi = (policy.array() * mdp.reward.array()).rowwise().sum();
  const Vector v = (Matrix::Identity(10, 10) - mdp.gamma * p_pi).partialPivLu().solve(r_pi);
  EXPECT_LT((eval->v - v).lpNorm<Eigen::Infinity>(), 1e-10);
  // Q^pi(s, a) = R(s, a) + gamma sum P V, and V = sum_a pi Q.
  for (int32_t s = 0; s < 10; ++s) {
    for (int32_t a = 0; a < 4; ++a) {
      double expected = mdp.reward(s, a);
      for (const auto& [next, p] : mdp.transitions[s * 4 + a])
        expected += mdp.gamma * p * v(next);
      EXPECT_NEAR(eval->q(s, a), expected, 1e-10);
    }
    EXPECT_NEAR(policy.row(s).dot(eval->q.row(s)), v(s), 1e-10);
  }
  EXPECT_NEAR(eval->expected_return, mdp.initial.dot(v), 1e-10);
}

TEST(EvaluatePolicy, GammaOneTerminatingPolicyIsSolvable) {
  // Risky everywhere with gamma = 1: V(0) = 1 + V(0)/2 = 2, V(1) = 3.
  const FiniteMdp mdp = RiskyMdp(/*gamma=*/1.0);
  const absl::StatusOr<PolicyEvaluation> eval =
      EvaluatePolicy(mdp, mdp.reward, DeterministicPolicyMatrix({0, 0, 0}, 2));
  ASSERT_TRUE(eval.ok()) << eval.status();
  EXPECT_NEAR(eval->v(0), 2.0, 1e-12);
  EXPECT_NEAR(eval->v(1), 3.0, 1e-12);
  EXPECT_EQ(eval->v(2), 0.0);
  EXPECT_NEAR(eval->expected_return, 0.75 * 2.0 + 0.25 * 3.0, 1e-12);
}

TEST(EvaluatePolicy, GammaOneNonTerminatingLoopFailsPrecondition) {
  // Safe/back forever: 0 -> 1 -> 0 never reaches the absorbing state, so
  // I - P_pi is singular.
  const FiniteMdp mdp = RiskyMdp(/*gamma=*/1.0);
  const absl::StatusOr<PolicyEvaluation> eval =
      EvaluatePolicy(mdp, mdp.reward, DeterministicPolicyMatrix({1, 1, 0}, 2));
  EXPECT_THAT(eval.status(), StatusIs(absl::StatusCode::kFailedPrecondition));

  const absl::StatusOr<Vector> d =
      DiscountedStateOccupancy(mdp, DeterministicPolicyMatrix({1, 1, 0}, 2));
  EXPECT_THAT(d.status(), StatusIs(absl::StatusCode::kFailedPrecondition));
}

TEST(EvaluatePolicy, RejectsBadPolicy) {
  const FiniteMdp mdp = TwoStateMdp();
  absl::Status status = EvaluatePolicy(mdp, mdp.reward, Matrix::Constant(3, 2, 0.5)).status();
  ExpectInvalid(status, "policy");

  Matrix policy(2, 2);
  policy << 0.5, 0.5,
            0.5, 0.4;
  status = EvaluatePolicy(mdp, mdp.reward, policy).status();
  ExpectInvalid(status, "policy row 1");
  EXPECT_THAT(status.message(), HasSubstr("0.9"));

  policy << 1.5, -0.5,
            0.5, 0.5;
  status = EvaluatePolicy(mdp, mdp.reward, policy).status();
  ExpectInvalid(status, "policy(0, 0)");

  // An out-of-range action gives a zero row, rejected downstream.
  const Matrix zero_row = DeterministicPolicyMatrix({0, 7}, 2);
  EXPECT_EQ(zero_row.row(1).sum(), 0.0);
  status = EvaluatePolicy(mdp, mdp.reward, zero_row).status();
  EXPECT_THAT(status, StatusIs(absl::StatusCode::kInvalidArgument));
}

TEST(FiniteMdpOccupancy, SumsToEffectiveHorizonWithoutAbsorbingState) {
  const FiniteMdp mdp = RandomMdp(12, 3, 0.95, 11);
  const Matrix policy = RandomPolicy(12, 3);
  const absl::StatusOr<Vector> d = DiscountedStateOccupancy(mdp, policy);
  ASSERT_TRUE(d.ok()) << d.status();
  EXPECT_NEAR(d->sum(), 1.0 / (1.0 - 0.95), 1e-9);
  EXPECT_GE(d->minCoeff(), 0.0);

  // mu^T V^pi = sum_t gamma^t E[r_pi(s_t)] = d^T r_pi.
  const absl::StatusOr<PolicyEvaluation> eval = EvaluatePolicy(mdp, mdp.reward, policy);
  ASSERT_TRUE(eval.ok()) << eval.status();
  const Vector r_pi = (policy.array() * mdp.reward.array()).rowwise().sum();
  EXPECT_NEAR(eval->expected_return, d->dot(r_pi), 1e-10);

  // And d matches a dense solve of (I - gamma P_pi^T) d = mu.
  const Matrix p_pi = DensePolicyTransitions(mdp, policy);
  const Vector dense =
      (Matrix::Identity(12, 12) - mdp.gamma * p_pi.transpose()).partialPivLu().solve(mdp.initial);
  EXPECT_LT((*d - dense).lpNorm<Eigen::Infinity>(), 1e-10);
}

TEST(FiniteMdpOccupancy, HandComputedWithAbsorbingState) {
  // Risky everywhere, gamma = 0.9: d(1) = mu(1) = 0.25 (state 1 is never
  // re-entered); d(0) = mu(0) + 0.45 d(0), so d(0) = 0.75 / 0.55. The
  // absorbing state is never counted.
  const FiniteMdp mdp = RiskyMdp();
  const Matrix policy = DeterministicPolicyMatrix({0, 0, 0}, 2);
  const absl::StatusOr<Vector> d = DiscountedStateOccupancy(mdp, policy);
  ASSERT_TRUE(d.ok()) << d.status();
  EXPECT_NEAR((*d)(0), 0.75 / 0.55, 1e-12);
  EXPECT_NEAR((*d)(1), 0.25, 1e-12);
  EXPECT_EQ((*d)(2), 0.0);

  const Matrix mixed = RandomPolicy(3, 2);
  const absl::StatusOr<Vector> d_mixed = DiscountedStateOccupancy(mdp, mixed);
  const absl::StatusOr<PolicyEvaluation> eval = EvaluatePolicy(mdp, mdp.reward, mixed);
  ASSERT_TRUE(d_mixed.ok() && eval.ok());
  const Vector r_pi = (mixed.array() * mdp.reward.array()).rowwise().sum();
  EXPECT_NEAR(eval->expected_return, d_mixed->dot(r_pi), 1e-12);
}

TEST(FiniteMdpDeterministicPolicy, IsOneHot) {
  const Matrix policy = DeterministicPolicyMatrix({2, 0, 1}, 3);
  Matrix expected(3, 3);
  expected << 0, 0, 1,
              1, 0, 0,
              0, 1, 0;
  EXPECT_EQ(policy, expected);
}

// Validate: one test per field, each asserting the code and the field name.
absl::Status ValidateAfter(void (*mutate)(FiniteMdp&)) {
  FiniteMdp mdp = RiskyMdp();
  mutate(mdp);
  return mdp.Validate();
}

TEST(FiniteMdpValidate, AcceptsWellFormedMdps) {
  EXPECT_TRUE(TwoStateMdp().Validate().ok());
  EXPECT_TRUE(RiskyMdp().Validate().ok());
  EXPECT_TRUE(RiskyMdp(1.0).Validate().ok());
}

TEST(FiniteMdpValidate, RejectsProbabilitiesNotSummingToOne) {
  const absl::Status status =
      ValidateAfter([](FiniteMdp& m) { m.transitions[0][0].second = 0.4; });
  ExpectInvalid(status, "transitions[0]: probabilities sum to 0.9, not 1");
}

TEST(FiniteMdpValidate, RejectsEmptyTransitionRow) {
  const absl::Status status = ValidateAfter([](FiniteMdp& m) { m.transitions[3].clear(); });
  ExpectInvalid(status, "transitions[3]: probabilities sum to 0");
}

TEST(FiniteMdpValidate, RejectsNegativeProbability) {
  const absl::Status status = ValidateAfter([](FiniteMdp& m) {
    m.transitions[1] = {{1, 1.5}, {0, -0.5}};
  });
  ExpectInvalid(status, "transitions[1][0]");
}

TEST(FiniteMdpValidate, RejectsNextStateOutOfRange) {
  const absl::Status status =
      ValidateAfter([](FiniteMdp& m) { m.transitions[2][0].first = 3; });
  ExpectInvalid(status, "transitions[2][0]: next state 3");
}

TEST(FiniteMdpValidate, RejectsWrongSizes) {
  absl::Status status = ValidateAfter([](FiniteMdp& m) { m.transitions.pop_back(); });
  ExpectInvalid(status, "transitions: has 5 entries");

  status = ValidateAfter([](FiniteMdp& m) { m.reward = Matrix::Zero(3, 3); });
  ExpectInvalid(status, "reward: has shape 3x3");

  status = ValidateAfter([](FiniteMdp& m) { m.initial = Vector::Constant(2, 0.5); });
  ExpectInvalid(status, "initial: has size 2");

  status = ValidateAfter([](FiniteMdp& m) { m.num_states = 0; });
  ExpectInvalid(status, "num_states");

  status = ValidateAfter([](FiniteMdp& m) { m.num_actions = -1; });
  ExpectInvalid(status, "num_actions");
}

TEST(FiniteMdpValidate, RejectsBadGamma) {
  for (double gamma : {0.0, -0.5, 1.5, std::nan("")}) {
    FiniteMdp mdp = RiskyMdp();
    mdp.gamma = gamma;
    const absl::Status status = mdp.Validate();
    EXPECT_THAT(status, StatusIs(absl::StatusCode::kInvalidArgument)) << gamma;
    EXPECT_THAT(status.message(), HasSubstr("gamma"));
  }
}

TEST(FiniteMdpValidate, RejectsInitialNotADistribution) {
  absl::Status status = ValidateAfter([](FiniteMdp& m) { m.initial << 0.5, 0.25, 0.0; });
  ExpectInvalid(status, "initial: probabilities sum to 0.75");

  status = ValidateAfter([](FiniteMdp& m) { m.initial << 1.5, -0.5, 0.0; });
  ExpectInvalid(status, "initial[0]");
}

TEST(FiniteMdpValidate, RejectsNonFiniteReward) {
  const absl::Status status =
      ValidateAfter([](FiniteMdp& m) { m.reward(1, 1) = INFINITY; });
  ExpectInvalid(status, "reward(1, 1)");
}

TEST(FiniteMdpValidate, RejectsAbsorbingStateThatIsNotAbsorbing) {
  absl::Status status =
      ValidateAfter([](FiniteMdp& m) { m.transitions[5] = {{2, 0.5}, {0, 0.5}}; });
  ExpectInvalid(status, "transitions[5][1]: the absorbing state 2");

  status = ValidateAfter([](FiniteMdp& m) { m.reward(2, 1) = 1.0; });
  ExpectInvalid(status, "reward(2, 1)");

  status = ValidateAfter([](FiniteMdp& m) { m.absorbing_state = 3; });
  ExpectInvalid(status, "absorbing_state");
}

bool SameEpisodes(const FiniteDataset& a, const FiniteDataset& b) {
  if (a.episodes.size() != b.episodes.size()) return false;
  for (size_t i = 0; i < a.episodes.size(); ++i) {
    const Episode& x = a.episodes[i];
    const Episode& y = b.episodes[i];
    if (x.terminated != y.terminated || x.steps.size() != y.steps.size()) return false;
    for (size_t t = 0; t < x.steps.size(); ++t) {
      if (x.steps[t].state != y.steps[t].state ||
          x.steps[t].action != y.steps[t].action ||
          x.steps[t].reward != y.steps[t].reward)
        return false;
    }
  }
  return true;
}

TEST(SampleEpisodes, ReproducibleWithSeedAndDifferentWithAnother) {
  const FiniteMdp mdp = RandomMdp(6, 3, 0.9, 5);
  const Matrix policy = RandomPolicy(6, 3);
  SamplingOptions options;
  options.num_episodes = 20;
  options.horizon = 30;
  options.seed = 42;
  const absl::StatusOr<FiniteDataset> a = SampleEpisodes(mdp, policy, options);
  const absl::StatusOr<FiniteDataset> b = SampleEpisodes(mdp, policy, options);
  options.seed = 43;
  const absl::StatusOr<FiniteDataset> c = SampleEpisodes(mdp, policy, options);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  EXPECT_TRUE(SameEpisodes(*a, *b));
  EXPECT_FALSE(SameEpisodes(*a, *c));
  EXPECT_EQ(a->num_states, 6);
  EXPECT_EQ(a->num_actions, 3);
  EXPECT_EQ(a->gamma, 0.9);
  EXPECT_TRUE(ValidateDataset(*a).ok());
  EXPECT_TRUE(a->HasRewards());
}

TEST(SampleEpisodes, RespectsHorizonWithoutAbsorbingState) {
  const FiniteMdp mdp = TwoStateMdp();
  SamplingOptions options;
  options.num_episodes = 7;
  options.horizon = 13;
  const absl::StatusOr<FiniteDataset> data =
      SampleEpisodes(mdp, Matrix::Constant(2, 2, 0.5), options);
  ASSERT_TRUE(data.ok()) << data.status();
  ASSERT_EQ(data->episodes.size(), 7u);
  EXPECT_EQ(data->NumSteps(), 7 * 13);
  for (const Episode& e : data->episodes) {
    EXPECT_FALSE(e.terminated);
    ASSERT_EQ(e.steps.size(), 13u);
    for (size_t t = 0; t < e.steps.size(); ++t) {
      const Step& step = e.steps[t];
      EXPECT_EQ(step.reward, mdp.reward(step.state, step.action));
      // Deterministic dynamics: stay keeps the state, switch flips it.
      if (t + 1 < e.steps.size()) {
        const int32_t expected_next = step.action == 0 ? step.state : 1 - step.state;
        EXPECT_EQ(e.steps[t + 1].state, expected_next);
      }
    }
  }
}

TEST(SampleEpisodes, TerminatesOnAbsorbingState) {
  // From state 1, action 0 ends the episode; from 0, safe moves to 1.
  FiniteMdp mdp = RiskyMdp();
  const Matrix policy = DeterministicPolicyMatrix({1, 0, 0}, 2);
  SamplingOptions options;
  options.num_episodes = 50;
  options.horizon = 10;
  const absl::StatusOr<FiniteDataset> data = SampleEpisodes(mdp, policy, options);
  ASSERT_TRUE(data.ok()) << data.status();
  int32_t from_zero = 0;
  for (const Episode& e : data->episodes) {
    EXPECT_TRUE(e.terminated);
    if (e.steps.front().state == 0) {
      ++from_zero;
      ASSERT_EQ(e.steps.size(), 2u);
      EXPECT_EQ(e.steps[0].action, 1);
      EXPECT_EQ(e.steps[0].reward, 0.0);
      EXPECT_EQ(e.steps[1].state, 1);
    } else {
      ASSERT_EQ(e.steps.size(), 1u);
      EXPECT_EQ(e.steps[0].state, 1);
    }
    EXPECT_EQ(e.steps.back().action, 0);
    EXPECT_EQ(e.steps.back().reward, 3.0);
    for (const Step& s : e.steps) EXPECT_NE(s.state, 2);  // never recorded
  }
  // mu(0) = 0.75; 50 episodes: standard error sqrt(0.75 * 0.25 / 50) = 0.061.
  EXPECT_NEAR(from_zero / 50.0, 0.75, 4 * 0.061);
}

// Episodes of RiskyMdp() under the policy that is risky (action 0)
// everywhere, the default seed.
absl::StatusOr<FiniteDataset> SampleAlwaysRisky(int32_t num_episodes, int32_t horizon) {
  SamplingOptions options;
  options.num_episodes = num_episodes;
  options.horizon = horizon;
  return SampleEpisodes(RiskyMdp(), DeterministicPolicyMatrix({0, 0, 0}, 2), options);
}

TEST(SampleEpisodes, HorizonTruncatesBeforeTermination) {
  // Risky at 0 forever with horizon 1: episodes from 0 are truncated unless
  // the first coin ends them.
  const absl::StatusOr<FiniteDataset> data = SampleAlwaysRisky(/*num_episodes=*/200, /*horizon=*/1);
  ASSERT_TRUE(data.ok()) << data.status();
  int32_t terminated = 0;
  for (const Episode& e : data->episodes) {
    EXPECT_EQ(e.steps.size(), 1u);
    terminated += e.terminated ? 1 : 0;
  }
  // P(terminated) = 0.75 * 0.5 + 0.25 = 0.625; SE = sqrt(.625 * .375 / 200).
  EXPECT_NEAR(terminated / 200.0, 0.625, 4 * std::sqrt(0.625 * 0.375 / 200));
  EXPECT_GT(terminated, 0);
  EXPECT_LT(terminated, 200);
}

TEST(SampleEpisodes, ActionFrequenciesMatchPolicy) {
  FiniteMdp mdp{.num_states = 1, .num_actions = 3, .gamma = 0.9};
  mdp.transitions = {{{0, 1.0}}, {{0, 1.0}}, {{0, 1.0}}};
  mdp.reward = Matrix::Zero(1, 3);
  mdp.initial = Vector::Ones(1);
  Matrix policy(1, 3);
  policy << 0.2, 0.5, 0.3;
  SamplingOptions options;
  options.num_episodes = 200;
  options.horizon = 100;
  options.seed = 2024;
  const absl::StatusOr<FiniteDataset> data = SampleEpisodes(mdp, policy, options);
  ASSERT_TRUE(data.ok()) << data.status();
  Vector counts = Vector::Zero(3);
  for (const Episode& e : data->episodes)
    for (const Step& s : e.steps) counts(s.action) += 1.0;
  const double n = 200.0 * 100.0;
  ASSERT_EQ(counts.sum(), n);
  for (int32_t a = 0; a < 3; ++a) {
    const double p = policy(0, a);
    const double standard_error = std::sqrt(p * (1 - p) / n);
    EXPECT_NEAR(counts(a) / n, p, 4 * standard_error) << "action " << a;
  }
}

TEST(SampleEpisodes, TransitionFrequenciesMatchModel) {
  // Risky at 0: half the steps from 0 end the episode.
  const absl::StatusOr<FiniteDataset> data =
      SampleAlwaysRisky(/*num_episodes=*/2000, /*horizon=*/100);
  ASSERT_TRUE(data.ok()) << data.status();
  double steps_from_zero = 0, ends_from_zero = 0;
  for (const Episode& e : data->episodes) {
    for (const Step& s : e.steps) steps_from_zero += s.state == 0 ? 1 : 0;
    if (e.steps.back().state == 0 && e.terminated) ends_from_zero += 1;
  }
  const double p = ends_from_zero / steps_from_zero;
  EXPECT_NEAR(p, 0.5, 4 * std::sqrt(0.25 / steps_from_zero));
}

TEST(SampleEpisodes, RejectsBadOptionsAndStartInAbsorbingState) {
  const FiniteMdp mdp = RiskyMdp();
  const Matrix policy = DeterministicPolicyMatrix({0, 0, 0}, 2);
  SamplingOptions options;
  options.horizon = 0;
  absl::Status status = SampleEpisodes(mdp, policy, options).status();
  ExpectInvalid(status, "horizon");

  options = {};
  options.num_episodes = 0;
  status = SampleEpisodes(mdp, policy, options).status();
  ExpectInvalid(status, "num_episodes");

  FiniteMdp starts_absorbed = mdp;
  starts_absorbed.initial << 0.5, 0.0, 0.5;
  status = SampleEpisodes(starts_absorbed, policy, {}).status();
  ExpectInvalid(status, "initial[2]");

  status = SampleEpisodes(mdp, Matrix::Constant(3, 2, 0.4), {}).status();
  ExpectInvalid(status, "policy row 0");
}

}  // namespace
}  // namespace crirl
