// Proto-Value Functions (thesis 2.4.2) and SolvePvf (5.2.1): eigenvector
// properties of both Laplacians, the pair extensions, and the tr-heu selection
// on PVF features on the gridworld and Taxi.
#include "core/baselines/pvf.h"

#include <cmath>
#include <cstdint>
#include <iostream>
#include <map>
#include <set>

#include "absl/status/status.h"
#include "core/crirl.h"
#include "core/envs/taxi.h"
#include "core/envs/taxi_expert.h"
#include "core/finite/boltzmann_policy.h"
#include "core/finite/finite_mdp.h"
#include "core/finite/visited_pairs.h"
#include "core/steps/policy_hessian.h"
#include "gtest/gtest.h"
#include "tests/core/baselines/gridworld.h"
#include "tests/support/expert_data.h"
#include "tests/support/status_matchers.h"

namespace crirl {
namespace {

using ::crirl::testutil::StatusIs;

FiniteDataset GridData(int32_t episodes, double greedy_weight, uint64_t seed) {
  const FiniteMdp mdp = gridworld::Make();
  auto vi = ValueIteration(mdp, mdp.reward);
  EXPECT_TRUE(vi.ok());
  const Matrix policy =
      greedy_weight * DeterministicPolicyMatrix(vi->greedy, mdp.num_actions) +
      Matrix::Constant(mdp.num_states, mdp.num_actions, (1.0 - greedy_weight) / mdp.num_actions);
  SamplingOptions sampling;
  sampling.num_episodes = episodes;
  sampling.horizon = 40;
  sampling.seed = seed;
  auto data = SampleEpisodes(mdp, policy, sampling);
  EXPECT_TRUE(data.ok()) << data.status();
  return *data;
}

TEST(Pvf, NormalizedEigenvectorsOrthonormalFirstProportionalToSqrtDegree) {
  const FiniteDataset data = GridData(50, 0.0, 3);
  PvfOptions options;
  options.num_features = 8;
  auto pvf = ComputeStatePvf(data, options);
  ASSERT_TRUE(pvf.ok()) << pvf.status();
  ASSERT_EQ(pvf->vectors.cols(), 8);
  EXPECT_EQ(pvf->num_components, 1);
  const Matrix gram = pvf->vectors.transpose() * pvf->vectors;
  EXPECT_LT((gram - Matrix::Identity(8, 8)).cwiseAbs().maxCoeff(), 1e-12);
  for (int i = 1; i < 8; ++i) EXPECT_LE(pvf->eigenvalues(i - 1), pvf->eigenvalues(i));
  EXPECT_NEAR(pvf->eigenvalues(0), 0.0, 1e-12);
  EXPECT_GT(pvf->eigenvalues(1), 1e-3);
  EXPECT_LE(pvf->eigenvalues(7), 2.0);
  // Degrees of the symmetrised 0/1 graph, counted independently.
  std::map<int32_t, std::set<int32_t>> nbr;
  for (const Episode& e : data.episodes)
    for (size_t t = 0; t + 1 < e.steps.size(); ++t) {
      nbr[e.steps[t].state].insert(e.steps[t + 1].state);
      nbr[e.steps[t + 1].state].insert(e.steps[t].state);
    }
  Vector sqrt_degree(pvf->states.size());
  for (size_t i = 0; i < pvf->states.size(); ++i) {
    const int32_t s = pvf->states[i];
    double d = 0.0;  // W = (W + W^T)/2: 1 both ways, 1/2 one way, 1 for a self-loop
    for (int32_t sp : nbr[s]) {
      bool fwd = false, bwd = false;
      for (const Episode& e : data.episodes)
        for (size_t t = 0; t + 1 < e.steps.size(); ++t) {
          fwd |= e.steps[t].state == s && e.steps[t + 1].state == sp;
          bwd |= e.steps[t].state == sp && e.steps[t + 1].state == s;
        }
      d += 0.5 * (fwd ? 1.0 : 0.0) + 0.5 * (bwd ? 1.0 : 0.0);
    }
    sqrt_degree(static_cast<Eigen::Index>(i)) = std::sqrt(d);
  }
  const Vector v0 = pvf->vectors.col(0) * (pvf->vectors.col(0).sum() < 0 ? -1.0 : 1.0);
  EXPECT_LT((v0 - sqrt_degree.normalized()).cwiseAbs().maxCoeff(), 1e-10);
}

TEST(Pvf, CombinatorialNullVectorsAreConstantOnEachComponent) {
  FiniteDataset data;
  data.num_states = 6;
  data.num_actions = 2;
  data.gamma = 0.9;
  auto episode = [](std::vector<int32_t> states) {
    Episode e;
    for (int32_t s : states) e.steps.push_back({s, 0});
    return e;
  };
  data.episodes = {episode({0, 1, 2, 1}), episode({2, 0}), episode({3, 4, 4}), episode({5})};
  PvfOptions options;
  options.laplacian = LaplacianType::kCombinatorial;
  options.num_features = 6;
  auto pvf = ComputeStatePvf(data, options);
  ASSERT_TRUE(pvf.ok()) << pvf.status();
  EXPECT_EQ(pvf->num_components, 3);
  EXPECT_EQ(pvf->isolated_states, 1);
  EXPECT_EQ(pvf->num_edges, 5);  // {0,1}, {1,2}, {0,2}, {3,4} and the self-loop {4,4}
  std::cout << "eigenvalues " << pvf->eigenvalues.transpose() << "\n";
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(pvf->eigenvalues(i), 0.0, 1e-12);
    const Vector& v = pvf->vectors.col(i);
    EXPECT_NEAR(v(0), v(1), 1e-12);
    EXPECT_NEAR(v(1), v(2), 1e-12);
    EXPECT_NEAR(v(3), v(4), 1e-12);
  }
  EXPECT_GT(pvf->eigenvalues(3), 0.5);
  const Matrix gram = pvf->vectors.transpose() * pvf->vectors;
  EXPECT_LT((gram - Matrix::Identity(6, 6)).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(Pvf, PairFeaturesOrthonormalOverVisitedPairs) {
  const FiniteDataset data = GridData(50, 0.5, 4);
  const VisitedPairs pairs = VisitedPairs::FromDataset(data);
  PvfOptions options;
  options.num_features = 6;
  auto pvf = ComputeStatePvf(data, options);
  ASSERT_TRUE(pvf.ok());
  for (PvfExtension ext : {PvfExtension::kPerAction, PvfExtension::kShared}) {
    options.extension = ext;
    auto f = PvfPairFeatures(pairs, *pvf, data.num_actions, options);
    ASSERT_TRUE(f.ok()) << f.status();
    const Eigen::Index m = f->cols();
    EXPECT_EQ(f->rows(), pairs.size());
    EXPECT_EQ(m, ext == PvfExtension::kShared ? 6 : 24);
    EXPECT_LT((f->transpose() * *f - Matrix::Identity(m, m)).cwiseAbs().maxCoeff(), 1e-12);
    if (ext == PvfExtension::kShared) {  // a state feature: equal on the pairs of a state
      for (int32_t s : pairs.states())
        for (int32_t j : pairs.PairsOfState(s))
          EXPECT_LT((f->row(j) - f->row(pairs.PairsOfState(s).front())).norm(), 1e-12);
    }
  }
}

// Policy features of the gridworld: one-hot row and column of the cell (8),
// zero at the absorbing state. With a tabular policy the model-free reward
// space is empty (4.4.2: a stationary Q is constant over the visited actions
// of a state, and I - pi_tilde maps it to zero).
Matrix RowColumnFeatures() {
  Matrix f = Matrix::Zero(17, 8);
  for (int32_t c = 0; c < 16; ++c) {
    f(c, c / 4) = 1.0;
    f(c, 4 + c % 4) = 1.0;
  }
  return f;
}

TEST(Pvf, SolvePvfOnGridworldGivesUnitRewardAndFiniteTable) {
  const FiniteDataset data = GridData(100, 0.8, 5);
  const Matrix features = RowColumnFeatures();
  PvfSolveOptions options;
  options.pvf.num_features = 10;
  options.completion.absorbing_state = 16;
  std::map<PvfStationarity, double> gradient;
  for (PvfStationarity mode : {PvfStationarity::kNone, PvfStationarity::kProjectScores,
                               PvfStationarity::kShapedEcoQ}) {
    options.stationarity = mode;
    auto sol = SolvePvf(data, &features, options);
    ASSERT_TRUE(sol.ok()) << PvfStationarityName(mode) << ": " << sol.status();
    const PvfSolveSummary& s = sol->summary;
    std::cout << PvfStationarityName(mode) << ": |D| " << s.num_pairs << ", graph "
              << s.graph_states << " states / " << s.graph_edges << " edges, PVF dim "
              << s.pvf_dimension << " -> " << s.projected_dimension << ", tr-heu kept "
              << s.selection.kept << " flipped " << s.selection.flipped << " dropped "
              << s.selection.dropped << ", |grad| " << s.gradient_estimate_norm << "\n";
    gradient[mode] = s.gradient_estimate_norm;
    EXPECT_NEAR(sol->reward.norm(), 1.0, 1e-12);
    ASSERT_TRUE(sol->table.has_value());
    EXPECT_EQ(sol->table->rows(), 17);
    EXPECT_TRUE(sol->table->allFinite());
    EXPECT_EQ(sol->table->row(16).norm(), 0.0);
    EXPECT_GT(s.projected_dimension, 0);
    EXPECT_LE(s.projected_dimension, s.pvf_dimension);
    EXPECT_EQ(s.pvf_dimension, 40);  // 10 PVFs x 4 actions, all independent over D
    EXPECT_EQ(s.selection.criterion, Criterion::kTraceHeuristic);
    EXPECT_EQ(s.selection.kept + s.selection.flipped + s.selection.dropped, s.projected_dimension);
    if (mode != PvfStationarity::kProjectScores) continue;
    // psi = P pvf is first-order stationary as a Q over D: G^T D R = 0.
    auto policy = BoltzmannPolicy::Create(features, 4, 0.0);
    ASSERT_TRUE(policy.ok());
    const VisitedPairs pairs = VisitedPairs::FromDataset(data);
    const Vector delta = EstimateOccupancy(pairs, data, OccupancyEstimator::kStateTimesPolicy,
                                           policy->ProbabilityTable(sol->theta));
    const ScoreMatrix scores = ComputeScores(*policy, sol->theta, pairs);
    const double residual = (scores.scores.transpose() * delta.cwiseProduct(sol->reward)).norm();
    const double scale = (scores.scores.transpose() * delta.asDiagonal()).norm();
    std::cout << "  ||G^T D R|| " << residual << " (||G^T D|| " << scale << ")\n";
    EXPECT_LT(residual, 1e-10 * scale);
  }
  // Measured |grad J| of the selected reward: none 0.146, project 0.072,
  // shaped 0.022 (the shaped rewards are the ones meant to be stationary).
  EXPECT_LT(gradient[PvfStationarity::kShapedEcoQ], 0.5 * gradient[PvfStationarity::kNone]);
  EXPECT_LT(gradient[PvfStationarity::kShapedEcoQ], gradient[PvfStationarity::kProjectScores]);
}

TEST(Pvf, SolvePvfWithTabularPolicyHasNoShapedFeatures) {
  const FiniteDataset data = GridData(100, 0.8, 5);
  PvfSolveOptions options;
  options.completion.absorbing_state = 16;
  auto sol = SolvePvf(data, nullptr, options);
  EXPECT_THAT(sol.status(), StatusIs(absl::StatusCode::kFailedPrecondition)) << sol.status();
}

TEST(Pvf, SolvePvfRejectsBadOptions) {
  const FiniteDataset data = GridData(5, 0.8, 6);
  PvfSolveOptions options;
  options.pvf.num_features = 0;
  EXPECT_THAT(SolvePvf(data, nullptr, options).status(), StatusIs(absl::StatusCode::kInvalidArgument));
  options.pvf.num_features = 5;
  options.theta = Vector::Zero(3);
  EXPECT_THAT(SolvePvf(data, nullptr, options).status(), StatusIs(absl::StatusCode::kInvalidArgument));
  options.theta.reset();
  EXPECT_EQ(SolvePvf(data, nullptr, options, [](const Progress&) { return false; }).status().code(),
            absl::StatusCode::kCancelled);
}

TEST(Pvf, TaxiSolvePvfWithHundredPvfs) {
  auto sampled = testutil::SampleTaxiExpert(0.0, /*num_episodes=*/100, /*seed=*/8);
  ASSERT_TRUE(sampled.ok()) << sampled.status();
  const taxi::Expert& expert = sampled->expert;
  const FiniteDataset& data = sampled->data;
  PvfSolveOptions options;
  options.theta = expert.theta;
  options.pvf.num_features = 100;  // thesis 5.2.1, Fig. 5.7
  options.completion.absorbing_state = taxi::kAbsorbingState;
  auto sol = SolvePvf(data, &expert.features, options);
  ASSERT_TRUE(sol.ok()) << sol.status();
  const PvfSolveSummary& s = sol->summary;
  auto vi = ValueIteration(expert.mdp, *sol->table);
  ASSERT_TRUE(vi.ok());
  auto eval = EvaluatePolicy(expert.mdp, expert.mdp.reward,
                             DeterministicPolicyMatrix(vi->greedy, taxi::kNumActions));
  ASSERT_TRUE(eval.ok());
  auto uniform = EvaluatePolicy(expert.mdp, expert.mdp.reward,
                                Matrix::Constant(taxi::kNumStates, taxi::kNumActions, 1.0 / 6));
  ASSERT_TRUE(uniform.ok());
  std::cout << "Taxi PVF: |D| " << s.num_pairs << ", graph " << s.graph_states << " states, "
            << s.graph_components << " components, PVF dim " << s.pvf_dimension
            << " -> projected " << s.projected_dimension << ", kept " << s.selection.kept
            << " flipped " << s.selection.flipped << " dropped " << s.selection.dropped
            << "; greedy J on the table " << eval->expected_return << ", uniform "
            << uniform->expected_return << ", expert " << expert.expert_return << ", "
            << s.seconds.at("total") << " s\n";
  // Measured (seed 8, the thesis's 40 features, issue 11): |D| 291, 241
  // graph states in 4 components, PVF dim 288 -> 105 (the model-free ECO-R
  // space of this data), kept 8, flipped 15; greedy J on the table -300 vs
  // uniform -382 and the fitted Boltzmann expert 4.92 (thesis 5.2.1: PVFs
  // with tr-heu perform poorly). (Additive 35 features: |D| 515, 5
  // components, 381 -> 360, J -438 vs expert -88.)
  EXPECT_NEAR(sol->reward.norm(), 1.0, 1e-12);
  EXPECT_TRUE(sol->table->allFinite());
  EXPECT_GT(s.selection.kept + s.selection.flipped, 0);
  EXPECT_EQ(s.graph_components, 4);
  EXPECT_EQ(s.projected_dimension, 105);
}

}  // namespace
}  // namespace crirl
