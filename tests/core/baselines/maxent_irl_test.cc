// Discounted Maximum Entropy IRL (thesis 3.4.1): the dual objective's gradient
// against finite differences, the soft Bellman equation, recovery on the
// gridworld from the estimated model, and a Taxi smoke test.
#include "core/baselines/maxent_irl.h"

#include <cmath>
#include <cstdint>
#include <iostream>
#include <random>

#include "absl/status/status.h"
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

Matrix RandomMatrix(int64_t rows, int64_t cols, uint64_t seed) {
  std::mt19937_64 rng(seed);
  Matrix m(rows, cols);
  for (int64_t i = 0; i < rows; ++i)
    for (int64_t j = 0; j < cols; ++j) m(i, j) = static_cast<double>(rng() >> 11) * 0x1.0p-53 - 0.5;
  return m;
}

double TrueReturn(const FiniteMdp& mdp, const Matrix& policy) {
  auto eval = EvaluatePolicy(mdp, mdp.reward, policy);
  EXPECT_TRUE(eval.ok()) << eval.status();
  return eval.ok() ? eval->expected_return : 0.0;
}

// Return of the greedy policy of `reward` planned on the true model.
double GreedyReturn(const FiniteMdp& mdp, const Matrix& reward) {
  auto vi = ValueIteration(mdp, reward);
  EXPECT_TRUE(vi.ok()) << vi.status();
  if (!vi.ok()) return 0.0;
  return TrueReturn(mdp, DeterministicPolicyMatrix(vi->greedy, mdp.num_actions));
}

TEST(MaxEntIrl, SoftValueIterationSolvesSoftBellmanEquation) {
  const FiniteMdp mdp = gridworld::Make();
  auto soft = SoftValueIteration(mdp, mdp.reward);
  ASSERT_TRUE(soft.ok()) << soft.status();
  double worst = 0.0;
  for (int32_t s = 0; s < mdp.num_states - 1; ++s) {
    double z = 0.0;
    for (int32_t a = 0; a < mdp.num_actions; ++a) {
      double ev = 0.0;
      for (const auto& [sp, p] : mdp.transitions[s * mdp.num_actions + a]) ev += p * soft->v(sp);
      const double q = mdp.reward(s, a) + mdp.gamma * ev;
      z += std::exp(q);
      worst = std::max(worst, std::abs(std::exp(q - soft->v(s)) - soft->policy(s, a)));
    }
    worst = std::max(worst, std::abs(std::log(z) - soft->v(s)));
  }
  // The stopping rule bounds |V - V*| by tolerance * max|V| * gamma / (1 - gamma).
  EXPECT_LT(worst, 1e-9);
  EXPECT_EQ(soft->v(mdp.absorbing_state), 0.0);
}

TEST(MaxEntIrl, ObjectiveGradientMatchesFiniteDifferences) {
  const FiniteMdp mdp = gridworld::Make();
  const Matrix phi = RandomMatrix(mdp.num_states * mdp.num_actions, 6, 3);
  const Vector mu_e = RandomMatrix(6, 1, 4).col(0);
  const Vector w = 2.0 * RandomMatrix(6, 1, 5).col(0);
  SoftValueIterationOptions vi;
  vi.tolerance = 1e-14;
  const double l2 = 0.3;
  auto at = EvaluateMaxEntObjective(mdp, phi, mu_e, w, l2, vi);
  ASSERT_TRUE(at.ok()) << at.status();
  const double h = 1e-5;
  double worst = 0.0;
  for (int i = 0; i < 6; ++i) {
    Vector wp = w, wm = w;
    wp(i) += h;
    wm(i) -= h;
    auto fp = EvaluateMaxEntObjective(mdp, phi, mu_e, wp, l2, vi);
    auto fm = EvaluateMaxEntObjective(mdp, phi, mu_e, wm, l2, vi);
    ASSERT_TRUE(fp.ok() && fm.ok());
    const double fd = (fp->value - fm->value) / (2 * h);
    worst = std::max(worst, std::abs(fd - at->gradient(i)) / std::max(1.0, std::abs(fd)));
  }
  std::cout << "max relative FD error of grad L: " << worst << "\n";
  EXPECT_LT(worst, 1e-6);
}

