// CR-IRL end to end on Taxi (thesis 5.2): first-order optimality of the
// recovered reward under the exact model, basis (in)dependence of the
// second-order criteria, the tr-heu filter, value iteration on the recovered
// reward, summaries, progress/cancellation and input validation.
#include "core/crirl.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iomanip>
#include <iostream>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "core/envs/taxi.h"
#include "core/envs/taxi_expert.h"
#include "core/finite/boltzmann_policy.h"
#include "core/finite/finite_mdp.h"
#include "core/finite/trajectory.h"
#include "core/finite/visited_pairs.h"
#include "core/steps/eco_q.h"
#include "core/steps/eco_r.h"
#include "core/steps/policy_hessian.h"
#include "core/steps/reward_completion.h"
#include "core/steps/reward_selection.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/status_matchers.h"

namespace crirl {
namespace {

using ::crirl::testutil::StatusIs;

using ::testing::ElementsAre;
using ::testing::HasSubstr;

constexpr uint64_t kSeed = 314159;

CrIrlOptions TaxiOptions(double eps, EcoRMode mode = EcoRMode::kModelFree,
                         Criterion criterion = Criterion::kTraceProjection) {
  CrIrlOptions options;
  options.eps = eps;
  options.eco_r.mode = mode;
  options.selection.criterion = criterion;
  options.completion.absorbing_state = taxi::kAbsorbingState;
  return options;
}

// The CR-IRL steps of core/crirl.cc, rebuilt at a given theta so that the
// selection can be rerun on other bases. Heap-allocated: HessianEstimator
// borrows `policy` and `scores`.
struct Pipeline {
  std::unique_ptr<BoltzmannPolicy> policy;
  std::unique_ptr<VisitedPairs> pairs;
  Matrix pi;
  Vector delta;
  ScoreMatrix scores;
  Matrix phi;
  Matrix psi;
  std::optional<HessianEstimator> hessians;
};

std::unique_ptr<Pipeline> BuildPipeline(const FiniteDataset& dataset, const Matrix& features,
                                        double eps, const Vector& theta, EcoRMode mode) {
  auto p = std::make_unique<Pipeline>();
  auto policy = BoltzmannPolicy::Create(features, taxi::kNumActions, eps);
  EXPECT_TRUE(policy.ok()) << policy.status();
  p->policy = std::make_unique<BoltzmannPolicy>(*std::move(policy));
  p->pairs = std::make_unique<VisitedPairs>(VisitedPairs::FromDataset(dataset));
  p->pi = p->policy->ProbabilityTable(theta);
  p->delta = EstimateOccupancy(*p->pairs, dataset, OccupancyEstimator::kStateTimesPolicy, p->pi);
  p->scores = ComputeScores(*p->policy, theta, *p->pairs);
  int32_t full = 0;
  for (int32_t s : p->pairs->states())
    if (static_cast<int32_t>(p->pairs->PairsOfState(s).size()) == taxi::kNumActions) ++full;
  const int32_t bound =
      std::min(static_cast<int32_t>(p->scores.scores.cols()), p->pairs->size() - full);
  auto eco_q = ComputeEcoQ(p->scores.scores, p->delta, bound);
  EXPECT_TRUE(eco_q.ok()) << eco_q.status();
  p->phi = eco_q->phi;
  const SparseMatrix op = mode == EcoRMode::kModelFree
                              ? ModelFreeShapingOperator(*p->pairs, p->pi)
                              : ModelBasedBellmanOperator(*p->pairs, dataset, p->pi);
  EcoROptions eco_r_options;
  eco_r_options.mode = mode;
  auto eco_r = ComputeEcoR(op, p->phi, eco_r_options);
  EXPECT_TRUE(eco_r.ok()) << eco_r.status();
  p->psi = eco_r->psi;
  auto hessians = HessianEstimator::Create(*p->policy, *p->pairs, dataset, p->scores,
                                           int64_t{1} << 27, {});
  EXPECT_TRUE(hessians.ok()) << hessians.status();
  p->hessians.emplace(*std::move(hessians));
  return p;
}

// Data and tr-proj results for one expert, built once per binary.
struct TaxiRun {
  double eps = 0.0;
  int32_t num_episodes = 0;
  taxi::Expert expert;
  Matrix features;
  FiniteDataset dataset;
  std::map<EcoRMode, CrIrlResult> results;  // tr-proj, model-free and model-based
  std::unique_ptr<Pipeline> pipeline;       // model-free at results[kModelFree].theta
  // tr-heu on pipeline->psi, by definiteness ratio.
  std::map<double, absl::StatusOr<SelectionResult>> heuristic;
};

// More than 100 episodes: the M_e are not cached (1000 episodes would take
// 350 MB), and no pipeline is built.
const TaxiRun& GetRun(double eps, int32_t num_episodes = 100) {
  static auto* cache = new std::map<std::pair<double, int32_t>, std::unique_ptr<TaxiRun>>();
  if (auto it = cache->find({eps, num_episodes}); it != cache->end()) return *it->second;
  auto run = std::make_unique<TaxiRun>();
  run->eps = eps;
  run->num_episodes = num_episodes;
  taxi::ExpertOptions eo;
  eo.eps = eps;
  // The values pinned below were measured on the additive 35 features; on
  // the thesis's 40 (issue 11) they have not been re-derived yet, so these
  // tests keep the additive encoding explicitly.
  auto expert = taxi::MakeExpert(eo, taxi::AdditiveFeatures());
  EXPECT_TRUE(expert.ok()) << expert.status();
  run->expert = *std::move(expert);
  run->features = taxi::AdditiveFeatures();
  SamplingOptions so;
  so.num_episodes = num_episodes;
  so.horizon = taxi::kHorizon;
  so.seed = kSeed;
  auto dataset = SampleEpisodes(run->expert.mdp, run->expert.policy, so);
  EXPECT_TRUE(dataset.ok()) << dataset.status();
  run->dataset = *std::move(dataset);
  run->dataset.num_states = taxi::kNumStates;
  run->dataset.num_actions = taxi::kNumActions;
  for (EcoRMode mode : {EcoRMode::kModelFree, EcoRMode::kModelBased}) {
    CrIrlOptions options = TaxiOptions(eps, mode);
    if (num_episodes > 100) options.max_cached_hessian_doubles = 0;
    auto result = SolveFinite(run->dataset, &run->features, options);
    EXPECT_TRUE(result.ok()) << result.status();
    run->results.emplace(mode, *std::move(result));
  }
  if (num_episodes <= 100) {
    run->pipeline = BuildPipeline(run->dataset, run->features, eps,
                                  run->results.at(EcoRMode::kModelFree).theta,
                                  EcoRMode::kModelFree);
  }
  return *cache->emplace(std::make_pair(eps, num_episodes), std::move(run)).first->second;
}

// tr-heu (SelectReward directly) on the 100-episode model-free ECO-R basis.
const absl::StatusOr<SelectionResult>& GetHeuristic(double eps, double ratio) {
  TaxiRun& run = const_cast<TaxiRun&>(GetRun(eps));
  auto it = run.heuristic.find(ratio);
  if (it == run.heuristic.end()) {
    SelectionOptions options;
    options.criterion = Criterion::kTraceHeuristic;
    options.definiteness_ratio = ratio;
    it = run.heuristic
             .emplace(ratio, SelectReward(run.pipeline->psi, *run.pipeline->hessians, options))
             .first;
  }
  return it->second;
}

// grad J(theta) = sum_s d(s) sum_a pi(a|s) grad log pi(a|s) Q(s, a) under
// the exact model (the policy gradient theorem), d and Q exact.
Vector ExactPolicyGradient(const FiniteMdp& mdp, const Matrix& features, double eps,
                           const Vector& theta, const Matrix& reward) {
  auto policy = BoltzmannPolicy::Create(features, mdp.num_actions, eps);
  EXPECT_TRUE(policy.ok()) << policy.status();
  const Matrix pi = policy->ProbabilityTable(theta);
  auto d = DiscountedStateOccupancy(mdp, pi);
  EXPECT_TRUE(d.ok()) << d.status();
  auto pe = EvaluatePolicy(mdp, reward, pi);
  EXPECT_TRUE(pe.ok()) << pe.status();
  const int32_t nf = policy->num_features();
  Vector grad = Vector::Zero(policy->num_params());
  Vector c;
  for (int32_t s = 0; s < mdp.num_states; ++s) {
    if ((*d)(s) == 0.0) continue;
    Vector action_weights = Vector::Zero(mdp.num_actions);
    for (int32_t a = 0; a < mdp.num_actions; ++a) {
      policy->ActionFactors(theta, s, a, &c, nullptr);
      action_weights += pi(s, a) * pe->q(s, a) * c;
    }
    // Score = kron(c, zeta_s), action-major.
    for (int32_t b = 0; b < mdp.num_actions; ++b)
      grad.segment(b * nf, nf) += (*d)(s) * action_weights(b) * features.row(s).transpose();
  }
  return grad;
}

Vector ExactPolicyGradient(const TaxiRun& run, const Vector& theta, const Matrix& reward) {
  return ExactPolicyGradient(run.expert.mdp, run.features, run.eps, theta, reward);
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

struct GradientComparison {
  double recovered = 0.0;
  double median_random = 0.0;
  double ratio = 0.0;
};

GradientComparison CompareGradients(const TaxiRun& run, EcoRMode mode) {
  const CrIrlResult& result = run.results.at(mode);
  const VisitedPairs pairs = VisitedPairs::FromDataset(run.dataset);
  GradientComparison out;
  out.recovered = ExactPolicyGradient(run, result.theta, *result.table).norm();
  std::mt19937_64 rng(kSeed + 7);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<double> norms;
  const CrIrlOptions options = TaxiOptions(run.eps, mode);
  for (int32_t r = 0; r < 20; ++r) {
    Vector random(pairs.size());
    for (Eigen::Index j = 0; j < random.size(); ++j) random(j) = normal(rng);
    random *= result.reward.norm() / random.norm();
    CompletionSummary cs;
    auto table = CompleteReward(pairs, random, taxi::kNumStates, taxi::kNumActions,
                                options.completion, &cs);
    EXPECT_TRUE(table.ok()) << table.status();
    norms.push_back(ExactPolicyGradient(run, result.theta, *table).norm());
  }
  out.median_random = Median(norms);
  out.ratio = out.recovered / out.median_random;
  return out;
}

class TaxiCrIrlTest : public ::testing::TestWithParam<double> {};

INSTANTIATE_TEST_SUITE_P(Eps, TaxiCrIrlTest, ::testing::Values(0.0, 0.1));

void PrintComparison(const TaxiRun& run, EcoRMode mode, const GradientComparison& g) {
  std::cout << "Taxi eps=" << run.eps << " N=" << run.num_episodes << " "
            << EcoRModeName(mode) << ": ||grad J(recovered)||=" << g.recovered
            << " median ||grad J(random)||=" << g.median_random << " ratio=" << g.ratio
            << "\n";
}

// With 100 episodes D covers only part of S x A (|D| ~ 800 of 3006 pairs at
// eps 0.1, and most visited states have only 1-2 of their 6 actions in D),
// delta is estimated and the completion gives every unvisited pair the
// minimum: the exact gradient of the recovered reward is then NOT clearly
// smaller than that of random rewards of the same norm and completion.
// Measured ratios ||grad J(recovered)|| / median ||grad J(random)||:
//   eps 0:   model-free 0.94, model-based 0.44
//   eps 0.1: model-free 1.27, model-based 0.77
// (with unvisited_penalty 0 instead of the minimum, eps 0.1 gives 0.67 and
// 0.16). Pinned loosely as a regression check; the property itself is
// asserted with more data below (RecoveredRewardGradientShrinksWithData).
TEST_P(TaxiCrIrlTest, RecoveredRewardExactPolicyGradientAtHundredEpisodes) {
  const TaxiRun& run = GetRun(GetParam());
  for (EcoRMode mode : {EcoRMode::kModelFree, EcoRMode::kModelBased}) {
    const GradientComparison g = CompareGradients(run, mode);
    PrintComparison(run, mode, g);
    RecordProperty(std::string("gradient_ratio_") + std::string(EcoRModeName(mode)),
                   std::to_string(g.ratio));
    EXPECT_GT(g.median_random, 0.0);
    // Since the expert's ties are broken by the features (issue 11), eps 0.1
    // model-based measured 1.09 (was 0.77).
    EXPECT_LT(g.ratio, mode == EcoRMode::kModelBased ? 1.3 : 1.6) << EcoRModeName(mode);
  }
}

// 1000 episodes at eps 0.1 (|D| ~ 1500, 142 fully visited states): the
// recovered reward is close to first-order optimal in the exact model.
// Measured ratios: model-free 0.20, model-based 0.24.
TEST(TaxiCrIrl, RecoveredRewardGradientShrinksWithData) {
  const TaxiRun& small = GetRun(0.1);
  const TaxiRun& large = GetRun(0.1, 1000);
  for (EcoRMode mode : {EcoRMode::kModelFree, EcoRMode::kModelBased}) {
    const GradientComparison g = CompareGradients(large, mode);
    PrintComparison(large, mode, g);
    RecordProperty(std::string("gradient_ratio_1000_") + std::string(EcoRModeName(mode)),
                   std::to_string(g.ratio));
    EXPECT_LT(g.ratio, 0.5) << EcoRModeName(mode);
    EXPECT_LT(g.ratio, CompareGradients(small, mode).ratio) << EcoRModeName(mode);
  }
}

// A small MDP where everything can be made exact: random dynamics (6 states,
// 3 actions, 3 successors per pair), 2 random policy features, eps 0.2.
struct SmallMdp {
  FiniteMdp mdp;
  Matrix features;
  double eps = 0.2;
  Vector theta;
};

SmallMdp MakeSmallMdp() {
  constexpr int32_t kS = 6, kA = 3;
  SmallMdp m;
  std::mt19937_64 rng(kSeed + 3);
  std::uniform_real_distribution<double> uniform(0.1, 1.0);
  std::normal_distribution<double> normal(0.0, 1.0);
  m.mdp.num_states = kS;
  m.mdp.num_actions = kA;
  m.mdp.gamma = 0.9;
  m.mdp.transitions.resize(kS * kA);
  for (int32_t i = 0; i < kS * kA; ++i) {
    const int32_t first = static_cast<int32_t>(rng() % kS);
    double w[3] = {uniform(rng), uniform(rng), uniform(rng)};
    const double total = w[0] + w[1] + w[2];
    for (int32_t k = 0; k < 3; ++k)
      m.mdp.transitions[i].push_back({(first + 2 * k) % kS, w[k] / total});
  }
  m.mdp.reward = Matrix(kS, kA);
  for (int32_t s = 0; s < kS; ++s)
    for (int32_t a = 0; a < kA; ++a) m.mdp.reward(s, a) = normal(rng);
  m.mdp.initial = Vector::Constant(kS, 1.0 / kS);
  m.features = Matrix(kS, 2);
  for (int32_t s = 0; s < kS; ++s) m.features.row(s) << 1.0 + normal(rng), normal(rng);
  m.theta = Vector(kA * 2);
  for (Eigen::Index i = 0; i < m.theta.size(); ++i) m.theta(i) = normal(rng);
  EXPECT_TRUE(m.mdp.Validate().ok()) << m.mdp.Validate();
  return m;
}

Matrix AsTable(const VisitedPairs& pairs, const Vector& reward, int32_t ns, int32_t na) {
  Matrix table = Matrix::Zero(ns, na);
  for (int32_t j = 0; j < pairs.size(); ++j) table(pairs.state(j), pairs.action(j)) = reward(j);
  return table;
}

double MedianRandomGradient(const SmallMdp& m, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<double> norms;
  for (int32_t r = 0; r < 20; ++r) {
    Matrix table(m.mdp.num_states, m.mdp.num_actions);
    for (Eigen::Index i = 0; i < table.size(); ++i) table(i) = normal(rng);
    table /= table.norm();
    norms.push_back(ExactPolicyGradient(m.mdp, m.features, m.eps, m.theta, table).norm());
  }
  return Median(norms);
}

// With every pair in D, the exact occupancy and the exact model, every reward
// in span(Psi) -- model-based (4.12) and model-free (4.14) -- leaves the
// policy exactly first-order optimal: Q^pi_R is an ECO-Q, G^T D Q = 0.
TEST(SmallMdpCrIrl, ExactOccupancyAndModelGiveZeroPolicyGradient) {
  const SmallMdp m = MakeSmallMdp();
  const int32_t ns = m.mdp.num_states, na = m.mdp.num_actions;
  auto policy = BoltzmannPolicy::Create(m.features, na, m.eps);
  ASSERT_TRUE(policy.ok());
  const Matrix pi = policy->ProbabilityTable(m.theta);
  FiniteDataset all_pairs;
  all_pairs.num_states = ns;
  all_pairs.num_actions = na;
  all_pairs.gamma = m.mdp.gamma;
  all_pairs.episodes.resize(1);
  for (int32_t s = 0; s < ns; ++s)
    for (int32_t a = 0; a < na; ++a) all_pairs.episodes[0].steps.push_back({s, a});
  const VisitedPairs pairs = VisitedPairs::FromDataset(all_pairs);
  ASSERT_EQ(pairs.size(), ns * na);
  auto d = DiscountedStateOccupancy(m.mdp, pi);
  ASSERT_TRUE(d.ok());
  Vector delta(pairs.size());
  for (int32_t j = 0; j < pairs.size(); ++j)
    delta(j) = (*d)(pairs.state(j)) * pi(pairs.state(j), pairs.action(j));
  const ScoreMatrix scores = ComputeScores(*policy, m.theta, pairs);
  ASSERT_EQ(scores.scores.cols(), policy->num_params());
  auto eco_q = ComputeEcoQ(scores.scores, delta, std::min(policy->num_params(), pairs.size() - ns));
  ASSERT_TRUE(eco_q.ok()) << eco_q.status();
  // (|A| - 1) F = 4 = rank; 18 - 4 ECO-Q.
  EXPECT_EQ(eco_q->summary.policy_rank, (na - 1) * 2);
  // Exact Bellman operator I - gamma P pi over all pairs (pair j = s |A| + a).
  std::vector<Eigen::Triplet<double>> trip;
  for (int32_t s = 0; s < ns; ++s) {
    for (int32_t a = 0; a < na; ++a) {
      const int32_t j = pairs.Find(s, a);
      trip.emplace_back(j, j, 1.0);
      for (const auto& [sp, prob] : m.mdp.transitions[s * na + a])
        for (int32_t ap = 0; ap < na; ++ap)
          trip.emplace_back(j, pairs.Find(sp, ap), -m.mdp.gamma * prob * pi(sp, ap));
    }
  }
  SparseMatrix exact_op(pairs.size(), pairs.size());
  exact_op.setFromTriplets(trip.begin(), trip.end());
  const double scale = MedianRandomGradient(m, kSeed + 5);
  ASSERT_GT(scale, 1e-3);
  for (EcoRMode mode : {EcoRMode::kModelBased, EcoRMode::kModelFree}) {
    EcoROptions options;
    options.mode = mode;
    auto eco_r = ComputeEcoR(
        mode == EcoRMode::kModelBased ? exact_op : ModelFreeShapingOperator(pairs, pi),
        eco_q->phi, options);
    ASSERT_TRUE(eco_r.ok()) << eco_r.status();
    // Model-free loses the 6 state indicators (every state fully visited).
    EXPECT_EQ(eco_r->summary.dimension,
              eco_q->summary.dimension - (mode == EcoRMode::kModelFree ? ns : 0));
    double worst = 0.0;
    for (Eigen::Index i = 0; i < eco_r->psi.cols(); ++i) {
      const Matrix table = AsTable(pairs, eco_r->psi.col(i), ns, na);
      worst = std::max(worst,
                       ExactPolicyGradient(m.mdp, m.features, m.eps, m.theta, table).norm());
    }
    std::cout << "small MDP exact " << EcoRModeName(mode) << ": p=" << eco_r->psi.cols()
              << " max ||grad J(psi_i)|| = " << worst << " (random rewards: " << scale
              << ")\n";
    EXPECT_LT(worst, 1e-10 * scale) << EcoRModeName(mode);
  }
}

// The same MDP through SolveFinite from sampled episodes (every pair visited,
// theta given): only the occupancy / transition estimates separate the
// recovered reward from first-order optimality.
TEST(SmallMdpCrIrl, SampledPipelineIsNearlyFirstOrderOptimal) {
  const SmallMdp m = MakeSmallMdp();
  auto policy = BoltzmannPolicy::Create(m.features, m.mdp.num_actions, m.eps);
  ASSERT_TRUE(policy.ok());
  SamplingOptions so;
  so.num_episodes = 2000;
  so.horizon = 60;
  so.seed = kSeed + 9;
  auto dataset = SampleEpisodes(m.mdp, policy->ProbabilityTable(m.theta), so);
  ASSERT_TRUE(dataset.ok()) << dataset.status();
  const double scale = MedianRandomGradient(m, kSeed + 5);
  for (EcoRMode mode : {EcoRMode::kModelBased, EcoRMode::kModelFree}) {
    CrIrlOptions options;
    options.eps = m.eps;
    options.theta = m.theta;
    options.eco_r.mode = mode;
    auto result = SolveFinite(*dataset, &m.features, options);
    ASSERT_TRUE(result.ok()) << result.status();
    ASSERT_EQ(result->summary.num_pairs, m.mdp.num_states * m.mdp.num_actions);
    ASSERT_TRUE(result->table.has_value());
    const double g =
        ExactPolicyGradient(m.mdp, m.features, m.eps, m.theta, *result->table).norm();
    std::cout << "small MDP sampled " << EcoRModeName(mode) << ": ||grad J(recovered)|| = " << g
              << " median random " << scale << " ratio " << g / scale << "\n";
    RecordProperty(std::string("small_mdp_ratio_") + std::string(EcoRModeName(mode)),
                   std::to_string(g / scale));
    EXPECT_LT(g / scale, 0.2) << EcoRModeName(mode);
  }
}

TEST_P(TaxiCrIrlTest, CompletionOfTheRecoveredRewardMatchesTheTable) {
  const TaxiRun& run = GetRun(GetParam());
  for (const auto& [mode, result] : run.results) {
    const VisitedPairs pairs = VisitedPairs::FromDataset(run.dataset);
    CompletionSummary cs;
    auto table = CompleteReward(pairs, result.reward, taxi::kNumStates, taxi::kNumActions,
                                TaxiOptions(run.eps).completion, &cs);
    ASSERT_TRUE(table.ok()) << table.status();
    EXPECT_EQ(*table, *result.table) << EcoRModeName(mode);
  }
}

// Psi Q for a random orthogonal Q, as a product of three Householder
// reflections (cheap for p ~ 600, exactly orthogonal).
Matrix RandomlyRotated(const Matrix& psi, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  Matrix rotated = psi;
  for (int32_t r = 0; r < 3; ++r) {
    Vector v(psi.cols());
    for (Eigen::Index i = 0; i < v.size(); ++i) v(i) = normal(rng);
    v.normalize();
    rotated -= 2.0 * (rotated * v) * v.transpose();
  }
  return rotated;
}

TEST_P(TaxiCrIrlTest, TraceProjectionIsIndependentOfTheEcoRBasis) {
  const TaxiRun& run = GetRun(GetParam());
  const Pipeline& p = *run.pipeline;
  const int64_t dim = p.psi.cols();
  ASSERT_GT(dim, 1);
  const Matrix rotated = RandomlyRotated(p.psi, kSeed + 11);
  ASSERT_LT((rotated.transpose() * rotated - Matrix::Identity(dim, dim)).lpNorm<Eigen::Infinity>(),
            1e-10);
  ASSERT_GT((rotated - p.psi).norm(), 1.0);  // really a different basis
  SelectionOptions proj;
  auto a = SelectReward(p.psi, *p.hessians, proj);
  auto b = SelectReward(rotated, *p.hessians, proj);
  ASSERT_TRUE(a.ok()) << a.status();
  ASSERT_TRUE(b.ok()) << b.status();
  const double change = (a->reward - b->reward).norm() / a->reward.norm();
  std::cout << "Taxi eps=" << run.eps << " tr-proj: p=" << dim
            << " relative change under rotation " << change << "\n";
  EXPECT_LT(change, 1e-10);
  EXPECT_NEAR(a->reward.norm(), 1.0, 1e-12);
  // And it is what SolveFinite returned.
  EXPECT_LT((a->reward - run.results.at(EcoRMode::kModelFree).reward).norm(), 1e-10);
  // The weights are basis coordinates: different, with the same image.
  EXPECT_GT((a->summary.weights - b->summary.weights).norm(), 1e-3);
  EXPECT_LT((p.psi * a->summary.weights - rotated * b->summary.weights).norm(), 1e-10);
}

// Measured at 100 episodes: the most nearly semidefinite ECO-R feature has
// min(|lmin|, |lmax|) / max(|lmin|, |lmax|) = 0.113 (eps 0.1) and 0.153
// (eps 0), so the default ratio 0.1 keeps none of the 606 (393) features and
// tr-heu fails with the documented diagnostic. Ratio 0.5 keeps 79 and flips
// 91 of 606 at eps 0.1.
constexpr double kLooseRatio = 0.5;

TEST(TaxiCrIrl, TraceHeuristicAtDefaultRatioKeepsNoneAndPointsToTraceProjection) {
  const auto& heu = GetHeuristic(0.1, 0.1);
  ASSERT_FALSE(heu.ok()) << "kept " << heu->summary.kept << " flipped " << heu->summary.flipped
                         << ": update the comment above and the report";
  std::cout << "Taxi eps=0.1 tr-heu ratio 0.1: " << heu.status() << "\n";
  EXPECT_THAT(heu.status(), StatusIs(absl::StatusCode::kFailedPrecondition));
  EXPECT_THAT(heu.status().message(), HasSubstr("kept none"));
  EXPECT_THAT(heu.status().message(), HasSubstr("tr-proj"));
  EXPECT_THAT(heu.status().message(), HasSubstr("selection.definiteness_ratio"));
  // Consistent with the eigenvalues (reported by the ratio-0.5 run): no
  // feature passes the 0.1 filter.
  const auto& loose = GetHeuristic(0.1, kLooseRatio);
  ASSERT_TRUE(loose.ok()) << loose.status();
  const SelectionSummary& s = loose->summary;
  double most_definite = std::numeric_limits<double>::infinity();
  for (int32_t i = 0; i < s.num_features; ++i) {
    const double lmin = s.feature_min_eigenvalues(i), lmax = s.feature_max_eigenvalues(i);
    EXPECT_FALSE(lmax <= -0.1 * lmin || lmin >= -0.1 * lmax) << "feature " << i;
    most_definite = std::min(most_definite, std::min(std::abs(lmin), std::abs(lmax)) /
                                                std::max(std::abs(lmin), std::abs(lmax)));
  }
  std::cout << "  most nearly semidefinite feature: ratio " << most_definite << "\n";
  EXPECT_GT(most_definite, 0.1);
}

TEST(TaxiCrIrl, TraceHeuristicKeepsOnlyNearlySemidefiniteFeatures) {
  const auto& heu = GetHeuristic(0.1, kLooseRatio);
  ASSERT_TRUE(heu.ok()) << heu.status();
  const SelectionSummary& s = heu->summary;
  std::cout << "Taxi eps=0.1 tr-heu ratio " << kLooseRatio << ": kept=" << s.kept
            << " flipped=" << s.flipped << " dropped=" << s.dropped << " of " << s.num_features
            << "\n";
  RecordProperty("kept", s.kept);
  RecordProperty("flipped", s.flipped);
  RecordProperty("dropped", s.dropped);
  EXPECT_EQ(s.criterion, Criterion::kTraceHeuristic);
  EXPECT_DOUBLE_EQ(s.definiteness_ratio, kLooseRatio);
  EXPECT_GT(s.kept + s.flipped, 0);
  EXPECT_EQ(s.kept + s.flipped + s.dropped, s.num_features);
  ASSERT_EQ(s.feature_max_eigenvalues.size(), s.num_features);
  ASSERT_EQ(s.feature_min_eigenvalues.size(), s.num_features);
  ASSERT_EQ(s.weights.size(), s.num_features);
  const double r = kLooseRatio;
  int32_t kept = 0, flipped = 0;
  Vector expected_weights = Vector::Zero(s.num_features);
  for (int32_t i = 0; i < s.num_features; ++i) {
    const double lmin = s.feature_min_eigenvalues(i), lmax = s.feature_max_eigenvalues(i);
    EXPECT_LE(lmin, lmax);
    const double slack = 1e-12 * std::max(std::abs(lmin), std::abs(lmax));
    const bool keep = lmax <= -r * lmin + slack;
    const bool flip = !keep && lmin >= -r * lmax - slack;
    kept += keep;
    flipped += flip;
    if (keep || flip) expected_weights(i) = -s.feature_traces(i);
    // A kept feature is nearly negative semidefinite, a flipped one nearly
    // positive semidefinite.
    if (keep) {
      EXPECT_LE(lmax, -r * lmin + slack) << "feature " << i;
    }
    if (flip) {
      EXPECT_GE(lmin, -r * lmax - slack) << "feature " << i;
    }
  }
  EXPECT_EQ(kept, s.kept);
  EXPECT_EQ(flipped, s.flipped);
  // (4.19) on the signed features maps back to -tr_i / ||tr|| on the kept
  // and flipped ones, 0 on the dropped ones.
  expected_weights.normalize();
  EXPECT_LT((s.weights - expected_weights).norm(), 1e-12);
  EXPECT_NEAR(heu->reward.norm(), 1.0, 1e-12);
}

TEST(TaxiCrIrl, TraceHeuristicDependsOnTheEcoRBasis) {
  const TaxiRun& run = GetRun(0.1);
  const Pipeline& p = *run.pipeline;
  const auto& heu = GetHeuristic(0.1, kLooseRatio);
  ASSERT_TRUE(heu.ok()) << heu.status();
  SelectionOptions options;
  options.criterion = Criterion::kTraceHeuristic;
  options.definiteness_ratio = kLooseRatio;
  const Matrix rotated = RandomlyRotated(p.psi, kSeed + 11);
  auto heu_rotated = SelectReward(rotated, *p.hessians, options);
  ASSERT_TRUE(heu_rotated.ok()) << heu_rotated.status();
  const SelectionSummary& a = heu->summary;
  const SelectionSummary& b = heu_rotated->summary;
  const double change = (heu->reward - heu_rotated->reward).norm();
  std::cout << "Taxi eps=0.1 tr-heu ratio " << kLooseRatio << ", p=" << p.psi.cols()
            << ": Psi kept/flipped/dropped " << a.kept << "/" << a.flipped << "/" << a.dropped
            << ", Psi Q " << b.kept << "/" << b.flipped << "/" << b.dropped
            << "; ||R(Psi) - R(Psi Q)|| = " << change << "\n";
  EXPECT_EQ(a.kept + a.flipped + a.dropped, p.psi.cols());
  EXPECT_EQ(b.kept + b.flipped + b.dropped, p.psi.cols());
  EXPECT_NEAR(heu_rotated->reward.norm(), 1.0, 1e-12);
  // Both unit rewards, so the change is in [0, 2]; it is far from round-off.
  EXPECT_GT(change, 1e-3);
}

// eps = 0 through SolveFinite with tr-heu (default ratio), with its progress
// reports; built once.
struct HeuristicSolve {
  absl::StatusOr<CrIrlResult> result = absl::UnknownError("not run");
  std::vector<Progress> progress;
};

const HeuristicSolve& GetHeuristicSolve() {
  static HeuristicSolve* solve = [] {
    auto* out = new HeuristicSolve();
    const TaxiRun& run = GetRun(0.0);
    out->result = SolveFinite(
        run.dataset, &run.features,
        TaxiOptions(0.0, EcoRMode::kModelFree, Criterion::kTraceHeuristic),
        [out](const Progress& p) {
          out->progress.push_back(p);
          return true;
        });
    return out;
  }();
  return *solve;
}

TEST(TaxiCrIrl, TraceHeuristicThroughSolveFiniteOnDeterministicExpert) {
  const auto& result = GetHeuristicSolve().result;
  if (!result.ok()) {
    // Measured: "kept none of the 393 ECO-R features".
    std::cout << "Taxi eps=0 SolveFinite tr-heu: " << result.status() << "\n";
    EXPECT_THAT(result.status(), StatusIs(absl::StatusCode::kFailedPrecondition));
    EXPECT_THAT(result.status().message(), HasSubstr("kept none"));
    EXPECT_THAT(result.status().message(), HasSubstr("tr-proj"));
    return;
  }
  const SelectionSummary& s = result->summary.selection;
  std::cout << "Taxi eps=0 SolveFinite tr-heu: kept=" << s.kept << " flipped=" << s.flipped
            << " dropped=" << s.dropped << "\n";
  EXPECT_GT(s.kept + s.flipped, 0);
  EXPECT_EQ(s.kept + s.flipped + s.dropped, s.num_features);
}

TEST_P(TaxiCrIrlTest, ValueIterationOnRecoveredRewardAndTrueReturn) {
  const TaxiRun& run = GetRun(GetParam());
  for (const auto& [mode, result] : run.results) {
    auto vi = ValueIteration(run.expert.mdp, *result.table);
    ASSERT_TRUE(vi.ok()) << vi.status();
    const Matrix greedy = DeterministicPolicyMatrix(vi->greedy, taxi::kNumActions);
    auto truth = EvaluatePolicy(run.expert.mdp, run.expert.mdp.reward, greedy);
    ASSERT_TRUE(truth.ok()) << truth.status();
    // How often the greedy action agrees with the optimal one on grid states.
    int32_t agree = 0, valid = 0;
    for (int32_t s = 0; s < taxi::kNumGridStates; ++s) {
      const taxi::TaxiState ts = taxi::Decode(s);
      if (ts.passenger != taxi::kPassengerInTaxi && ts.passenger == ts.destination) continue;
      ++valid;
      agree += vi->greedy[s] == run.expert.optimal_actions[s];
    }
    std::cout << std::fixed << std::setprecision(3) << "Taxi eps=" << run.eps << " "
              << EcoRModeName(mode) << " tr-proj: true return of VI-greedy on recovered = "
              << truth->expected_return << ", expert = " << run.expert.expert_return
              << ", optimal = " << run.expert.optimal_return << ", greedy == optimal on "
              << agree << "/" << valid << " states\n"
              << std::defaultfloat;
    RecordProperty(std::string("true_return_") + std::string(EcoRModeName(mode)),
                   std::to_string(truth->expected_return));
    EXPECT_LE(truth->expected_return, run.expert.optimal_return + 1e-9);
    EXPECT_LE(run.expert.expert_return, run.expert.optimal_return + 1e-9);
    // Known to be poor. Measured true returns of the VI-greedy policy (expert
    // -88.248 at eps 0, -111.881 at eps 0.1; optimum 6.327):
    //   eps 0:   model-free -512.072, model-based -231.925
    //   eps 0.1: model-free -100.000, model-based -100.000 (the greedy policy
    //            never delivers: -1 per step forever, -1 / (1 - 0.99))
    // Pinned with generous margins.
    // Since the expert's ties are broken by the features (issue 11; additive
    // expert -58.7 at eps 0.1): eps 0.1 model-free -309.1, model-based -388.1.
    const double lower = run.eps == 0.0 ? (mode == EcoRMode::kModelFree ? -700.0 : -350.0)
                                        : -450.0;
    EXPECT_GT(truth->expected_return, lower) << EcoRModeName(mode);
  }
}

TEST_P(TaxiCrIrlTest, SummaryIsConsistent) {
  const TaxiRun& run = GetRun(GetParam());
  for (const auto& [mode, result] : run.results) {
    SCOPED_TRACE(std::string(EcoRModeName(mode)));
    const CrIrlSummary& s = result.summary;
    EXPECT_EQ(s.num_episodes, 100);
    EXPECT_EQ(s.num_steps, run.dataset.NumSteps());
    EXPECT_EQ(s.num_states, taxi::kNumStates);
    EXPECT_EQ(s.num_actions, taxi::kNumActions);
    EXPECT_EQ(s.num_params, taxi::kNumActions * taxi::kNumAdditiveFeatures);
    EXPECT_LE(s.num_active_params, s.num_params);
    EXPECT_FALSE(s.theta_given);
    ASSERT_TRUE(s.bc.has_value());
    EXPECT_TRUE(s.bc->converged);
    EXPECT_DOUBLE_EQ(s.eps, run.eps);
    EXPECT_EQ(s.num_pairs, static_cast<int32_t>(result.pair_state.size()));
    EXPECT_EQ(s.num_pairs, static_cast<int32_t>(result.pair_action.size()));
    EXPECT_EQ(s.num_pairs, static_cast<int32_t>(result.reward.size()));
    EXPECT_LE(s.num_fully_visited_states, s.num_visited_states);
    for (size_t j = 1; j < result.pair_state.size(); ++j) {
      EXPECT_LT(std::make_pair(result.pair_state[j - 1], result.pair_action[j - 1]),
                std::make_pair(result.pair_state[j], result.pair_action[j]));
    }
    EXPECT_NEAR(result.reward.norm(), 1.0, 1e-12);
    EXPECT_EQ(s.eco_q.num_pairs, s.num_pairs);
    EXPECT_EQ(s.eco_r.input_dimension, s.eco_q.dimension);
    EXPECT_EQ(s.eco_r.mode, mode);
    EXPECT_EQ(s.selection.num_features, s.eco_r.dimension);
    EXPECT_EQ(s.hessian_episodes, 100);
    // tr-proj needs no stored M_e (the structured estimator, policy_hessian.h).
    EXPECT_FALSE(s.hessian_cached);
    // tr-proj: weights = -tr / ||tr||, so tr H(R) = -||P_Psi t||.
    EXPECT_NEAR(s.reward_hessian_trace, -s.selection.projected_trace_norm,
                1e-9 * s.selection.projected_trace_norm);
    EXPECT_EQ(s.solver, SolverPath::kReduced);  // the default for tr-proj
    ASSERT_TRUE(s.projector.has_value());
    EXPECT_EQ(s.projector->dimension, s.eco_r.dimension);
    EXPECT_LT(s.reward_hessian_trace, 0.0);
    EXPECT_NEAR(s.reward_hessian_eigenvalues.sum(), s.reward_hessian_trace,
                1e-8 * std::abs(s.reward_hessian_trace));
    for (Eigen::Index i = 1; i < s.reward_hessian_eigenvalues.size(); ++i)
      EXPECT_LE(s.reward_hessian_eigenvalues(i - 1), s.reward_hessian_eigenvalues(i));
    EXPECT_GE(s.first_order_residual, 0.0);
    EXPECT_TRUE(std::isfinite(s.gradient_estimate_norm));
    // Table: shape, absorbing row, visited and unvisited entries.
    ASSERT_TRUE(result.table.has_value());
    const Matrix& table = *result.table;
    ASSERT_EQ(table.rows(), taxi::kNumStates);
    ASSERT_EQ(table.cols(), taxi::kNumActions);
    EXPECT_EQ(table.row(taxi::kAbsorbingState).norm(), 0.0);
    ASSERT_TRUE(s.completion.has_value());
    const CompletionSummary& cs = *s.completion;
    EXPECT_EQ(cs.absorbing_state, taxi::kAbsorbingState);
    EXPECT_EQ(cs.num_unvisited, int64_t{taxi::kNumStates} * taxi::kNumActions - s.num_pairs);
    EXPECT_DOUBLE_EQ(cs.penalty, result.reward.minCoeff());
    // Episodes never record the absorbing state, so it is outside D: no shift.
    EXPECT_EQ(cs.shift, 0.0);
    Eigen::Array<bool, Eigen::Dynamic, Eigen::Dynamic> visited =
        Eigen::Array<bool, Eigen::Dynamic, Eigen::Dynamic>::Constant(taxi::kNumStates,
                                                                      taxi::kNumActions, false);
    for (int32_t j = 0; j < s.num_pairs; ++j) {
      visited(result.pair_state[j], result.pair_action[j]) = true;
      EXPECT_EQ(table(result.pair_state[j], result.pair_action[j]),
                result.reward(j) - cs.shift);
    }
    for (int32_t st = 0; st < taxi::kNumGridStates; ++st)
      for (int32_t a = 0; a < taxi::kNumActions; ++a)
        if (!visited(st, a)) {
          EXPECT_EQ(table(st, a), cs.penalty - cs.shift) << "s=" << st << " a=" << a;
        }
    // Timings.
    for (const char* phase : {"bc", "occupancy", "eco_q", "eco_r", "hessian", "select",
                              "diagnostics", "completion", "total"}) {
      EXPECT_EQ(s.seconds.count(phase), 1u) << phase;
    }
    EXPECT_GT(s.seconds.at("total"), 0.0);
  }
}

TEST(TaxiCrIrl, GivenThetaReproducesTheFittedRun) {
  const TaxiRun& run = GetRun(0.1);
  const CrIrlResult& fitted = run.results.at(EcoRMode::kModelFree);
  CrIrlOptions options = TaxiOptions(0.1);
  options.theta = fitted.theta;
  auto result = SolveFinite(run.dataset, &run.features, options);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_TRUE(result->summary.theta_given);
  EXPECT_FALSE(result->summary.bc.has_value());
  EXPECT_EQ(result->theta, fitted.theta);
  EXPECT_LT((result->reward - fitted.reward).norm(), 1e-12);
}

TEST(TaxiCrIrl, CancellingAtEcoQReturnsCancelled) {
  const TaxiRun& run = GetRun(0.1);
  std::vector<std::string> seen;
  auto result = SolveFinite(run.dataset, &run.features, TaxiOptions(0.1),
                            [&](const Progress& p) {
                              // Phases in order (BC also polls inside its
                              // phase: repeats of one phase collapse).
                              if (seen.empty() || seen.back() != p.phase) seen.push_back(p.phase);
                              return p.phase != "eco_q";
                            });
  ASSERT_FALSE(result.ok());
  EXPECT_THAT(result.status(), StatusIs(absl::StatusCode::kCancelled));
  EXPECT_THAT(result.status().message(), HasSubstr("eco_q"));
  EXPECT_THAT(seen, ElementsAre("bc", "occupancy", "eco_q"));
}

TEST(TaxiCrIrl, CancellingInsideTheHessianPhaseReturnsCancelled) {
  const TaxiRun& run = GetRun(0.1);
  int32_t hessian_reports = 0;
  auto result = SolveFinite(run.dataset, &run.features, TaxiOptions(0.1),
                            [&](const Progress& p) {
                              if (p.phase == "hessian") ++hessian_reports;
                              // The first report opens the phase; stop at an
                              // inner one (HessianEstimator's per-episode
                              // reports).
                              return hessian_reports < 3;
                            });
  ASSERT_FALSE(result.ok());
  EXPECT_THAT(result.status(), StatusIs(absl::StatusCode::kCancelled));
  EXPECT_THAT(result.status().message(), HasSubstr("hessian"));
  EXPECT_EQ(hessian_reports, 3);
}

std::vector<Progress> RecordProgress(const CrIrlOptions& options) {
  const TaxiRun& run = GetRun(0.1);
  std::vector<Progress> seen;
  auto result = SolveFinite(run.dataset, &run.features, options, [&](const Progress& p) {
    seen.push_back(p);
    return true;
  });
  EXPECT_TRUE(result.ok()) << result.status();
  return seen;
}

const std::vector<Progress>& TraceProjectionProgress() {
  static const auto* seen = new std::vector<Progress>(RecordProgress(TaxiOptions(0.1)));
  return *seen;
}

TEST(TaxiCrIrl, ProgressPhasesArriveInOrder) {
  const std::vector<Progress>& seen = TraceProjectionProgress();
  std::vector<std::string> phases;
  for (const Progress& p : seen)
    if (phases.empty() || phases.back() != p.phase) phases.push_back(p.phase);
  EXPECT_THAT(phases, ElementsAre("bc", "occupancy", "eco_q", "eco_r", "hessian", "select",
                                  "diagnostics", "done"));
  for (const Progress& p : seen) {
    EXPECT_GE(p.fraction, 0.0) << p.phase;
    EXPECT_LE(p.fraction, 1.0) << p.phase;
  }
  ASSERT_FALSE(seen.empty());
  EXPECT_EQ(seen.back().fraction, 1.0);
  // tr-heu adds per-feature reports inside "select" and stops there when
  // the filter keeps nothing.
  std::vector<std::string> heu_phases;
  for (const Progress& p : GetHeuristicSolve().progress)
    if (heu_phases.empty() || heu_phases.back() != p.phase) heu_phases.push_back(p.phase);
  EXPECT_THAT(heu_phases, ElementsAre("bc", "occupancy", "eco_q", "eco_r", "hessian", "select"));
}

// KNOWN BUG (core/steps/policy_hessian.cc:61-62 and core/steps/reward_selection.cc:82):
// Progress::fraction is documented (core/base/progress.h:15) as the OVERALL
// completion in [0, 1], but HessianEstimator::Create reports
// {"hessian", 0.0, "episode e of N"} -- always 0.0 -- right after SolveFinite
// reported {"hessian", 0.5} (core/crirl.cc:134), and SelectReward (tr-heu)
// reports the phase-local i / p right after {"select", 0.7}
// (core/crirl.cc:144). A progress bar driven by `fraction` jumps back to 0
// inside those phases. This test fails until the inner reports are mapped
// into the overall range.
TEST(TaxiCrIrl, ProgressFractionNeverDecreases) {
  const std::vector<std::pair<const char*, const std::vector<Progress>*>> runs = {
      {"tr-proj", &TraceProjectionProgress()}, {"tr-heu", &GetHeuristicSolve().progress}};
  for (const auto& [name, seen] : runs) {
    for (size_t i = 1; i < seen->size(); ++i) {
      const Progress& now = (*seen)[i];
      const Progress& before = (*seen)[i - 1];
      EXPECT_GE(now.fraction, before.fraction)
          << name << ": report " << i << " {" << now.phase << ", " << now.fraction << ", '"
          << now.message << "'} after {" << before.phase << ", " << before.fraction << ", '"
          << before.message << "'}";
      if (now.fraction < before.fraction) break;  // one failure per run
    }
  }
  // The tr-heu run's select-phase reports, for the record.
  for (const Progress& p : GetHeuristicSolve().progress) {
    if (p.phase == "select" && !p.message.empty()) {
      EXPECT_GE(p.fraction, 0.7) << "select report '" << p.message << "' has fraction "
                                 << p.fraction;
      break;
    }
  }
}

// Malformed inputs: InvalidArgument naming the field.
class MalformedTest : public ::testing::Test {
 protected:
  static FiniteDataset Small() {
    FiniteDataset d;
    d.num_states = taxi::kNumStates;
    d.num_actions = taxi::kNumActions;
    d.gamma = 0.99;
    d.episodes.resize(2);
    d.episodes[0].steps = {{0, 0, -1.0}, {4, 1, -1.0}, {8, 2, -1.0}, {12, 3, -1.0}};
    d.episodes[1].steps = {{1, 4, -10.0}, {5, 5, -10.0}};
    return d;
  }
  static void ExpectInvalid(const FiniteDataset& dataset, const CrIrlOptions& options,
                            const std::string& field, const Matrix* features = nullptr) {
    const Matrix taxi_features = taxi::Features();
    auto result =
        SolveFinite(dataset, features != nullptr ? features : &taxi_features, options);
    ASSERT_FALSE(result.ok()) << "expected an error naming " << field;
    EXPECT_THAT(result.status(), StatusIs(absl::StatusCode::kInvalidArgument)) << result.status();
    EXPECT_THAT(result.status().message(), HasSubstr(field));
  }
};

TEST_F(MalformedTest, SmallDatasetIsAccepted) {
  const Matrix features = taxi::Features();
  auto result = SolveFinite(Small(), &features, TaxiOptions(0.1));
  // Either a reward or FailedPrecondition (too little data) -- not invalid.
  if (!result.ok()) {
    EXPECT_THAT(result.status(), StatusIs(absl::StatusCode::kFailedPrecondition)) << result.status();
  }
}

TEST_F(MalformedTest, RejectsBadGamma) {
  for (double gamma : {0.0, 1.5, -0.5, std::numeric_limits<double>::quiet_NaN()}) {
    FiniteDataset d = Small();
    d.gamma = gamma;
    ExpectInvalid(d, TaxiOptions(0.1), "gamma");
  }
}

TEST_F(MalformedTest, RejectsMissingOrEmptyEpisodes) {
  FiniteDataset none = Small();
  none.episodes.clear();
  ExpectInvalid(none, TaxiOptions(0.1), "episodes");
  FiniteDataset empty = Small();
  empty.episodes.insert(empty.episodes.begin() + 1, Episode{});
  ExpectInvalid(empty, TaxiOptions(0.1), "episodes[1].steps");
}

TEST_F(MalformedTest, RejectsOutOfRangeIds) {
  FiniteDataset state = Small();
  state.episodes[0].steps[3].state = taxi::kNumStates;
  ExpectInvalid(state, TaxiOptions(0.1), "episodes[0].steps[3].state: 501 is out of range");
  FiniteDataset negative = Small();
  negative.episodes[1].steps[0].state = -2;
  ExpectInvalid(negative, TaxiOptions(0.1), "episodes[1].steps[0].state");
  FiniteDataset action = Small();
  action.episodes[1].steps[1].action = taxi::kNumActions;
  ExpectInvalid(action, TaxiOptions(0.1), "episodes[1].steps[1].action");
}

TEST_F(MalformedTest, RejectsMixedRewards) {
  FiniteDataset nan = Small();
  nan.episodes[1].steps[1].reward = std::numeric_limits<double>::quiet_NaN();
  ExpectInvalid(nan, TaxiOptions(0.1), "episodes[1].steps[1].reward");
  FiniteDataset finite = Small();
  for (Episode& e : finite.episodes)
    for (Step& s : e.steps) s.reward = std::numeric_limits<double>::quiet_NaN();
  finite.episodes[0].steps[2].reward = 3.0;
  ExpectInvalid(finite, TaxiOptions(0.1), "episodes[0].steps[2].reward");
  FiniteDataset inf = Small();
  inf.episodes[0].steps[0].reward = std::numeric_limits<double>::infinity();
  ExpectInvalid(inf, TaxiOptions(0.1), "reward");
}

TEST_F(MalformedTest, RejectsBadTheta) {
  CrIrlOptions wrong_size = TaxiOptions(0.1);
  wrong_size.theta = Vector::Zero(taxi::kNumFeatures);
  ExpectInvalid(Small(), wrong_size, "theta: size 40");
  CrIrlOptions nan = TaxiOptions(0.1);
  nan.theta = Vector::Zero(taxi::kNumActions * taxi::kNumFeatures);
  (*nan.theta)(3) = std::numeric_limits<double>::quiet_NaN();
  ExpectInvalid(Small(), nan, "theta");
}

TEST_F(MalformedTest, RejectsBadOptionsAndFeatures) {
  CrIrlOptions eps = TaxiOptions(0.1);
  eps.eps = 1.0;
  ExpectInvalid(Small(), eps, "eps");
  CrIrlOptions eco_q = TaxiOptions(0.1);
  eco_q.eco_q.relative_tolerance = 0.0;
  ExpectInvalid(Small(), eco_q, "eco_q.relative_tolerance");
  CrIrlOptions eco_r = TaxiOptions(0.1);
  eco_r.eco_r.relative_tolerance = 1.0;
  ExpectInvalid(Small(), eco_r, "eco_r.relative_tolerance");
  CrIrlOptions ratio = TaxiOptions(0.1);
  ratio.selection.definiteness_ratio = 1.5;
  ExpectInvalid(Small(), ratio, "selection.definiteness_ratio");
  CrIrlOptions bc = TaxiOptions(0.1);
  bc.bc.l2 = -1.0;
  ExpectInvalid(Small(), bc, "bc.l2");
  CrIrlOptions cache = TaxiOptions(0.1);
  cache.max_cached_hessian_doubles = -1;
  ExpectInvalid(Small(), cache, "max_cached_hessian_doubles");
  const Matrix few_rows = taxi::Features().topRows(100);
  ExpectInvalid(Small(), TaxiOptions(0.1), "state_features", &few_rows);
}

}  // namespace
}  // namespace crirl
