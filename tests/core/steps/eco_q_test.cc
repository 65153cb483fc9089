// ECO-Q (thesis 4.3.2) and ECO-R (4.4) on Taxi data and on hand-built
// datasets.
#include "core/steps/eco_q.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <iostream>
#include <limits>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <Eigen/QR>
#include <Eigen/SVD>

#include "absl/status/status.h"
#include "core/base/abandonable_call.h"
#include "core/base/status_macros.h"
#include "core/envs/taxi.h"
#include "core/envs/taxi_expert.h"
#include "core/finite/boltzmann_policy.h"
#include "core/finite/finite_mdp.h"
#include "core/finite/trajectory.h"
#include "core/finite/visited_pairs.h"
#include "core/steps/behavioral_cloning.h"
#include "core/steps/eco_r.h"
#include "core/steps/policy_hessian.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/random_matrix.h"
#include "tests/support/status_matchers.h"

namespace crirl {
namespace {

using ::crirl::testutil::ExpectInvalid;
using ::crirl::testutil::RandomMatrix;

// Everything ECO-Q / ECO-R need, for one Taxi expert.
struct TaxiCase {
  double eps = 0.0;
  FiniteDataset dataset;
  std::unique_ptr<BoltzmannPolicy> policy;
  Vector theta;
  Matrix pi;
  std::unique_ptr<VisitedPairs> pairs;
  Vector delta;
  ScoreMatrix scores;
  int32_t fully_visited = 0;
  int32_t rank_bound = 0;
};

const TaxiCase& GetTaxiCase(double eps) {
  static std::map<double, std::unique_ptr<TaxiCase>>* cache =
      new std::map<double, std::unique_ptr<TaxiCase>>();
  auto it = cache->find(eps);
  if (it != cache->end()) return *it->second;
  auto c = std::make_unique<TaxiCase>();
  c->eps = eps;
  taxi::ExpertOptions eo;
  eo.eps = eps;
  // Measured on the additive 35 features (the comments below); kept on
  // them explicitly (issue 11 made the 40-feature encoding the default).
  auto expert = taxi::MakeExpert(eo, taxi::AdditiveFeatures());
  EXPECT_TRUE(expert.ok()) << expert.status();
  SamplingOptions so;
  so.num_episodes = 100;
  so.horizon = 100;
  so.seed = 20240601;
  auto dataset = SampleEpisodes(expert->mdp, expert->policy, so);
  EXPECT_TRUE(dataset.ok()) << dataset.status();
  c->dataset = *std::move(dataset);
  auto policy = BoltzmannPolicy::Create(taxi::AdditiveFeatures(), taxi::kNumActions, eps);
  EXPECT_TRUE(policy.ok()) << policy.status();
  c->policy = std::make_unique<BoltzmannPolicy>(*std::move(policy));
  c->theta = expert->theta;
  c->pi = c->policy->ProbabilityTable(c->theta);
  c->pairs = std::make_unique<VisitedPairs>(VisitedPairs::FromDataset(c->dataset));
  c->delta = EstimateOccupancy(*c->pairs, c->dataset, OccupancyEstimator::kStateTimesPolicy,
                               c->pi);
  c->scores = ComputeScores(*c->policy, c->theta, *c->pairs);
  for (int32_t s : c->pairs->states())
    if (static_cast<int32_t>(c->pairs->PairsOfState(s).size()) == taxi::kNumActions)
      ++c->fully_visited;
  c->rank_bound = std::min(static_cast<int32_t>(c->scores.scores.cols()),
                           c->pairs->size() - c->fully_visited);
  return *cache->emplace(eps, std::move(c)).first->second;
}

double OrthonormalityError(const Matrix& q) {
  return (q.transpose() * q - Matrix::Identity(q.cols(), q.cols())).lpNorm<Eigen::Infinity>();
}

class TaxiEcoTest : public ::testing::TestWithParam<double> {};

INSTANTIATE_TEST_SUITE_P(Eps, TaxiEcoTest, ::testing::Values(0.0, 0.1));

TEST_P(TaxiEcoTest, EcoQAnnihilatesTheWeightedScoresAndIsOrthonormal) {
  const TaxiCase& c = GetTaxiCase(GetParam());
  ASSERT_GT(c.pairs->size(), 0);
  auto eco_q = ComputeEcoQ(c.scores.scores, c.delta, c.rank_bound);
  ASSERT_TRUE(eco_q.ok()) << eco_q.status();
  const EcoQSummary& s = eco_q->summary;
  const Matrix dg = c.delta.asDiagonal() * c.scores.scores;
  const Matrix& phi = eco_q->phi;
  std::cout << "Taxi eps=" << c.eps << ": |D|=" << s.num_pairs << " k_active=" << s.num_params
            << " fully visited states=" << c.fully_visited << " policy_rank=" << s.policy_rank
            << " rank_bound=" << s.rank_bound << " dimension=" << s.dimension
            << " spectrum_gap=" << s.spectrum_gap
            << " ||(DG)^T Phi||/||DG||=" << (dg.transpose() * phi).norm() / dg.norm() << "\n";
  RecordProperty("policy_rank", s.policy_rank);
  RecordProperty("rank_bound", s.rank_bound);
  RecordProperty("dimension", s.dimension);

  EXPECT_EQ(s.num_pairs, c.pairs->size());
  EXPECT_EQ(s.num_params, static_cast<int32_t>(c.scores.scores.cols()));
  EXPECT_EQ(s.rank_bound, c.rank_bound);
  EXPECT_LE(s.policy_rank, s.rank_bound);
  EXPECT_LE(s.policy_rank, s.num_params);
  EXPECT_GT(s.policy_rank, 0);
  EXPECT_EQ(s.dimension, s.num_pairs - s.policy_rank);
  ASSERT_EQ(phi.rows(), s.num_pairs);
  ASSERT_EQ(phi.cols(), s.dimension);
  EXPECT_LT(OrthonormalityError(phi), 1e-10);
  // G^T D Phi = 0 (4.6) holds up to the rank threshold (relative 1e-10 by
  // default; with the old default 1e-6 the residual was 9.9e-8 / 3.2e-7).
  // What holds exactly is the truncated-SVD property ||(DG)^T Phi||_2 <=
  // threshold.
  EXPECT_LE((dg.transpose() * phi).norm(), 1e-8 * dg.norm());
  EXPECT_LE(Eigen::JacobiSVD<Matrix>(dg.transpose() * phi).singularValues()(0),
            s.absolute_threshold * (1 + 1e-9) + 1e-300);
  // Singular values: min(|D|, k) of them, decreasing, and the rank counts
  // exactly those above the threshold.
  ASSERT_EQ(s.singular_values.size(), std::min(s.num_pairs, s.num_params));
  for (Eigen::Index i = 1; i < s.singular_values.size(); ++i)
    EXPECT_LE(s.singular_values(i), s.singular_values(i - 1)) << "i=" << i;
  EXPECT_DOUBLE_EQ(s.absolute_threshold, s.relative_tolerance * s.singular_values(0));
  for (Eigen::Index i = 0; i < s.singular_values.size(); ++i)
    EXPECT_EQ(s.singular_values(i) > s.absolute_threshold, i < s.policy_rank) << "i=" << i;
  EXPECT_GE(s.spectrum_gap, 1.0);
  // Phi spans the whole orthogonal complement of range(DG): together with
  // the first `rank` left singular vectors it is a basis of R^|D|.
  EXPECT_NEAR((phi * phi.transpose()).trace(), s.dimension, 1e-8);
}

// rank(Z_D), Z_D the features of the visited states.
int32_t VisitedFeatureRank(const TaxiCase& c) {
  Matrix z(c.pairs->states().size(), c.policy->num_features());
  for (size_t i = 0; i < c.pairs->states().size(); ++i)
    z.row(i) = c.policy->features().row(c.pairs->states()[i]);
  Eigen::JacobiSVD<Matrix> svd(z);
  const Vector& sv = svd.singularValues();
  return static_cast<int32_t>((sv.array() > 1e-10 * sv(0)).count());
}

TEST_P(TaxiEcoTest, TightToleranceAnnihilatesToRoundOff) {
  const TaxiCase& c = GetTaxiCase(GetParam());
  EcoQOptions tight;
  tight.relative_tolerance = 1e-12;
  auto eco_q = ComputeEcoQ(c.scores.scores, c.delta, c.rank_bound, tight);
  ASSERT_TRUE(eco_q.ok()) << eco_q.status();
  auto loose = ComputeEcoQ(c.scores.scores, c.delta, c.rank_bound);
  ASSERT_TRUE(loose.ok()) << loose.status();
  const EcoQSummary& s = eco_q->summary;
  const Matrix dg = c.delta.asDiagonal() * c.scores.scores;
  const double residual = (dg.transpose() * eco_q->phi).norm() / dg.norm();
  // Scores lie in {sum_b c_b = 0} (x) span(Z_D): rank <= (|A| - 1) rank(Z_D),
  // much sharper than Prop. 4.1's min(k, |D| - full) = 210 on Taxi (the 35
  // one-hot features have rank 32: each group sums to 1 and "on board"
  // duplicates "passenger in taxi").
  const int32_t feature_rank = VisitedFeatureRank(c);
  const int32_t structural_bound = (taxi::kNumActions - 1) * feature_rank;
  std::cout << "Taxi eps=" << c.eps << " tolerance 1e-12: policy_rank=" << s.policy_rank
            << " (default tolerance " << loose->summary.policy_rank << ") spectrum_gap="
            << s.spectrum_gap << " feature rank=" << feature_rank
            << " structural bound=" << structural_bound
            << " ||(DG)^T Phi||/||DG||=" << residual << "\n";
  RecordProperty("tight_policy_rank", s.policy_rank);
  EXPECT_LE((dg.transpose() * eco_q->phi).norm(), 1e-8 * dg.norm());
  EXPECT_LE(s.policy_rank, structural_bound);
  EXPECT_LE(s.policy_rank, s.rank_bound);
  EXPECT_GE(s.policy_rank, loose->summary.policy_rank);
  EXPECT_EQ(s.dimension, s.num_pairs - s.policy_rank);
  EXPECT_LT(OrthonormalityError(eco_q->phi), 1e-10);
  // At 1e-12 the cut falls in the round-off gap: the next singular value is
  // at the 1e-16 level, orders of magnitude below the last kept one.
  EXPECT_GT(s.spectrum_gap, 1e4);
}

// With the behavioural-cloning theta that SolveFinite uses, the spectrum of
// D G has a clear gap between the smallest real singular value (>= ~1e-7
// relative, measured) and the round-off block (<= ~3e-16): the default
// tolerance 1e-10 sits inside it, so the rank does not move for any
// tolerance in [1e-13, 1e-8] (docs/algorithm.md, "Rank tolerance").
TEST_P(TaxiEcoTest, RankDoesNotDependOnTheToleranceInsideTheSpectrumGap) {
  const TaxiCase& c = GetTaxiCase(GetParam());
  auto bc = FitBoltzmann(*c.policy, SamplesFromDataset(c.dataset));
  ASSERT_TRUE(bc.ok()) << bc.status();
  const Matrix pi = c.policy->ProbabilityTable(bc->theta);
  const Vector delta =
      EstimateOccupancy(*c.pairs, c.dataset, OccupancyEstimator::kStateTimesPolicy, pi);
  const ScoreMatrix scores = ComputeScores(*c.policy, bc->theta, *c.pairs);
  std::vector<int32_t> ranks;
  for (double tol : {1e-8, 1e-10, 1e-13}) {
    EcoQOptions options;
    options.relative_tolerance = tol;
    auto eco_q = ComputeEcoQ(scores.scores, delta, c.rank_bound, options);
    ASSERT_TRUE(eco_q.ok()) << eco_q.status();
    ranks.push_back(eco_q->summary.policy_rank);
    if (tol == EcoQOptions{}.relative_tolerance) {
      EXPECT_GT(eco_q->summary.spectrum_gap, 1e6) << "rank decision at the default is not clear";
    }
  }
  std::cout << "Taxi eps=" << c.eps << " BC-theta rank at tolerance 1e-8/1e-10/1e-13: "
            << ranks[0] << "/" << ranks[1] << "/" << ranks[2] << "\n";
  for (size_t i = 1; i < ranks.size(); ++i) EXPECT_EQ(ranks[i], ranks[0]) << "tolerance #" << i;
}

TEST_P(TaxiEcoTest, EcoRBasesAreOrthonormalAndInsideTheOperatorImage) {
  const TaxiCase& c = GetTaxiCase(GetParam());
  auto eco_q = ComputeEcoQ(c.scores.scores, c.delta, c.rank_bound);
  ASSERT_TRUE(eco_q.ok()) << eco_q.status();
  for (EcoRMode mode : {EcoRMode::kModelFree, EcoRMode::kModelBased}) {
    int32_t missing = -1;
    const SparseMatrix op =
        mode == EcoRMode::kModelFree
            ? ModelFreeShapingOperator(*c.pairs, c.pi)
            : ModelBasedBellmanOperator(*c.pairs, c.dataset, c.pi, &missing);
    EcoROptions options;
    options.mode = mode;
    auto eco_r = ComputeEcoR(op, eco_q->phi, options);
    ASSERT_TRUE(eco_r.ok()) << eco_r.status();
    const Matrix& psi = eco_r->psi;
    const EcoRSummary& s = eco_r->summary;
    std::cout << "Taxi eps=" << c.eps << " " << EcoRModeName(mode) << ": p=" << s.dimension
              << " of " << s.input_dimension
              << (mode == EcoRMode::kModelBased
                      ? " pairs_without_transitions=" + std::to_string(missing)
                      : std::string())
              << "\n";
    EXPECT_EQ(s.mode, mode);
    EXPECT_EQ(s.input_dimension, eco_q->phi.cols());
    ASSERT_EQ(psi.rows(), c.pairs->size());
    ASSERT_EQ(psi.cols(), s.dimension);
    EXPECT_LE(s.dimension, s.input_dimension);
    EXPECT_GT(s.dimension, 0);
    EXPECT_LT(OrthonormalityError(psi), 1e-10);
    // span(Psi) is inside range(A Phi): projecting A Phi's dominant part.
    const Matrix a_phi = op * eco_q->phi;
    const Matrix residual = a_phi - psi * (psi.transpose() * a_phi);
    EXPECT_LE(residual.norm(), 1e-6 * a_phi.norm());
    for (Eigen::Index i = 1; i < s.singular_values.size(); ++i)
      EXPECT_LE(s.singular_values(i), s.singular_values(i - 1));
    if (mode == EcoRMode::kModelFree) {
      // null(I - pi_tilde) = span{1_s : s fully visited}, and those 1_s are
      // ECO-Q: exactly one dimension is lost per fully visited state
      // (measured p = 369 of 369 at eps 0, 540 of 566 at eps 0.1).
      EXPECT_EQ(s.dimension, s.input_dimension - c.fully_visited)
          << "sv around the cut: " << s.singular_values.segment(s.dimension - 3, 5).transpose() / s.singular_values(0);
    } else {
      // I - gamma P_hat pi is invertible (gamma < 1, substochastic rows).
      EXPECT_EQ(s.dimension, s.input_dimension);
    }
    if (mode == EcoRMode::kModelBased) {
      // Truncated episodes (horizon 100) end with a pair whose successor is
      // unknown; every other pair has at least one counted transition.
      EXPECT_GE(missing, 0);
      EXPECT_LE(missing, static_cast<int32_t>(c.dataset.episodes.size()));
    }
  }
}

// Prop. 4.1 on a tabular policy: each visited state s with n_s visited actions
// contributes n_s - [n_s = |A|] to rank(D G).
TEST(EcoQ, RankMatchesProposition41OnTabularInstance) {
  constexpr int32_t kS = 6, kA = 3;
  for (double eps : {0.0, 0.2}) {
    auto policy = BoltzmannPolicy::CreateTabular(kS, kA, eps);
    ASSERT_TRUE(policy.ok());
    const Vector theta = RandomMatrix(kS * kA, 1, 5).col(0);
    FiniteDataset dataset;
    dataset.num_states = kS;
    dataset.num_actions = kA;
    dataset.gamma = 0.9;
    // States 0 and 1: every action; 2: two actions; 3 and 4: one; 5 unvisited.
    dataset.episodes.resize(2);
    dataset.episodes[0].steps = {{0, 0}, {0, 1}, {1, 2}, {2, 0}, {3, 1}, {0, 2}};
    dataset.episodes[1].steps = {{1, 0}, {1, 1}, {2, 2}, {4, 0}, {2, 0}};
    const VisitedPairs pairs = VisitedPairs::FromDataset(dataset);
    ASSERT_EQ(pairs.size(), 3 + 3 + 2 + 1 + 1);
    const Matrix pi = policy->ProbabilityTable(theta);
    const Vector delta =
        EstimateOccupancy(pairs, dataset, OccupancyEstimator::kStateTimesPolicy, pi);
    const ScoreMatrix scores = ComputeScores(*policy, theta, pairs);
    // Unvisited state 5 has no active parameters: k_active = 5 states x 3.
    EXPECT_EQ(scores.scores.cols(), 5 * kA);
    const int32_t fully_visited = 2;
    const int32_t bound =
        std::min(static_cast<int32_t>(scores.scores.cols()), pairs.size() - fully_visited);
    auto eco_q = ComputeEcoQ(scores.scores, delta, bound);
    ASSERT_TRUE(eco_q.ok()) << eco_q.status();
    EXPECT_LE(eco_q->summary.policy_rank, bound) << "eps=" << eps;
    // Tabular: the bound is attained.
    EXPECT_EQ(eco_q->summary.policy_rank, pairs.size() - fully_visited) << "eps=" << eps;
    EXPECT_EQ(eco_q->summary.dimension, fully_visited) << "eps=" << eps;
    // With D = d(s) pi(a|s), sum_a pi(a|s) grad log pi(a|s) = 0 says that
    // the indicator 1_s of a fully visited state's pairs is an ECO-Q: Phi
    // spans exactly these indicators.
    for (int32_t s : {0, 1}) {
      Vector ind = Vector::Zero(pairs.size());
      for (int32_t j : pairs.PairsOfState(s)) ind(j) = 1.0;
      ind.normalize();
      const Matrix& phi = eco_q->phi;
      EXPECT_NEAR((phi.transpose() * ind).norm(), 1.0, 1e-10) << "s=" << s;
    }
  }
}

TEST(EcoQ, RankIsAtMostTheNumberOfParametersWithFewFeatures) {
  constexpr int32_t kS = 8, kA = 3, kF = 2;
  auto policy = BoltzmannPolicy::Create(RandomMatrix(kS, kF, 17), kA, 0.1);
  ASSERT_TRUE(policy.ok());
  const Vector theta = RandomMatrix(kA * kF, 1, 19).col(0);
  FiniteDataset dataset;
  dataset.num_states = kS;
  dataset.num_actions = kA;
  dataset.episodes.resize(1);
  for (int32_t s = 0; s < kS; ++s)
    for (int32_t a = 0; a < kA; ++a)
      if ((s + a) % 3 != 0 || s == 0) dataset.episodes[0].steps.push_back({s, a});
  const VisitedPairs pairs = VisitedPairs::FromDataset(dataset);
  const Matrix pi = policy->ProbabilityTable(theta);
  const Vector delta =
      EstimateOccupancy(pairs, dataset, OccupancyEstimator::kStateTimesPolicy, pi);
  const ScoreMatrix scores = ComputeScores(*policy, theta, pairs);
  ASSERT_EQ(scores.scores.cols(), kA * kF);
  auto eco_q = ComputeEcoQ(scores.scores, delta, kA * kF);
  ASSERT_TRUE(eco_q.ok()) << eco_q.status();
  EXPECT_EQ(eco_q->summary.num_params, kA * kF);
  EXPECT_LE(eco_q->summary.policy_rank, kA * kF);
  // sum_b c_b = 0 for every pair: the score lies in a (|A| - 1) F subspace.
  EXPECT_LE(eco_q->summary.policy_rank, (kA - 1) * kF);
  EXPECT_EQ(eco_q->summary.dimension, pairs.size() - eco_q->summary.policy_rank);
  const Matrix dg = delta.asDiagonal() * scores.scores;
  EXPECT_LE((dg.transpose() * eco_q->phi).norm(), 1e-8 * dg.norm());
}

TEST(EcoQ, ZeroWeightsGiveFullSpace) {
  const Matrix scores = RandomMatrix(4, 2, 3);
  auto eco_q = ComputeEcoQ(scores, Vector::Zero(4), 2);
  ASSERT_TRUE(eco_q.ok()) << eco_q.status();
  EXPECT_EQ(eco_q->summary.policy_rank, 0);
  EXPECT_EQ(eco_q->summary.dimension, 4);
  EXPECT_LT(OrthonormalityError(eco_q->phi), 1e-12);
}

TEST(EcoQ, RejectsBadInputs) {
  const Matrix scores = RandomMatrix(4, 2, 3);
  Vector delta = Vector::Constant(4, 0.25);

  delta(2) = -1e-3;
  auto negative = ComputeEcoQ(scores, delta, 2);
  ASSERT_FALSE(negative.ok());
  ExpectInvalid(negative.status(), "delta");

  delta(2) = std::numeric_limits<double>::quiet_NaN();
  auto nan = ComputeEcoQ(scores, delta, 2);
  ASSERT_FALSE(nan.ok());
  ExpectInvalid(nan.status(), "delta");

  auto mismatch = ComputeEcoQ(scores, Vector::Constant(3, 0.25), 2);
  ASSERT_FALSE(mismatch.ok());
  ExpectInvalid(mismatch.status(), "delta: size 3");

  Matrix bad_scores = scores;
  bad_scores(1, 1) = std::numeric_limits<double>::infinity();
  auto bad = ComputeEcoQ(bad_scores, Vector::Constant(4, 0.25), 2);
  ASSERT_FALSE(bad.ok());
  ExpectInvalid(bad.status(), "scores");

  auto empty = ComputeEcoQ(Matrix(0, 2), Vector(0), 0);
  ASSERT_FALSE(empty.ok());
  ExpectInvalid(empty.status(), "scores");

  for (double tol : {0.0, 1.0, -1e-6, std::numeric_limits<double>::quiet_NaN()}) {
    EcoQOptions options;
    options.relative_tolerance = tol;
    auto r = ComputeEcoQ(scores, Vector::Constant(4, 0.25), 2, options);
    ASSERT_FALSE(r.ok()) << "tolerance " << tol;
    ExpectInvalid(r.status(), "eco_q.relative_tolerance");
  }
}

// A hand-built dataset (3 states, 2 actions, gamma 0.9):
//   episode 0 (terminated): (0,0) (1,1) (0,0) (2,0)   -> absorbing
//   episode 1 (truncated):  (0,0) (1,1) (1,0)
// D = {j0 (0,0), j1 (1,0), j2 (1,1), j3 (2,0)}; state 1 is fully visited.
//   P_hat(.|0,0): state 1 twice, state 2 once  -> 2/3, 1/3
//   P_hat(.|1,1): state 0 once, state 1 once   -> 1/2, 1/2
//   (2,0): one counted transition, to the absorbing state (zero value)
//   (1,0): last step of a truncated episode, no counted transition
struct HandBuilt {
  FiniteDataset dataset;
  Matrix pi;
};

HandBuilt MakeHandBuilt() {
  HandBuilt h;
  h.dataset.num_states = 3;
  h.dataset.num_actions = 2;
  h.dataset.gamma = 0.9;
  h.dataset.episodes.resize(2);
  h.dataset.episodes[0].steps = {{0, 0}, {1, 1}, {0, 0}, {2, 0}};
  h.dataset.episodes[0].terminated = true;
  h.dataset.episodes[1].steps = {{0, 0}, {1, 1}, {1, 0}};
  h.dataset.episodes[1].terminated = false;
  h.pi.resize(3, 2);
  h.pi << 0.3, 0.7,
          0.6, 0.4,
          0.2, 0.8;
  return h;
}

TEST(EcoR, HandBuiltPairsAreSortedByStateThenAction) {
  const HandBuilt h = MakeHandBuilt();
  ASSERT_TRUE(ValidateDataset(h.dataset).ok());
  const VisitedPairs pairs = VisitedPairs::FromDataset(h.dataset);
  ASSERT_EQ(pairs.size(), 4);
  EXPECT_EQ(pairs.Find(0, 0), 0);
  EXPECT_EQ(pairs.Find(1, 0), 1);
  EXPECT_EQ(pairs.Find(1, 1), 2);
  EXPECT_EQ(pairs.Find(2, 0), 3);
  EXPECT_EQ(pairs.Find(0, 1), -1);
  EXPECT_EQ(pairs.visits(0), 3);
  EXPECT_EQ(pairs.visits(2), 2);
}

TEST(EcoR, ModelFreeOperatorRowsSumToOneMinusVisitedPolicyMass) {
  const HandBuilt h = MakeHandBuilt();
  const VisitedPairs pairs = VisitedPairs::FromDataset(h.dataset);
  const Matrix a = Matrix(ModelFreeShapingOperator(pairs, h.pi));
  Matrix expected(4, 4);
  expected << 0.7, 0, 0, 0,
              0, 0.4, -0.4, 0,
              0, -0.6, 0.6, 0,
              0, 0, 0, 0.8;
  EXPECT_LT((a - expected).lpNorm<Eigen::Infinity>(), 1e-15) << a;
  for (int32_t j = 0; j < pairs.size(); ++j) {
    double visited_mass = 0.0;
    const int32_t s = pairs.state(j);
    for (int32_t jp : pairs.PairsOfState(s)) visited_mass += h.pi(s, pairs.action(jp));
    EXPECT_NEAR(a.row(j).sum(), 1.0 - visited_mass, 1e-15) << "row " << j;
  }
  // State 1 is fully visited: A 1_s = 0 (constant shaping on s is invisible).
  Vector one_s = Vector::Zero(4);
  one_s(1) = one_s(2) = 1.0;
  EXPECT_LT((a * one_s).norm(), 1e-15);
}

TEST(EcoR, ModelFreeOperatorAnnihilatesFullyVisitedStatesOnTaxi) {
  const TaxiCase& c = GetTaxiCase(0.1);
  const SparseMatrix a = ModelFreeShapingOperator(*c.pairs, c.pi);
  int32_t checked = 0;
  for (int32_t s : c.pairs->states()) {
    const auto& js = c.pairs->PairsOfState(s);
    Vector one_s = Vector::Zero(c.pairs->size());
    double mass = 0.0;
    for (int32_t j : js) {
      one_s(j) = 1.0;
      mass += c.pi(s, c.pairs->action(j));
    }
    const Vector r = a * one_s;
    // In general A 1_s = (1 - mass) 1_s; zero when all of s's actions are in D.
    EXPECT_LT((r - (1.0 - mass) * one_s).norm(), 1e-12) << "s=" << s;
    if (static_cast<int32_t>(js.size()) == taxi::kNumActions) {
      EXPECT_LT(r.norm(), 1e-12) << "s=" << s;
      ++checked;
    }
  }
  EXPECT_EQ(checked, c.fully_visited);
  EXPECT_GT(checked, 0);  // eps = 0.1 explores: some states have all 6 actions
}

TEST(EcoR, ModelBasedOperatorHasTheEmpiricalTransitionsOfTheHandBuiltData) {
  const HandBuilt h = MakeHandBuilt();
  const VisitedPairs pairs = VisitedPairs::FromDataset(h.dataset);
  int32_t missing = -1;
  const Matrix a = Matrix(ModelBasedBellmanOperator(pairs, h.dataset, h.pi, &missing));
  EXPECT_EQ(missing, 1);  // (1, 0), the truncated episode's last step
  const double g = 0.9;
  Matrix expected = Matrix::Identity(4, 4);
  // Row j0 = (0,0): 2/3 to state 1 (pairs j1, j2), 1/3 to state 2 (pair j3).
  expected(0, 1) = -g * (2.0 / 3.0) * 0.6;
  expected(0, 2) = -g * (2.0 / 3.0) * 0.4;
  expected(0, 3) = -g * (1.0 / 3.0) * 0.2;
  // Row j2 = (1,1): 1/2 to state 0 (pair j0), 1/2 to state 1 (j1, j2).
  expected(2, 0) = -g * 0.5 * 0.3;
  expected(2, 1) = -g * 0.5 * 0.6;
  expected(2, 2) = 1.0 - g * 0.5 * 0.4;
  // Rows j1 (no transition) and j3 (to the absorbing state): identity.
  EXPECT_LT((a - expected).lpNorm<Eigen::Infinity>(), 1e-15) << "got\n" << a << "\nexpected\n"
                                                              << expected;
  // Row sums = 1 - gamma sum_s' P_hat(s'|s,a) sum_{visited a'} pi(a'|s').
  EXPECT_NEAR(a.row(0).sum(), 1.0 - g * ((2.0 / 3.0) * 1.0 + (1.0 / 3.0) * 0.2), 1e-15);
  EXPECT_NEAR(a.row(2).sum(), 1.0 - g * (0.5 * 0.3 + 0.5 * 1.0), 1e-15);
  EXPECT_NEAR(a.row(1).sum(), 1.0, 0.0);
  EXPECT_NEAR(a.row(3).sum(), 1.0, 0.0);
}

TEST(EcoR, ModelBasedOperatorRowSumsMatchEmpiricalMassOnTaxi) {
  const TaxiCase& c = GetTaxiCase(0.1);
  const VisitedPairs& pairs = *c.pairs;
  const Matrix a = Matrix(ModelBasedBellmanOperator(pairs, c.dataset, c.pi));
  // Recount the transitions here.
  std::vector<std::map<int32_t, double>> next(pairs.size());
  std::vector<double> total(pairs.size(), 0.0);
  for (const Episode& e : c.dataset.episodes) {
    for (size_t t = 0; t < e.steps.size(); ++t) {
      const int32_t j = pairs.Find(e.steps[t].state, e.steps[t].action);
      if (t + 1 < e.steps.size()) {
        next[j][e.steps[t + 1].state] += 1.0;
        total[j] += 1.0;
      } else if (e.terminated) {
        total[j] += 1.0;
      }
    }
  }
  for (int32_t j = 0; j < pairs.size(); ++j) {
    double mass = 0.0;  // sum_s' P_hat(s'|j) sum_{visited a'} pi(a'|s')
    double self = 0.0;  // P_hat(s_j|j) pi(a_j|s_j)
    for (const auto& [sp, n] : next[j]) {
      double visited = 0.0;
      for (int32_t jp : pairs.PairsOfState(sp)) visited += c.pi(sp, pairs.action(jp));
      mass += n / total[j] * visited;
      if (sp == pairs.state(j)) self = n / total[j] * c.pi(sp, pairs.action(j));
    }
    EXPECT_NEAR(a.row(j).sum(), 1.0 - c.dataset.gamma * mass, 1e-12) << "row " << j;
    EXPECT_NEAR(a(j, j), 1.0 - c.dataset.gamma * self, 1e-12) << "row " << j;
  }
}

TEST(EcoR, RejectsSizeMismatchAndBadTolerance) {
  const HandBuilt h = MakeHandBuilt();
  const VisitedPairs pairs = VisitedPairs::FromDataset(h.dataset);
  const SparseMatrix op = ModelFreeShapingOperator(pairs, h.pi);
  auto mismatch = ComputeEcoR(op, RandomMatrix(5, 2, 1));
  ASSERT_FALSE(mismatch.ok());
  ExpectInvalid(mismatch.status(), "Phi has 5 rows");
  for (double tol : {0.0, 1.0, 2.0, std::numeric_limits<double>::quiet_NaN()}) {
    EcoROptions options;
    options.relative_tolerance = tol;
    auto r = ComputeEcoR(op, RandomMatrix(4, 2, 1), options);
    ASSERT_FALSE(r.ok()) << "tolerance " << tol;
    ExpectInvalid(r.status(), "eco_r.relative_tolerance");
  }
  auto mode = ParseEcoRMode("model-ish");
  ASSERT_FALSE(mode.ok());
  ExpectInvalid(mode.status(), "eco_r.mode");
}

// With a progress callback the SVD runs on an abandonable thread: the same
// Psi bit for bit when nothing cancels; a cancel while it runs returns
// Cancelled at the first poll and the abandoned SVD then ends alone.
TEST(EcoR, PolledSvdMatchesInlineAndCancelReturnsAtTheFirstPoll) {
  const HandBuilt h = MakeHandBuilt();
  const VisitedPairs pairs = VisitedPairs::FromDataset(h.dataset);
  const SparseMatrix op = ModelFreeShapingOperator(pairs, h.pi);
  const Matrix phi = RandomMatrix(4, 3, 7);
  auto inline_r = ComputeEcoR(op, phi);
  auto polled = ComputeEcoR(op, phi, {}, [](const Progress&) { return true; });
  ASSERT_TRUE(inline_r.ok() && polled.ok());
  EXPECT_EQ(inline_r->psi, polled->psi);
  EXPECT_EQ(inline_r->summary.singular_values, polled->summary.singular_values);

  // 1500 x 300: the SVD takes far longer than the 20 ms poll interval.
  const int32_t baseline = RunningAbandonableCalls();
  SparseMatrix ident(1500, 1500);
  ident.setIdentity();
  std::string message;
  auto cancelled = ComputeEcoR(ident, RandomMatrix(1500, 300, 8), {}, [&](const Progress& p) {
    message = p.phase + ": " + p.message;
    return false;
  });
  EXPECT_EQ(cancelled.status().code(), absl::StatusCode::kCancelled) << cancelled.status();
  EXPECT_EQ(message, "eco_r: SVD of A Phi");
  while (RunningAbandonableCalls() > baseline)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
}

TEST(EcoR, EmptyPhiGivesEmptyPsi) {
  const HandBuilt h = MakeHandBuilt();
  const VisitedPairs pairs = VisitedPairs::FromDataset(h.dataset);
  auto r = ComputeEcoR(ModelFreeShapingOperator(pairs, h.pi), Matrix(4, 0));
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->psi.rows(), 4);
  EXPECT_EQ(r->psi.cols(), 0);
  EXPECT_EQ(r->summary.dimension, 0);
}

TEST(EcoR, ModeNamesRoundTrip) {
  for (EcoRMode mode : {EcoRMode::kModelFree, EcoRMode::kModelBased}) {
    auto parsed = ParseEcoRMode(EcoRModeName(mode));
    ASSERT_TRUE(parsed.ok());
    EXPECT_EQ(*parsed, mode);
  }
}

// --- ComputeScoreRangeByQr: the bootstrap replicates' range ---------------

// ComputeScoreRange (the SVD) and ComputeScoreRangeByQr of the same scores.
struct SvdAndQrRanges {
  ScoreRangeResult svd;
  ScoreRangeResult qr;
};

absl::StatusOr<SvdAndQrRanges> SvdAndQr(const Matrix& scores, const Vector& delta,
                                        int32_t rank_bound) {
  SvdAndQrRanges out;
  CRIRL_ASSIGN_OR_RETURN(out.svd, ComputeScoreRange(scores, delta, rank_bound));
  CRIRL_ASSIGN_OR_RETURN(out.qr, ComputeScoreRangeByQr(scores, delta, rank_bound));
  return out;
}

// `qr` against `svd` on the same scores: the QR certified the rank itself,
// both found `rank`, and the QR's range is orthonormal and the SVD's subspace
// (equal orthogonal projectors).
void ExpectTheSvdsRankAndRange(const ScoreRangeResult& svd, const ScoreRangeResult& qr,
                               int32_t rank) {
  EXPECT_TRUE(qr.summary.rank_from_qr);
  EXPECT_EQ(svd.summary.policy_rank, rank);
  EXPECT_EQ(qr.summary.policy_rank, rank);
  ASSERT_EQ(qr.range.cols(), rank);
  EXPECT_LT((qr.range.transpose() * qr.range - Matrix::Identity(rank, rank)).cwiseAbs().maxCoeff(),
            1e-12);
  const Matrix p_svd = svd.range * svd.range.transpose();
  const Matrix p_qr = qr.range * qr.range.transpose();
  EXPECT_LT((p_svd - p_qr).cwiseAbs().maxCoeff(), 1e-10);
}

TEST(ScoreRangeByQr, SameRankAndRangeAsTheSvdOnRankDeficientScores) {
  // 60 pairs, 20 parameters, rank 8 (as Taxi's scores, whose rank is below k).
  const Matrix scores = testutil::RandomMatrix(60, 8, 1) * testutil::RandomMatrix(8, 20, 2);
  const Vector delta = testutil::RandomVector(60, 3).cwiseAbs().array() + 0.1;
  auto ranges = SvdAndQr(scores, delta, 20);
  ASSERT_TRUE(ranges.ok()) << ranges.status();
  ASSERT_NO_FATAL_FAILURE(ExpectTheSvdsRankAndRange(ranges->svd, ranges->qr, 8));
  EXPECT_FALSE(ranges->svd.summary.rank_from_qr);
  EXPECT_EQ(ranges->qr.summary.dimension, 52);
  EXPECT_TRUE(ranges->qr.summary.singular_values.size() == 0);
  // Bad input is the SVD path's error.
  EXPECT_EQ(ComputeScoreRangeByQr(scores, Vector::Ones(3), 20).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(ScoreRangeByQr, SameRangeAsTheSvdWhenTheRankSpansSeveralReflectorBlocks) {
  // Rank 110 > 2 blocks of 48 reflectors: Q's thin columns are built block by
  // block on shrinking corners (eco_q.cc ThinQ), the last block partial.
  const Matrix scores = testutil::RandomMatrix(170, 110, 6) * testutil::RandomMatrix(110, 130, 7);
  const Vector delta = testutil::RandomVector(170, 8).cwiseAbs().array() + 0.1;
  auto ranges = SvdAndQr(scores, delta, 130);
  ASSERT_TRUE(ranges.ok()) << ranges.status();
  ASSERT_EQ(ranges->qr.range.rows(), 170);
  ASSERT_NO_FATAL_FAILURE(ExpectTheSvdsRankAndRange(ranges->svd, ranges->qr, 110));
  // The columns are Q's own (not only the same span): those of the explicit
  // product with the pivoted QR's Householder sequence, to round-off.
  const Matrix weighted = delta.asDiagonal() * scores;
  Eigen::ColPivHouseholderQR<Matrix> reference(weighted);
  const Matrix q = reference.householderQ().setLength(110) * Matrix::Identity(170, 110);
  EXPECT_LT((ranges->qr.range - q).cwiseAbs().maxCoeff(), 1e-13);
}

// Softmax-like scores: row j = kron(c_j, zeta_j) with sum(c_j) = 0 (c_j =
// e_a - pi(.|s) for a Boltzmann policy), |A| = num_actions blocks of width
// num_features; zeta_j from `rank_features` directions so the rank is
// below (|A| - 1) num_features.
Matrix SoftmaxLikeScores(int64_t num_pairs, int64_t num_actions, int64_t num_features,
                         int64_t rank_features, uint64_t seed) {
  const Matrix c = testutil::RandomMatrix(num_pairs, num_actions, seed);
  const Matrix zeta = testutil::RandomMatrix(num_pairs, rank_features, seed + 1) *
                      testutil::RandomMatrix(rank_features, num_features, seed + 2);
  Matrix scores(num_pairs, num_actions * num_features);
  for (int64_t j = 0; j < num_pairs; ++j) {
    const Vector cj = c.row(j).transpose().array() - c.row(j).mean();
    for (int64_t a = 0; a < num_actions; ++a)
      scores.row(j).segment(a * num_features, num_features) = cj(a) * zeta.row(j);
  }
  return scores;
}

TEST(ScoreRangeByQr, SoftmaxBlocksGiveTheSvdsRankAndRangeFromFewerColumns) {
  // 6 actions x 20 features = 120 columns; the blocks sum to zero, so the
  // rank is at most 5 x 12 = 60 (12 feature directions).
  const Matrix scores = SoftmaxLikeScores(150, 6, 20, 12, 9);
  const Vector delta = testutil::RandomVector(150, 12).cwiseAbs().array() + 0.1;
  auto svd = ComputeScoreRange(scores, delta, 120);
  auto plain = ComputeScoreRangeByQr(scores, delta, 120);
  auto reduced = ComputeScoreRangeByQr(scores, delta, 120, {}, 6);
  ASSERT_TRUE(svd.ok()) << svd.status();
  ASSERT_TRUE(plain.ok()) << plain.status();
  ASSERT_TRUE(reduced.ok()) << reduced.status();
  ASSERT_NO_FATAL_FAILURE(ExpectTheSvdsRankAndRange(*svd, *reduced, 60));
  EXPECT_EQ(plain->summary.policy_rank, 60);
  EXPECT_EQ(reduced->summary.num_params, 120);
  EXPECT_EQ(reduced->summary.dimension, 90);
  const Matrix p_svd = svd->range * svd->range.transpose();
  EXPECT_LT((p_svd - plain->range * plain->range.transpose()).cwiseAbs().maxCoeff(), 1e-10);
}

TEST(ScoreRangeByQr, BlocksThatDoNotSumToZeroSendTheCallToTheSvd) {
  // A claim of 2 action blocks on scores without the structure: the blocks'
  // mean is not round-off, the widened bounds cannot separate, and the
  // answer is the SVD's, rank 8 and all.
  const Matrix scores = testutil::RandomMatrix(60, 8, 1) * testutil::RandomMatrix(8, 20, 2);
  const Vector delta = testutil::RandomVector(60, 3).cwiseAbs().array() + 0.1;
  auto svd = ComputeScoreRange(scores, delta, 20);
  auto qr = ComputeScoreRangeByQr(scores, delta, 20, {}, 2);
  ASSERT_TRUE(svd.ok()) << svd.status();
  ASSERT_TRUE(qr.ok()) << qr.status();
  EXPECT_FALSE(qr->summary.rank_from_qr);
  EXPECT_EQ(qr->summary.policy_rank, 8);
  EXPECT_EQ((qr->range - svd->range).cwiseAbs().maxCoeff(), 0.0);
  // A block count that does not divide the columns is refused, by name.
  auto bad = ComputeScoreRangeByQr(scores, delta, 20, {}, 3);
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(bad.status().message()), testing::HasSubstr("num_action_blocks"));
  EXPECT_EQ(ComputeScoreRangeByQr(scores, delta, 20, {}, 0).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(ScoreRangeByQr, FallsBackToTheSvdWhenASingularValueIsNearTheThreshold) {
  // Singular values 1, 0.5 and 1.05e-10: the third is above the rank rule's
  // threshold (1e-10 sigma_max) but inside the QR bounds' slack
  // (1e-10 ||W||_F = 1.12e-10), so only the SVD can decide it.
  Eigen::HouseholderQR<Matrix> left(testutil::RandomMatrix(10, 3, 4));
  Eigen::HouseholderQR<Matrix> right(testutil::RandomMatrix(3, 3, 5));
  const Matrix u = left.householderQ() * Matrix::Identity(10, 3);
  const Matrix v = right.householderQ() * Matrix::Identity(3, 3);
  const Vector sigma = (Vector(3) << 1.0, 0.5, 1.05e-10).finished();
  const Matrix scores = u * sigma.asDiagonal() * v.transpose();
  auto qr = ComputeScoreRangeByQr(scores, Vector::Ones(10), 3);
  auto svd = ComputeScoreRange(scores, Vector::Ones(10), 3);
  ASSERT_TRUE(qr.ok()) << qr.status();
  ASSERT_TRUE(svd.ok()) << svd.status();
  EXPECT_FALSE(qr->summary.rank_from_qr);
  EXPECT_EQ(qr->summary.policy_rank, 3);
  EXPECT_EQ(qr->summary.singular_values.size(), 3);
  EXPECT_EQ((qr->range - svd->range).cwiseAbs().maxCoeff(), 0.0);
}

}  // namespace
}  // namespace crirl
