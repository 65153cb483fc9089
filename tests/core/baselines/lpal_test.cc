// LPAL (thesis Alg. 3.2, Syed et al. 2008) on GLPK: optimality with the true
// reward as the feature, occupancy matching with one-hot features, feature
// dominance from an estimated model, simplex vs interior point, infeasible
// flows, and a Taxi smoke test.
#include "core/baselines/lpal.h"

#include <cmath>
#include <cstdint>
#include <iostream>

#include "absl/status/status.h"
#include "core/baselines/maxent_irl.h"
#include "core/baselines/transition_model.h"
#include "core/envs/taxi.h"
#include "core/finite/finite_mdp.h"
#include "gtest/gtest.h"
#include "tests/core/baselines/gridworld.h"
#include "tests/core/baselines/taxi_irl_fixture.h"
#include "tests/support/status_matchers.h"

namespace crirl {
namespace {

using ::crirl::testutil::StatusIs;

double TrueReturn(const FiniteMdp& mdp, const Matrix& policy) {
  auto eval = EvaluatePolicy(mdp, mdp.reward, policy);
  EXPECT_TRUE(eval.ok()) << eval.status();
  return eval.ok() ? eval->expected_return : 0.0;
}

Matrix OptimalPolicy(const FiniteMdp& mdp) {
  auto vi = ValueIteration(mdp, mdp.reward);
  EXPECT_TRUE(vi.ok()) << vi.status();
  return DeterministicPolicyMatrix(vi->greedy, mdp.num_actions);
}

// Exact expected discounted features of `policy` on `mdp`.
Vector ExactFeatureExpectations(const FiniteMdp& mdp, const Matrix& policy, const Matrix& phi) {
  auto d = DiscountedStateOccupancy(mdp, policy);
  EXPECT_TRUE(d.ok()) << d.status();
  Vector mu = Vector::Zero(phi.cols());
  for (int32_t s = 0; s < mdp.num_states; ++s)
    for (int32_t a = 0; a < mdp.num_actions; ++a)
      mu += (*d)(s) * policy(s, a) * phi.row(s * mdp.num_actions + a).transpose();
  return mu;
}

// Syed et al.'s orientation: features the reward increases with. The
// gridworld's reward is about 1 * goal - 0.1 * step.
Matrix GoalAndStepFeatures(const FiniteMdp& mdp) {
  Matrix phi = Matrix::Zero(mdp.num_states * mdp.num_actions, 2);
  const int32_t goal = mdp.num_states - 2;
  for (int32_t s = 0; s < mdp.absorbing_state; ++s)
    for (int32_t a = 0; a < mdp.num_actions; ++a)
      phi(s * mdp.num_actions + a, s == goal ? 0 : 1) = s == goal ? 1.0 : -1.0;
  return phi;
}

TEST(Lpal, TrueRewardFeatureGivesOptimalPolicyWithConsistentOccupancy) {
  const FiniteMdp mdp = gridworld::Make();
  const Matrix expert = OptimalPolicy(mdp);
  const Matrix phi = gridworld::RewardFeature(mdp);
  const double j_expert = TrueReturn(mdp, expert);
  auto lp = SolveLpal(mdp, phi, Vector::Constant(1, j_expert));
  ASSERT_TRUE(lp.ok()) << lp.status();
  const LpalSummary& s = lp->summary;
  std::cout << "margin " << s.margin << " (scale " << s.feature_scale(0) << "), J LPAL "
            << TrueReturn(mdp, lp->policy) << " vs expert " << j_expert << ", " << s.num_variables
            << " variables, " << s.num_nonzeros << " nonzeros\n";
  EXPECT_EQ(s.solver_status, "optimal");
  EXPECT_NEAR(s.margin, 0.0, 1e-9);  // the expert is optimal: nothing beats it
  EXPECT_NEAR(TrueReturn(mdp, lp->policy), j_expert, 1e-9);
  EXPECT_NEAR(lp->feature_expectations(0), j_expert, 1e-9);
  EXPECT_NEAR(s.feature_weights(0), 1.0, 1e-9);
  // x is the occupancy of the policy it defines: d(s) pi(a|s) = x(s, a).
  auto d = DiscountedStateOccupancy(mdp, lp->policy);
  ASSERT_TRUE(d.ok());
  EXPECT_LT((d->asDiagonal() * lp->policy - lp->occupancy).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_EQ(lp->occupancy.row(mdp.absorbing_state).norm(), 0.0);
}

TEST(Lpal, BothSignsOneHotFeaturesReproduceExpertOccupancy) {
  const FiniteMdp mdp = gridworld::Make();
  const Matrix expert = OptimalPolicy(mdp);
  const Matrix phi = gridworld::OneHotPairFeatures(mdp);
  const Vector mu_e = ExactFeatureExpectations(mdp, expert, phi);
  for (LpMethod method : {LpMethod::kSimplex, LpMethod::kInteriorPoint}) {
    LpalOptions options;
    options.signs = LpalFeatureSigns::kBothSigns;
    options.method = method;
    auto lp = SolveLpal(mdp, phi, mu_e, options);
    ASSERT_TRUE(lp.ok()) << lp.status();
    const double mismatch = (lp->feature_expectations - mu_e).cwiseAbs().maxCoeff();
    std::cout << (method == LpMethod::kSimplex ? "simplex" : "interior") << ": margin "
              << lp->summary.margin << ", max |mu(x) - mu_E| " << mismatch << "\n";
    EXPECT_EQ(lp->summary.num_feature_constraints, 2 * phi.cols());
    // Measured: simplex 0 / 1e-16, interior point ~1e-9.
    EXPECT_NEAR(lp->summary.margin, 0.0, 1e-7);
    EXPECT_LT(mismatch, 1e-7);
    EXPECT_NEAR(TrueReturn(mdp, lp->policy), TrueReturn(mdp, expert), 1e-6);
  }
}

TEST(Lpal, EstimatedModelPolicyDominatesExpertFeaturesAndNearlyMatchesReturn) {
  const FiniteMdp mdp = gridworld::Make();
  const Matrix expert = OptimalPolicy(mdp);
  SamplingOptions sampling;
  sampling.num_episodes = 200;
  sampling.horizon = 60;
  sampling.seed = 21;
  auto data = SampleEpisodes(mdp, expert, sampling);
  ASSERT_TRUE(data.ok());
  TransitionModelOptions tm;
  tm.absorbing_state = mdp.absorbing_state;
  auto model = EstimateTransitionModel(*data, mdp.num_states, mdp.num_actions, tm);
  ASSERT_TRUE(model.ok()) << model.status();
  const Matrix phi = GoalAndStepFeatures(mdp);
  auto mu_e = EmpiricalFeatureExpectations(*data, mdp.num_actions, phi);
  ASSERT_TRUE(mu_e.ok());
  auto lp = SolveLpal(model->mdp, phi, *mu_e);
  ASSERT_TRUE(lp.ok()) << lp.status();
  LpalOptions interior;
  interior.method = LpMethod::kInteriorPoint;
  auto lp_ipt = SolveLpal(model->mdp, phi, *mu_e, interior);
  ASSERT_TRUE(lp_ipt.ok()) << lp_ipt.status();
  const LpalSummary& s = lp->summary;
  const double j_expert = TrueReturn(mdp, expert);
  const double j_lpal = TrueReturn(mdp, lp->policy);
  const Vector mu_true = ExactFeatureExpectations(mdp, lp->policy, phi);
  std::cout << "margin " << s.margin << " (interior " << lp_ipt->summary.margin << "), mu_E "
            << mu_e->transpose() << ", mu(x) " << lp->feature_expectations.transpose()
            << ", mu on the true model " << mu_true.transpose() << "\n  weights "
            << s.feature_weights.transpose() << ", J LPAL " << j_lpal << " vs expert "
            << j_expert << ", unreached states " << s.unreached_states << "\n";
  // Every feature at least matched on the model it was solved on.
  for (int i = 0; i < 2; ++i)
    EXPECT_GE(lp->feature_expectations(i), (*mu_e)(i) + s.margin * s.feature_scale(i) - 1e-9);
  // Measured (seed 21): B* = -0.0179 (the step feature: the empirical mu_E is
  // not exactly an occupancy of the estimated model with its empirical mu),
  // mu(x) = (6.50, -3.50) vs mu_E = (0.65, -3.48): the goal feature is pumped
  // through the goal's never-taken actions, which the estimated model makes
  // self-loops. J LPAL 0.3015 = J expert on the true model (every goal action
  // ends the episode there).
  EXPECT_GE(s.margin, -0.05);
  EXPECT_NEAR(lp_ipt->summary.margin, s.margin, 1e-6 * std::max(1.0, std::abs(s.margin)));
  EXPECT_NEAR(s.feature_weights.sum(), 1.0, 1e-9);
  EXPECT_GE(s.feature_weights.minCoeff(), -1e-12);
  EXPECT_GE(j_lpal, j_expert - 0.05);
}

TEST(Lpal, InfeasibleFlowIsFailedPrecondition) {
  FiniteMdp mdp = gridworld::Make();
  mdp.gamma = 1.0;
  mdp.absorbing_state = -1;  // mass can never leave: sum of the flows reads 0 = 1
  for (int32_t a = 0; a < mdp.num_actions; ++a)
    mdp.transitions[16 * mdp.num_actions + a] = {{0, 1.0}};
  mdp.reward.row(16).setZero();
  ASSERT_TRUE(mdp.Validate().ok());
  auto lp = SolveLpal(mdp, gridworld::RewardFeature(mdp), Vector::Zero(1));
  EXPECT_THAT(lp.status(), StatusIs(absl::StatusCode::kFailedPrecondition)) << lp.status();
  EXPECT_EQ(SolveLpal(mdp, Matrix::Zero(3, 1), Vector::Zero(1)).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(Lpal, TaxiPolicyFromEstimatedModelBeatsUniform) {
  const testutil::TaxiIrlData taxi_data = testutil::MakeTaxiIrlData();
  const FiniteMdp& mdp = taxi_data.mdp;
  const Matrix& expert = taxi_data.expert;
  LpalOptions options;
  options.signs = LpalFeatureSigns::kBothSigns;
  auto lp = SolveLpal(taxi_data.model.mdp, taxi_data.phi, taxi_data.mu_e, options);
  ASSERT_TRUE(lp.ok()) << lp.status();
  const double j_uniform =
      TrueReturn(mdp, Matrix::Constant(mdp.num_states, mdp.num_actions, 1.0 / mdp.num_actions));
  const double j_lpal = TrueReturn(mdp, lp->policy);
  std::cout << "Taxi LPAL: margin " << lp->summary.margin << ", unreached states "
            << lp->summary.unreached_states << ", J " << j_lpal << " vs expert "
            << TrueReturn(mdp, expert) << ", uniform " << j_uniform << ", " << lp->summary.seconds
            << " s\n";
  // Measured (seed 5): J 2.456 (196 states never reached by the LP policy
  // get a uniform row), expert 6.327, uniform -382.5.
  EXPECT_GT(j_lpal, 2.0);
  EXPECT_NEAR(lp->summary.margin, 0.0, 1e-9);  // Taxi is deterministic: mu_E is feasible
}

}  // namespace
}  // namespace crirl
