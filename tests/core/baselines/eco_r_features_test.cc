// The thesis 5.2.1 comparison on Taxi: model-free ECO-R features, extended by
// zero outside D, fed to ME-IRL on the model estimated from the same expert
// trajectories. (LPAL on the same 360 dense features fails inside GLPK, see
// core/baselines/lpal.h.)
#include <cstdint>
#include <iostream>

#include "absl/status/status.h"
#include "core/baselines/maxent_irl.h"
#include "core/baselines/pair_features.h"
#include "core/baselines/transition_model.h"
#include "core/envs/taxi.h"
#include "core/envs/taxi_expert.h"
#include "core/finite/boltzmann_policy.h"
#include "core/finite/finite_mdp.h"
#include "core/finite/visited_pairs.h"
#include "core/steps/eco_q.h"
#include "core/steps/eco_r.h"
#include "core/steps/policy_hessian.h"
#include "gtest/gtest.h"
#include "tests/support/expert_data.h"

namespace crirl {
namespace {

TEST(PairFeatures, ExtendsByZeroOutsideVisitedPairs) {
  FiniteDataset data;
  data.num_states = 3;
  data.num_actions = 2;
  Episode e;
  e.steps = {{0, 1}, {2, 0}};
  data.episodes.push_back(e);
  const VisitedPairs pairs = VisitedPairs::FromDataset(data);
  Matrix psi(2, 2);
  psi << 1, 2, 3, 4;  // rows in D's (state, action) order: (0, 1), (2, 0)
  auto full = ExtendPairFeatures(pairs, psi, 3, 2);
  ASSERT_TRUE(full.ok()) << full.status();
  Matrix expected = Matrix::Zero(6, 2);
  expected.row(1) << 1, 2;
  expected.row(4) << 3, 4;
  EXPECT_EQ(*full, expected);
  EXPECT_EQ(ExtendPairFeatures(pairs, psi, 2, 2).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ExtendPairFeatures(pairs, Matrix::Zero(3, 1), 3, 2).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(EcoRFeatures, TaxiMaxEntOnModelFreeEcoRGreedyRewardBeatsUniform) {
  auto sampled = testutil::SampleTaxiExpert(0.0, /*num_episodes=*/100, /*seed=*/8);
  ASSERT_TRUE(sampled.ok()) << sampled.status();
  const taxi::Expert& expert = sampled->expert;
  const FiniteMdp& mdp = expert.mdp;
  const FiniteDataset& data = sampled->data;
  // Alg. 4.1 steps 1-5 with the expert's own theta.
  auto policy = BoltzmannPolicy::Create(expert.features, taxi::kNumActions, 0.0);
  ASSERT_TRUE(policy.ok());
  const VisitedPairs pairs = VisitedPairs::FromDataset(data);
  const Matrix pi = policy->ProbabilityTable(expert.theta);
  const Vector delta = EstimateOccupancy(pairs, data, OccupancyEstimator::kStateTimesPolicy, pi);
  const ScoreMatrix scores = ComputeScores(*policy, expert.theta, pairs);
  auto eco_q = ComputeEcoQ(scores.scores, delta, 0);
  ASSERT_TRUE(eco_q.ok()) << eco_q.status();
  auto eco_r = ComputeEcoR(ModelFreeShapingOperator(pairs, pi), eco_q->phi);
  ASSERT_TRUE(eco_r.ok()) << eco_r.status();
  auto phi = ExtendPairFeatures(pairs, eco_r->psi, mdp.num_states, mdp.num_actions);
  ASSERT_TRUE(phi.ok()) << phi.status();

  TransitionModelOptions tm;
  tm.absorbing_state = taxi::kAbsorbingState;
  auto model = EstimateTransitionModel(data, mdp.num_states, mdp.num_actions, tm);
  ASSERT_TRUE(model.ok()) << model.status();
  auto mu_e = EmpiricalFeatureExpectations(data, mdp.num_actions, *phi);
  ASSERT_TRUE(mu_e.ok());

  auto irl = SolveMaxEntIrl(model->mdp, *phi, *mu_e);
  ASSERT_TRUE(irl.ok()) << irl.status();
  auto ret = [&](const Matrix& policy_table) {
    auto eval = EvaluatePolicy(mdp, mdp.reward, policy_table);
    EXPECT_TRUE(eval.ok()) << eval.status();
    return eval.ok() ? eval->expected_return : 0.0;
  };
  auto vi = ValueIteration(mdp, irl->reward);
  ASSERT_TRUE(vi.ok());
  const double j_uniform =
      ret(Matrix::Constant(mdp.num_states, mdp.num_actions, 1.0 / mdp.num_actions));
  const double j_irl_greedy = ret(DeterministicPolicyMatrix(vi->greedy, mdp.num_actions));
  const double j_irl_soft = ret(irl->policy);
  std::cout << "ECO-R p = " << eco_r->psi.cols() << " over |D| = " << pairs.size()
            << "\n  ME-IRL: " << irl->summary.iterations << " iterations ("
            << irl->summary.stop_reason << ", |grad| " << irl->summary.gradient_norm
            << "), greedy J " << j_irl_greedy << ", soft J "
            << j_irl_soft << " (" << irl->summary.seconds << " s)\n  expert "
            << expert.expert_return << ", uniform " << j_uniform << "\n";
  // Measured (seed 8): 143 iterations, stopped by round-off ("line search
  // failed", |grad| printed above); greedy J on r_w -100 (fitted expert -88,
  // uniform -382), soft policy on the estimated model -409: the soft policy
  // wanders where the deterministic expert's data give no transitions
  // (thesis 5.2.1: ME-IRL does poorly at eps = 0 with the estimated model).
  EXPECT_GT(irl->summary.objective, irl->summary.initial_objective);
  EXPECT_GT(j_irl_greedy, j_uniform + 200.0);
  EXPECT_LT(j_irl_greedy, expert.expert_return + 1.0);
}

}  // namespace
}  // namespace crirl