TEST(MaxEntIrl, RecoveredRewardOnEstimatedModelNearlyMatchesExpertOnTrueModel) {
  const FiniteMdp mdp = gridworld::Make();
  auto vi = ValueIteration(mdp, mdp.reward);
  ASSERT_TRUE(vi.ok());
  const Matrix expert = DeterministicPolicyMatrix(vi->greedy, mdp.num_actions);
  SamplingOptions sampling;
  sampling.num_episodes = 200;
  sampling.horizon = 60;
  sampling.seed = 21;
  auto data = SampleEpisodes(mdp, expert, sampling);
  ASSERT_TRUE(data.ok()) << data.status();
  TransitionModelOptions tm;
  tm.absorbing_state = mdp.absorbing_state;
  auto model = EstimateTransitionModel(*data, mdp.num_states, mdp.num_actions, tm);
  ASSERT_TRUE(model.ok()) << model.status();
  // One-hot state features psi(s) (the thesis's 3.4.1 reward class). With
  // one-hot (s, a) features the soft policy matches as well, but the rewards
  // of the pairs the expert never took are set only by the l2 pull and the
  // self-loops of the estimated model, and planning on the true model
  // exploits them (measured: greedy J 0.18).
  Matrix phi = Matrix::Zero(mdp.num_states * mdp.num_actions, mdp.num_states - 1);
  for (int32_t s = 0; s + 1 < mdp.num_states; ++s)
    phi.block(s * mdp.num_actions, s, mdp.num_actions, 1).setOnes();
  auto mu_e = EmpiricalFeatureExpectations(*data, mdp.num_actions, phi);
  ASSERT_TRUE(mu_e.ok()) << mu_e.status();
  MaxEntIrlOptions options;
  auto irl = SolveMaxEntIrl(model->mdp, phi, *mu_e, options);
  ASSERT_TRUE(irl.ok()) << irl.status();
  const MaxEntIrlSummary& s = irl->summary;
  const double j_expert = TrueReturn(mdp, expert);
  const double j_uniform =
      TrueReturn(mdp, Matrix::Constant(mdp.num_states, mdp.num_actions, 0.25));
  const double j_irl = GreedyReturn(mdp, irl->reward);
  const double j_soft = TrueReturn(mdp, irl->policy);
  std::cout << "ME-IRL: " << s.iterations << " iterations (" << s.stop_reason << "), "
            << s.evaluations << " evaluations, " << s.soft_vi_iterations
            << " soft-VI sweeps, L " << s.initial_objective << " -> " << s.objective
            << ", |grad| " << s.gradient_norm << ", feature gap " << s.feature_gap
            << ", |w| " << s.weight_norm << "\n  J expert " << j_expert << ", greedy on r_w "
            << j_irl << ", soft policy " << j_soft << ", uniform " << j_uniform << "\n";
  EXPECT_TRUE(s.converged) << s.stop_reason;
  EXPECT_GT(s.objective, s.initial_objective);
  // Measured (seed 21): J expert 0.3015, greedy on r_w 0.2824, soft policy
  // 0.2769, uniform -0.6629. Margin 0.05 = 5% of the expert-uniform gap.
  EXPECT_GE(j_irl, j_expert - 0.05);
  EXPECT_GE(j_soft, j_expert - 0.05);
}

TEST(MaxEntIrl, ReportsCancellationAndBadOptions) {
  const FiniteMdp mdp = gridworld::Make();
  const Matrix phi = gridworld::RewardFeature(mdp);
  const Vector mu_e = Vector::Constant(1, 0.5);
  auto cancelled = SolveMaxEntIrl(mdp, phi, mu_e, {}, [](const Progress&) { return false; });
  EXPECT_THAT(cancelled.status(), StatusIs(absl::StatusCode::kCancelled));
  MaxEntIrlOptions bad;
  bad.l2 = -1.0;
  EXPECT_EQ(SolveMaxEntIrl(mdp, phi, mu_e, bad).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(SolveMaxEntIrl(mdp, phi, Vector::Zero(2)).status().code(),
            absl::StatusCode::kInvalidArgument);
  FiniteMdp undiscounted = mdp;
  undiscounted.gamma = 1.0;
  undiscounted.absorbing_state = -1;  // no way out: soft values diverge
  for (int32_t a = 0; a < mdp.num_actions; ++a)
    undiscounted.transitions[mdp.absorbing_state * mdp.num_actions + a] = {{0, 1.0}};
  undiscounted.reward.row(mdp.absorbing_state).setZero();
  SoftValueIterationOptions few;
  few.max_iterations = 1000;
  EXPECT_EQ(SoftValueIteration(undiscounted, undiscounted.reward, few).status().code(),
            absl::StatusCode::kFailedPrecondition);
}

TEST(MaxEntIrl, TaxiRewardFromEstimatedModelBeatsUniformPolicy) {
  const testutil::TaxiIrlData taxi_data = testutil::MakeTaxiIrlData();
  const FiniteMdp& mdp = taxi_data.mdp;
  auto irl = SolveMaxEntIrl(taxi_data.model.mdp, taxi_data.phi, taxi_data.mu_e, {});
  ASSERT_TRUE(irl.ok()) << irl.status();
  const MaxEntIrlSummary& s = irl->summary;
  const double j_uniform =
      TrueReturn(mdp, Matrix::Constant(mdp.num_states, mdp.num_actions, 1.0 / mdp.num_actions));
  const double j_irl = GreedyReturn(mdp, irl->reward);
  const double j_soft = TrueReturn(mdp, irl->policy);
  std::cout << "Taxi ME-IRL: " << s.iterations << " iterations (" << s.stop_reason << "), "
            << s.soft_vi_iterations << " soft-VI sweeps, |grad| " << s.gradient_norm
            << "\n  J* " << taxi_data.optimal_return << ", greedy on r_w " << j_irl
            << ", soft policy " << j_soft << ", uniform " << j_uniform << "\n";
  // Measured (seed 5): greedy on r_w 6.3275 = J*, soft policy 2.963,
  // uniform -382.5.
  EXPECT_TRUE(s.converged) << s.stop_reason;
  EXPECT_GE(j_irl, taxi_data.optimal_return - 0.1);
  EXPECT_GT(j_soft, 2.0);
}

}  // namespace
}  // namespace crirl
