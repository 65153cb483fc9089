// tr-heu (thesis 4.5, Alg. 4.1 step 7) with the Lanczos extreme
// eigenvalues (the default) against the dense reference (every k x k
// Hessian formed and fully eigendecomposed): the same kept / flipped /
// dropped features, per-feature lambda_min and lambda_max to round-off, and
// the same weights and reward, on Taxi (thesis features, behavioural-cloning
// theta) and random MDPs (sparse and dense features), for the structured,
// cached and per-episode Hessian estimators and through SolveFinite; the
// dense fallback; cancellation between feature batches.
#include "core/steps/reward_selection.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <optional>
#include <random>

#include "absl/status/status.h"
#include "core/crirl.h"
#include "core/envs/taxi.h"
#include "core/envs/taxi_expert.h"
#include "core/finite/boltzmann_policy.h"
#include "core/finite/finite_mdp.h"
#include "core/finite/visited_pairs.h"
#include "core/steps/eco_q.h"
#include "core/steps/eco_r.h"
#include "core/steps/expert_policy.h"
#include "core/steps/policy_hessian.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/random_mdp.h"
#include "tests/support/scored_policy.h"
#include "tests/support/status_matchers.h"

namespace crirl {
namespace {

using ::crirl::testutil::StatusIs;
using ::testing::HasSubstr;

// Alg. 4.1 steps 0-5 at a given theta (model-free ECO-R) and the three
// Hessian estimators. Heap-allocated: the estimators borrow policy/scores.
struct Problem : testutil::ScoredPolicy {
  Matrix psi;
  std::optional<HessianEstimator> structured, cached, per_episode;
};

std::unique_ptr<Problem> MakeProblem(FiniteDataset data, const Matrix& features,
                                     int32_t num_actions, double eps,
                                     const std::optional<Vector>& theta, uint64_t seed) {
  auto p = std::make_unique<Problem>();
  testutil::ScorePolicy(std::move(data), features, num_actions, eps, theta, seed, p.get());
  const Matrix pi = p->policy->ProbabilityTable(p->theta);
  const Vector delta =
      EstimateOccupancy(*p->pairs, p->data, OccupancyEstimator::kStateTimesPolicy, pi);
  auto eco_q = ComputeEcoQ(p->scores->scores, delta, 0);
  EXPECT_TRUE(eco_q.ok()) << eco_q.status();
  auto eco_r = ComputeEcoR(ModelFreeShapingOperator(*p->pairs, pi), eco_q->phi);
  EXPECT_TRUE(eco_r.ok()) << eco_r.status();
  p->psi = eco_r->psi;
  auto structured =
      HessianEstimator::Create(*p->policy, *p->pairs, p->data, *p->scores, 0, {});
  auto cached = HessianEstimator::Create(*p->policy, *p->pairs, p->data, *p->scores,
                                         int64_t{1} << 27, {});
  auto per_episode =
      HessianEstimator::Create(*p->policy, *p->pairs, p->data, *p->scores, int64_t{1} << 27, {},
                               HessianConstruction::kPerEpisode);
  EXPECT_TRUE(structured.ok() && cached.ok() && per_episode.ok());
  p->structured = *std::move(structured);
  p->cached = *std::move(cached);
  p->per_episode = *std::move(per_episode);
  return p;
}

std::unique_ptr<Problem> TaxiProblem(int32_t episodes) {
  taxi::ExpertOptions eo;
  eo.eps = 0.1;
  auto expert = taxi::MakeExpert(eo);
  EXPECT_TRUE(expert.ok()) << expert.status();
  SamplingOptions so;
  so.num_episodes = episodes;
  so.horizon = taxi::kHorizon;
  so.seed = 1;
  auto data = SampleEpisodes(expert->mdp, expert->policy, so);
  EXPECT_TRUE(data.ok()) << data.status();
  const Matrix features = taxi::Features();
  auto fitted = MakeExpertPolicy(*data, &features, 0.1, std::nullopt, BcOptions{}, {});
  EXPECT_TRUE(fitted.ok()) << fitted.status();
  return MakeProblem(*std::move(data), features, taxi::kNumActions, 0.1, fitted->theta, 0);
}

std::unique_ptr<Problem> RandomProblem(int32_t num_states, int32_t num_actions,
                                       const Matrix& features, double eps, int32_t episodes,
                                       int32_t horizon, uint64_t seed) {
  const FiniteMdp mdp = testutil::TwoSuccessorMdp(num_states, num_actions, seed);
  SamplingOptions so;
  so.num_episodes = episodes;
  so.horizon = horizon;
  so.seed = seed;
  auto data = SampleEpisodes(
      mdp, Matrix::Constant(num_states, num_actions, 1.0 / num_actions), so);
  EXPECT_TRUE(data.ok()) << data.status();
  return MakeProblem(*std::move(data), features, num_actions, eps, std::nullopt, seed + 1);
}

SelectionOptions HeuristicOptions(double ratio, ExtremeEigenvalueSolver solver) {
  SelectionOptions options;
  options.criterion = Criterion::kTraceHeuristic;
  options.definiteness_ratio = ratio;
  options.eigen_solver = solver;
  return options;
}

// The Lanczos selection equals the dense reference: same filter decisions,
// eigenvalues to round-off, identical weights and reward (they depend on
// the eigenvalues only through the decisions).
void ExpectMatchesDenseReference(const Matrix& psi, const HessianEstimator& hessians,
                                 double ratio) {
  SCOPED_TRACE(testing::Message() << "definiteness ratio " << ratio);
  auto fast = SelectReward(psi, hessians, HeuristicOptions(ratio, ExtremeEigenvalueSolver::kLanczos));
  auto reference =
      SelectReward(psi, hessians, HeuristicOptions(ratio, ExtremeEigenvalueSolver::kDense));
  ASSERT_EQ(fast.status(), reference.status());
  if (!reference.ok()) return;
  const SelectionSummary& a = fast->summary;
  const SelectionSummary& b = reference->summary;
  EXPECT_EQ(a.eigen_solver, ExtremeEigenvalueSolver::kLanczos);
  EXPECT_EQ(b.eigen_solver, ExtremeEigenvalueSolver::kDense);
  EXPECT_EQ(a.dense_eigen_fallbacks, 0);
  EXPECT_GT(a.lanczos_products, 0);
  EXPECT_EQ(b.lanczos_products, 0);
  EXPECT_EQ(a.kept, b.kept);
  EXPECT_EQ(a.flipped, b.flipped);
  EXPECT_EQ(a.dropped, b.dropped);
  for (int32_t i = 0; i < b.num_features; ++i) {
    const double scale =
        std::max(std::abs(b.feature_min_eigenvalues(i)), std::abs(b.feature_max_eigenvalues(i)));
    ASSERT_NEAR(a.feature_min_eigenvalues(i), b.feature_min_eigenvalues(i), 1e-12 * scale)
        << "feature " << i;
    ASSERT_NEAR(a.feature_max_eigenvalues(i), b.feature_max_eigenvalues(i), 1e-12 * scale)
        << "feature " << i;
  }
  EXPECT_LT((a.weights - b.weights).norm(), 1e-14);
  EXPECT_LT((fast->reward - reference->reward).norm(), 1e-14);
}

TEST(TraceHeuristic, LanczosMatchesDenseReferenceOnTaxi) {
  auto p = TaxiProblem(100);
  ASSERT_GT(p->psi.cols(), 100);
  for (double ratio : {0.1, 0.5}) ExpectMatchesDenseReference(p->psi, *p->structured, ratio);
  // The formed-Hessian products of the other estimators.
  ExpectMatchesDenseReference(p->psi, *p->per_episode, 0.5);
}

// Two one-hot groups per state (s mod 10, s / 10), sparse like Taxi's.
Matrix GroupedFeatures(int32_t num_states) {
  const int32_t groups = (num_states + 9) / 10;
  Matrix features = Matrix::Zero(num_states, 10 + groups);
  for (int32_t s = 0; s < num_states; ++s) {
    features(s, s % 10) = 1.0;
    features(s, 10 + s / 10) = 1.0;
  }
  return features;
}

TEST(TraceHeuristic, LanczosMatchesDenseReferenceOnRandomMdpWithSparseFeatures) {
  auto p = RandomProblem(60, 3, GroupedFeatures(60), 0.2, 20, 60, 5);
  ASSERT_GT(p->psi.cols(), 10);
  ASSERT_GT(p->structured->num_params(), 40);
  // Ratio 1 keeps or flips every feature with a non-zero Hessian.
  for (double ratio : {0.0, 0.5, 1.0}) ExpectMatchesDenseReference(p->psi, *p->structured, ratio);
  ExpectMatchesDenseReference(p->psi, *p->cached, 1.0);
  ExpectMatchesDenseReference(p->psi, *p->per_episode, 1.0);
}

TEST(TraceHeuristic, LanczosMatchesDenseReferenceOnRandomMdpWithDenseFeatures) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> normal;
  Matrix features(150, 12);
  for (Eigen::Index i = 0; i < features.size(); ++i) features.data()[i] = normal(rng);
  auto p = RandomProblem(150, 4, features, 0.3, 25, 40, 17);
  ASSERT_GT(p->psi.cols(), 10);
  for (double ratio : {0.1, 0.5}) ExpectMatchesDenseReference(p->psi, *p->structured, ratio);
}

TEST(TraceHeuristic, SolveFiniteLanczosMatchesDenseReferenceOnTaxi) {
  taxi::ExpertOptions eo;
  eo.eps = 0.1;
  auto expert = taxi::MakeExpert(eo);
  ASSERT_TRUE(expert.ok()) << expert.status();
  SamplingOptions so;
  so.num_episodes = 100;
  so.horizon = taxi::kHorizon;
  so.seed = 2;
  auto data = SampleEpisodes(expert->mdp, expert->policy, so);
  ASSERT_TRUE(data.ok()) << data.status();
  data->num_states = taxi::kNumStates;
  data->num_actions = taxi::kNumActions;
  const Matrix features = taxi::Features();
  CrIrlOptions options;
  options.eps = 0.1;
  options.selection = HeuristicOptions(0.5, ExtremeEigenvalueSolver::kLanczos);
  auto fast = SolveFinite(*data, &features, options);
  options.selection.eigen_solver = ExtremeEigenvalueSolver::kDense;
  auto reference = SolveFinite(*data, &features, options);
  ASSERT_TRUE(fast.ok()) << fast.status();
  ASSERT_TRUE(reference.ok()) << reference.status();
  // Lanczos needs no stored M_e; the dense reference batches with them.
  EXPECT_FALSE(fast->summary.hessian_cached);
  EXPECT_TRUE(reference->summary.hessian_cached);
  const SelectionSummary& a = fast->summary.selection;
  const SelectionSummary& b = reference->summary.selection;
  EXPECT_EQ(a.kept, b.kept);
  EXPECT_EQ(a.flipped, b.flipped);
  EXPECT_GT(a.kept + a.flipped, 0);
  EXPECT_LT((a.weights - b.weights).norm(), 1e-14);
  EXPECT_LT((fast->reward - reference->reward).norm(), 1e-13);
  ASSERT_TRUE(fast->table.has_value() && reference->table.has_value());
  EXPECT_LT((*fast->table - *reference->table).norm(), 1e-12 * reference->table->norm());
  EXPECT_NEAR(fast->summary.reward_hessian_trace, reference->summary.reward_hessian_trace,
              1e-12 * std::abs(reference->summary.reward_hessian_trace));
}

// A run that hits lanczos.max_iterations is redone densely: the result is
// the reference's, bit for bit.
TEST(TraceHeuristic, FallsBackToDenseEigensolverWhenLanczosStops) {
  auto p = RandomProblem(60, 3, GroupedFeatures(60), 0.2, 20, 60, 5);
  SelectionOptions options = HeuristicOptions(1.0, ExtremeEigenvalueSolver::kLanczos);
  options.lanczos.max_iterations = 2;
  auto capped = SelectReward(p->psi, *p->structured, options);
  auto reference =
      SelectReward(p->psi, *p->structured, HeuristicOptions(1.0, ExtremeEigenvalueSolver::kDense));
  ASSERT_TRUE(capped.ok()) << capped.status();
  ASSERT_TRUE(reference.ok()) << reference.status();
  EXPECT_EQ(capped->summary.dense_eigen_fallbacks, p->psi.cols());
  EXPECT_EQ(capped->summary.lanczos_products, 2 * p->psi.cols());
  EXPECT_EQ(capped->summary.kept, reference->summary.kept);
  EXPECT_EQ(capped->summary.flipped, reference->summary.flipped);
  EXPECT_LT((capped->summary.feature_max_eigenvalues - reference->summary.feature_max_eigenvalues)
                .norm(),
            1e-13 * reference->summary.feature_max_eigenvalues.norm());
  EXPECT_LT((capped->reward - reference->reward).norm(), 1e-14);
}

// The progress callback is asked before every batch of 16 features (as the
// dense loop asks every 16th feature), so a cancel lands within one batch.
TEST(TraceHeuristic, CancelledBetweenFeatureBatches) {
  auto p = TaxiProblem(100);
  ASSERT_GT(p->psi.cols(), 32);
  for (ExtremeEigenvalueSolver solver :
       {ExtremeEigenvalueSolver::kLanczos, ExtremeEigenvalueSolver::kDense}) {
    SCOPED_TRACE(ExtremeEigenvalueSolverName(solver));
    int calls = 0;
    auto result = SelectReward(p->psi, *p->structured, HeuristicOptions(0.5, solver),
                               [&calls](const Progress& progress) {
                                 EXPECT_EQ(progress.phase, "select");
                                 return ++calls < 2;
                               });
    EXPECT_THAT(result.status(), StatusIs(absl::StatusCode::kCancelled));
    EXPECT_EQ(calls, 2);
  }
}

TEST(SelectionOptions, RejectsBadLanczosOptions) {
  SelectionOptions options = HeuristicOptions(0.1, ExtremeEigenvalueSolver::kLanczos);
  options.lanczos.relative_tolerance = 2.0;
  EXPECT_THAT(options.Validate(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("selection.lanczos")));
}

}  // namespace
}  // namespace crirl
