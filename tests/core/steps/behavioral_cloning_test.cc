#include "core/steps/behavioral_cloning.h"

#include <cmath>
#include <cstdint>
#include <iostream>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "core/finite/boltzmann_policy.h"
#include "core/finite/trajectory.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/status_matchers.h"

namespace crirl {
namespace {

using ::crirl::testutil::ExpectInvalid;

constexpr int32_t kStates = 3;
constexpr int32_t kActions = 4;
constexpr int32_t kSamplesPerState = 20000;

// A stochastic tabular expert: logits theta[a * kStates + s].
Vector ExpertTheta() {
  Vector theta(kStates * kActions);
  // state:      0     1     2
  theta << 0.0, 1.0, -0.5,   // action 0
           0.5, 0.0, 0.5,    // action 1
           -0.5, -1.0, 1.0,  // action 2
           1.0, 0.2, 0.0;    // action 3
  return theta;
}

struct Sampled {
  std::vector<WeightedPair> samples;
  Matrix frequencies;  // kStates x kActions empirical
};

// kSamplesPerState draws from pi(.|s) for every state (inverse CDF, fixed seed).
Sampled SampleFrom(const Matrix& pi, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  Sampled out;
  out.frequencies = Matrix::Zero(pi.rows(), pi.cols());
  for (int32_t s = 0; s < pi.rows(); ++s) {
    for (int32_t n = 0; n < kSamplesPerState; ++n) {
      const double u = uniform(rng);
      int32_t a = 0;
      double cdf = pi(s, 0);
      while (a + 1 < pi.cols() && u >= cdf) cdf += pi(s, ++a);
      out.samples.push_back({s, a, 1.0});
      out.frequencies(s, a) += 1.0 / kSamplesPerState;
    }
  }
  return out;
}

// grad L = (1 / W) sum_j w_j Score(s_j, a_j) - l2 theta, computed from the
// policy's Score (independently of the fitter's Kronecker accumulation).
Vector ObjectiveGradient(const BoltzmannPolicy& policy, const std::vector<WeightedPair>& samples,
                         const Vector& theta, double l2) {
  Vector g = Vector::Zero(policy.num_params());
  double total = 0.0;
  for (const WeightedPair& p : samples) {
    g += p.weight * policy.Score(theta, p.state, p.action);
    total += p.weight;
  }
  return g / total - l2 * theta;
}

class BcEpsTest : public ::testing::TestWithParam<double> {};

INSTANTIATE_TEST_SUITE_P(Eps, BcEpsTest, ::testing::Values(0.0, 0.1));

TEST_P(BcEpsTest, RecoversStochasticTabularPolicyWithinSamplingError) {
  const double eps = GetParam();
  auto policy = BoltzmannPolicy::CreateTabular(kStates, kActions, eps);
  ASSERT_TRUE(policy.ok()) << policy.status();
  const Matrix truth = policy->ProbabilityTable(ExpertTheta());
  const Sampled data = SampleFrom(truth, 2024);
  BcOptions options;
  options.l2 = 0.0;
  auto fit = FitBoltzmann(*policy, data.samples, options);
  ASSERT_TRUE(fit.ok()) << fit.status();
  const Matrix fitted = policy->ProbabilityTable(fit->theta);
  // Binomial standard error is at most 0.5 / sqrt(n) = 0.0035: 0.02 is > 5
  // standard errors for every entry.
  const double sigma = 0.5 / std::sqrt(static_cast<double>(kSamplesPerState));
  for (int32_t s = 0; s < kStates; ++s) {
    for (int32_t a = 0; a < kActions; ++a) {
      EXPECT_NEAR(fitted(s, a), truth(s, a), 6 * sigma) << "s=" << s << " a=" << a;
      // Tabular MLE = the empirical frequencies (all of which exceed eps/|A|
      // here, so the eps floor does not bind).
      EXPECT_NEAR(fitted(s, a), data.frequencies(s, a), 1e-7) << "s=" << s << " a=" << a;
    }
  }
  EXPECT_TRUE(fit->summary.converged);
  EXPECT_EQ(fit->summary.num_samples, kStates * kSamplesPerState);
  EXPECT_GT(fit->summary.iterations, 0);
}

TEST_P(BcEpsTest, GradientVanishesAtTheSolution) {
  const double eps = GetParam();
  auto policy = BoltzmannPolicy::CreateTabular(kStates, kActions, eps);
  ASSERT_TRUE(policy.ok()) << policy.status();
  const Sampled data = SampleFrom(policy->ProbabilityTable(ExpertTheta()), 7);
  for (double l2 : {0.0, 1e-4, 1e-2}) {
    BcOptions options;
    options.l2 = l2;
    auto fit = FitBoltzmann(*policy, data.samples, options);
    ASSERT_TRUE(fit.ok()) << fit.status();
    EXPECT_TRUE(fit->summary.converged) << "l2=" << l2;
    EXPECT_LE(fit->summary.gradient_norm, options.gradient_tolerance) << "l2=" << l2;
    const Vector g = ObjectiveGradient(*policy, data.samples, fit->theta, l2);
    EXPECT_LT(g.lpNorm<Eigen::Infinity>(), 1e-8) << "l2=" << l2 << " gradient " << g.transpose();
    EXPECT_NEAR(fit->summary.theta_norm, fit->theta.norm(), 1e-12);
    // Objective consistency: L = mean log-likelihood - l2/2 ||theta||^2.
    double ll = 0.0;
    double taken = 0.0;
    for (const WeightedPair& p : data.samples) {
      ll += policy->LogProb(fit->theta, p.state, p.action);
      taken += std::exp(policy->LogProb(fit->theta, p.state, p.action));
    }
    ll /= data.samples.size();
    taken /= data.samples.size();
    EXPECT_NEAR(fit->summary.mean_log_likelihood, ll, 1e-10);
    EXPECT_NEAR(fit->summary.objective, ll - 0.5 * l2 * fit->theta.squaredNorm(), 1e-10);
    EXPECT_NEAR(fit->summary.mean_taken_probability, taken, 1e-10);
  }
}

// Indicator features (at most a quarter of the entries nonzero) take the
// sparse products; the same features with every zero replaced by 1e-300
// (the same objective to far below round-off) take the dense GEMMs: the
// same fit, with |A| = 4 (a fixed-size kernel) and |A| = 11 (the general
// one), stationary for the independently computed gradient.
TEST(BehavioralCloning, SparseFeaturesGiveTheDenseFit) {
  for (int32_t num_actions : {4, 11}) {
    SCOPED_TRACE(num_actions);
    const int32_t num_states = 30;
    const int32_t num_features = 12;
    std::mt19937_64 rng(5);
    Matrix features = Matrix::Zero(num_states, num_features);
    for (int32_t s = 0; s < num_states; ++s) {
      features(s, s % 8) = 1.0;           // 8 "positions"
      features(s, 8 + (s / 8) % 4) = 0.5;  // 4 "targets"
    }
    Matrix dense_features = features;
    for (double& v : dense_features.reshaped()) {
      if (v == 0.0) v = 1e-300;
    }
    std::uniform_int_distribution<int32_t> state(0, num_states - 1), action(0, num_actions - 1);
    std::vector<WeightedPair> samples;
    for (int32_t n = 0; n < 600; ++n) {
      const int32_t s = state(rng);
      // Mostly the action s mod |A|: a peaked, not separable, expert.
      const int32_t a = n % 3 == 0 ? action(rng) : s % num_actions;
      samples.push_back({s, a, 1.0});
    }
    auto sparse_policy = BoltzmannPolicy::Create(features, num_actions, 0.1);
    auto dense_policy = BoltzmannPolicy::Create(dense_features, num_actions, 0.1);
    ASSERT_TRUE(sparse_policy.ok() && dense_policy.ok());
    auto sparse = FitBoltzmann(*sparse_policy, samples);
    auto dense = FitBoltzmann(*dense_policy, samples);
    ASSERT_TRUE(sparse.ok()) << sparse.status();
    ASSERT_TRUE(dense.ok()) << dense.status();
    EXPECT_TRUE(sparse->summary.converged);
    EXPECT_TRUE(dense->summary.converged);
    EXPECT_EQ(sparse->summary.iterations, dense->summary.iterations);
    EXPECT_LT((sparse->theta - dense->theta).lpNorm<Eigen::Infinity>(), 1e-7);
    EXPECT_NEAR(sparse->summary.objective, dense->summary.objective, 1e-12);
    const Vector g = ObjectiveGradient(*sparse_policy, samples, sparse->theta, BcOptions{}.l2);
    EXPECT_LT(g.lpNorm<Eigen::Infinity>(), 1e-8);
  }
}

// Every state always takes the same action: the unregularised maximum
// likelihood is at infinity.
std::vector<WeightedPair> SeparableSamples() {
  std::vector<WeightedPair> samples;
  for (int32_t s = 0; s < kStates; ++s)
    for (int32_t n = 0; n < 10; ++n) samples.push_back({s, (s + 1) % kActions, 1.0});
  return samples;
}

// Every CG iteration polls the callback: a cancel ends the fit at once.
TEST(BehavioralCloning, CancelInsideTheFitIsCancelledAfterOneMoreIteration) {
  auto policy = BoltzmannPolicy::CreateTabular(kStates, kActions, 0.0);
  ASSERT_TRUE(policy.ok()) << policy.status();
  int polls = 0;
  auto full = FitBoltzmann(*policy, SeparableSamples(), BcOptions{}, [&](const Progress& p) {
    EXPECT_EQ(p.phase, "bc");
    ++polls;
    return true;
  });
  ASSERT_TRUE(full.ok()) << full.status();
  EXPECT_GE(polls, full->summary.iterations);
  int seen = 0;
  auto cancelled = FitBoltzmann(*policy, SeparableSamples(), BcOptions{},
                                [&](const Progress&) { return ++seen < 3; });
  EXPECT_EQ(cancelled.status().code(), absl::StatusCode::kCancelled);
  EXPECT_EQ(seen, 3);
}

TEST(BehavioralCloning, UnregularisedFitSaturatesOnSeparableData) {
  auto policy = BoltzmannPolicy::CreateTabular(kStates, kActions, 0.0);
  ASSERT_TRUE(policy.ok()) << policy.status();
  BcOptions unregularised;
  unregularised.l2 = 0.0;
  auto saturated = FitBoltzmann(*policy, SeparableSamples(), unregularised);
  ASSERT_TRUE(saturated.ok()) << saturated.status();
  auto regularised = FitBoltzmann(*policy, SeparableSamples(), BcOptions{});
  ASSERT_TRUE(regularised.ok()) << regularised.status();
  std::cout << "separable data: l2=0 taken " << saturated->summary.mean_taken_probability
            << " |theta| " << saturated->summary.theta_norm << " converged "
            << saturated->summary.converged << "; l2=1e-4 taken "
            << regularised->summary.mean_taken_probability << " |theta| "
            << regularised->summary.theta_norm << " converged "
            << regularised->summary.converged << "\n";
  EXPECT_GT(saturated->summary.mean_taken_probability, 0.999);
  EXPECT_GT(saturated->summary.theta_norm, 20.0);
  // With the default l2 = 1e-4 the fit is finite and converged, still
  // imitates well, and theta is much shorter.
  EXPECT_TRUE(regularised->summary.converged);
  EXPECT_GT(regularised->summary.mean_taken_probability, 0.9);
  EXPECT_LT(regularised->summary.mean_taken_probability, 0.9999);
  EXPECT_LT(regularised->summary.mean_taken_probability,
            saturated->summary.mean_taken_probability);
  EXPECT_LT(regularised->summary.theta_norm, 0.5 * saturated->summary.theta_norm);
  // The regularised scores are not round-off: the taken actions' scores are
  // of the order of 1 - pi, far above 1e-10.
  // Measured: l2 = 0 gives taken 1 - O(1e-9), |theta| 31.2; l2 = 1e-4 gives
  // taken 0.9983, |theta| 11.2.
  const Vector score = policy->Score(regularised->theta, 0, 1);
  EXPECT_GT(score.norm(), 1e-4);
  // Saturated: the visited-pair scores collapse towards round-off.
  EXPECT_LT(policy->Score(saturated->theta, 0, 1).norm(), 1e-6);
}

TEST(BehavioralCloning, SamplesFromDatasetGivesEveryStepUnitWeight) {
  FiniteDataset dataset;
  dataset.episodes.resize(2);
  dataset.episodes[0].steps = {{0, 1}, {2, 3}};
  dataset.episodes[1].steps = {{1, 0}};
  const std::vector<WeightedPair> samples = SamplesFromDataset(dataset);
  ASSERT_EQ(samples.size(), 3u);
  EXPECT_EQ(samples[0].state, 0);
  EXPECT_EQ(samples[0].action, 1);
  EXPECT_EQ(samples[1].state, 2);
  EXPECT_EQ(samples[1].action, 3);
  EXPECT_EQ(samples[2].state, 1);
  EXPECT_EQ(samples[2].action, 0);
  for (const WeightedPair& p : samples) EXPECT_EQ(p.weight, 1.0);
}

TEST(BehavioralCloning, WeightsActAsRepetitions) {
  auto policy = BoltzmannPolicy::CreateTabular(2, 2, 0.0);
  ASSERT_TRUE(policy.ok()) << policy.status();
  const std::vector<WeightedPair> weighted = {{0, 0, 3.0}, {0, 1, 1.0}, {1, 1, 2.0},
                                              {1, 0, 2.0}};
  const std::vector<WeightedPair> repeated = {{0, 0}, {0, 0}, {0, 0}, {0, 1},
                                              {1, 1}, {1, 1}, {1, 0}, {1, 0}};
  auto a = FitBoltzmann(*policy, weighted);
  auto b = FitBoltzmann(*policy, repeated);
  ASSERT_TRUE(a.ok()) << a.status();
  ASSERT_TRUE(b.ok()) << b.status();
  EXPECT_LT((a->theta - b->theta).norm(), 1e-8);
  EXPECT_NEAR(policy->Probabilities(a->theta, 0)(0), 0.75, 1e-3);
  EXPECT_NEAR(policy->Probabilities(a->theta, 1)(0), 0.5, 1e-9);
}

TEST(BehavioralCloning, RejectsEmptySamples) {
  auto policy = BoltzmannPolicy::CreateTabular(2, 2, 0.0);
  ASSERT_TRUE(policy.ok());
  ExpectInvalid(FitBoltzmann(*policy, {}), "samples");
}

TEST(BehavioralCloning, RejectsOutOfRangeStateAndAction) {
  auto policy = BoltzmannPolicy::CreateTabular(2, 3, 0.0);
  ASSERT_TRUE(policy.ok());
  ExpectInvalid(FitBoltzmann(*policy, {{0, 0}, {2, 0}}), "samples[1].state");
  ExpectInvalid(FitBoltzmann(*policy, {{-1, 0}}), "samples[0].state");
  ExpectInvalid(FitBoltzmann(*policy, {{0, 0}, {1, 1}, {1, 3}}), "samples[2].action");
  ExpectInvalid(FitBoltzmann(*policy, {{0, -1}}), "samples[0].action");
}

TEST(BehavioralCloning, RejectsBadWeights) {
  auto policy = BoltzmannPolicy::CreateTabular(2, 2, 0.0);
  ASSERT_TRUE(policy.ok());
  ExpectInvalid(FitBoltzmann(*policy, {{0, 0, 1.0}, {1, 1, -0.5}}), "samples[1].weight");
  ExpectInvalid(FitBoltzmann(*policy, {{0, 0, std::numeric_limits<double>::quiet_NaN()}}),
                "samples[0].weight");
  ExpectInvalid(FitBoltzmann(*policy, {{0, 0, std::numeric_limits<double>::infinity()}}),
                "samples[0].weight");
  ExpectInvalid(FitBoltzmann(*policy, {{0, 0, 0.0}, {1, 1, 0.0}}), "weights are zero");
}

TEST(BehavioralCloning, RejectsBadOptions) {
  auto policy = BoltzmannPolicy::CreateTabular(2, 2, 0.0);
  ASSERT_TRUE(policy.ok());
  const std::vector<WeightedPair> samples = {{0, 0}, {1, 1}};
  BcOptions negative_l2;
  negative_l2.l2 = -1e-3;
  ExpectInvalid(FitBoltzmann(*policy, samples, negative_l2), "bc.l2");
  BcOptions nan_l2;
  nan_l2.l2 = std::numeric_limits<double>::quiet_NaN();
  ExpectInvalid(FitBoltzmann(*policy, samples, nan_l2), "bc.l2");
  BcOptions no_iterations;
  no_iterations.max_iterations = 0;
  ExpectInvalid(FitBoltzmann(*policy, samples, no_iterations), "bc.max_iterations");
  BcOptions zero_tolerance;
  zero_tolerance.gradient_tolerance = 0.0;
  ExpectInvalid(FitBoltzmann(*policy, samples, zero_tolerance), "bc.gradient_tolerance");
  BcOptions no_cg;
  no_cg.max_cg_iterations = 0;
  ExpectInvalid(FitBoltzmann(*policy, samples, no_cg), "bc.max_cg_iterations");
}

}  // namespace
}  // namespace crirl
