#include "core/continuous/continuous_crirl.h"

#include <algorithm>
#include <cmath>
#include <iostream>
#include <random>
#include <vector>

#include "core/continuous/gaussian_policy.h"
#include "core/envs/lqg.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/continuous_solve.h"
#include "tests/support/expert_data.h"
#include "tests/support/status_matchers.h"

namespace crirl {
namespace {

using ::crirl::testutil::StatusIs;

using ::testing::HasSubstr;

struct LqgCase {
  lqg::LqgSpec spec;
  Matrix gain;
  Matrix sigma;
  ContinuousDataset data;
};

const LqgCase& Case1D() {
  static LqgCase* c = [] {
    auto* out = new LqgCase;
    out->spec = lqg::Spec1D();
    out->gain = *lqg::OptimalGain(out->spec);
    out->sigma = Matrix::Constant(1, 1, 1.0);
    out->data = *testutil::SampleLqgExpert(out->spec, 1.0, /*num_episodes=*/8, /*seed=*/11);
    return out;
  }();
  return *c;
}

ContinuousCrIrlOptions DefaultOptions() {
  ContinuousCrIrlOptions o;
  o.covariance = Case1D().sigma;
  return o;
}

TEST(ContinuousCrIrl, RecoversTheExpertGainAndANegativeCurvatureReward) {
  const LqgCase& c = Case1D();
  auto r = SolveContinuous(c.data, DefaultOptions());
  ASSERT_TRUE(r.ok()) << r.status();
  const CrIrlSummary& s = r->summary;
  std::cout << "1D LQG, 8 episodes: BC k = " << r->theta(0) << " (k* = " << c.gain(0, 0)
            << "), ECO-Q dim " << s.eco_q.dimension << ", ECO-R dim " << s.eco_r.dimension
            << ", Hessian " << s.reward_hessian_eigenvalues(0) << ", value bandwidth "
            << r->value_bandwidth << "\n";
  // BC from 800 samples of a ~ N(k* s, 1): the ML slope is within a few
  // standard errors of k*.
  EXPECT_NEAR(r->theta(0), c.gain(0, 0), 0.1);
  EXPECT_EQ(s.num_pairs, c.data.NumSteps());
  EXPECT_EQ(s.eco_q.policy_rank, 1);  // one parameter, non-zero scores
  EXPECT_EQ(s.eco_q.dimension, s.num_pairs - 1);
  EXPECT_GT(s.eco_r.dimension, 0);
  EXPECT_LE(s.eco_r.dimension, s.eco_q.dimension);
  // tr-proj minimises the trace: the 1 x 1 Hessian is negative.
  ASSERT_EQ(s.reward_hessian_eigenvalues.size(), 1);
  EXPECT_LT(s.reward_hessian_eigenvalues(0), 0.0);
  EXPECT_NEAR(r->reward.norm(), 1.0, 1e-12);
  ASSERT_TRUE(r->model.has_value());
  EXPECT_EQ(r->model->num_support(), s.num_pairs);
  // The model reproduces the reward at its own support points with k = 1.
  ContinuousCrIrlOptions o1 = DefaultOptions();
  o1.knn.num_neighbors = 1;
  auto r1 = SolveContinuous(c.data, o1);
  ASSERT_TRUE(r1.ok()) << r1.status();
  auto at_support = r1->model->Evaluate(c.data.StackedStates(), c.data.StackedActions());
  ASSERT_TRUE(at_support.ok());
  EXPECT_LT((*at_support - r1->reward).cwiseAbs().maxCoeff(), 1e-12);
}

// Every continuous sample is a state whose other actions were never taken, so
// model-free ECO-R satisfy the estimated first-order condition only up to the
// sampling noise of the value baseline (4.4.2; shared/notes caveat 4): the
// residual is reported, not forced to zero. Measured on this data: recovered
// 0.087, median over random unit rewards 0.099. The test checks the reported
// figure against an independent computation. (With the exact, reduced ECO-R
// it is not below the median of random rewards on this 8-episode set: the
// neighbour chain has 13 closed classes, so range(W G) leaves range(A^T) and
// span(Psi) = range(A), which constrains the estimated gradient G^T W R only
// through the shaping; caveat 4 of the reduction note, docs/algorithm.md.)
TEST(ContinuousCrIrl, ReportedFirstOrderResidualMatchesAnIndependentComputation) {
  const LqgCase& c = Case1D();
  auto r = SolveContinuous(c.data, DefaultOptions());
  ASSERT_TRUE(r.ok()) << r.status();
  auto policy = GaussianLinearPolicy::Create(c.sigma, 1);
  ASSERT_TRUE(policy.ok());
  const Matrix g =
      policy->ScoreMatrix(r->theta, c.data.StackedStates(), c.data.StackedActions());
  Vector delta(g.rows());
  Eigen::Index j = 0;
  for (const auto& e : c.data.episodes) {
    double d = 1.0;
    for (int64_t t = 0; t < e.num_steps(); ++t, ++j, d *= c.data.gamma)
      delta(j) = d / c.data.episodes.size();
  }
  std::mt19937_64 rng(5);
  std::normal_distribution<double> normal;
  std::vector<double> random_residuals;
  for (int i = 0; i < 20; ++i) {
    Vector x(g.rows());
    for (Eigen::Index q = 0; q < x.size(); ++q) x(q) = normal(rng);
    random_residuals.push_back((g.transpose() * (delta.asDiagonal() * x)).norm() / x.norm());
  }
  std::nth_element(random_residuals.begin(), random_residuals.begin() + 10,
                   random_residuals.end());
  const double median = random_residuals[10];
  const double ours = r->summary.first_order_residual;
  std::cout << "first-order residual: recovered " << ours << ", random median " << median
            << "\n";
  const double independent =
      (g.transpose() * (delta.asDiagonal() * r->reward)).norm() / r->reward.norm();
  EXPECT_NEAR(ours, independent, 1e-12 * std::max(1.0, independent));
  EXPECT_LT(ours, 3.0 * median);
}

TEST(ContinuousCrIrl, ModelBasedEcoRIsRejectedNamingTheField) {
  ContinuousCrIrlOptions o = DefaultOptions();
  o.eco_r.mode = EcoRMode::kModelBased;
  auto r = SolveContinuous(Case1D().data, o);
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(r.status(), StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(std::string(r.status().message()), HasSubstr("eco_r.mode"));
}

TEST(ContinuousCrIrl, TooManySamplesIsResourceExhausted) {
  ContinuousCrIrlOptions o = DefaultOptions();
  o.max_samples = 100;
  o.solver = SolverPath::kDense;
  auto r = SolveContinuous(Case1D().data, o);
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(r.status(), StatusIs(absl::StatusCode::kResourceExhausted));
  EXPECT_THAT(std::string(r.status().message()), HasSubstr("max_samples"));
  o.solver = SolverPath::kAuto;  // reduced: its own limit
  EXPECT_TRUE(SolveContinuous(Case1D().data, o).ok());
  o.max_reduced_samples = 100;
  EXPECT_EQ(SolveContinuous(Case1D().data, o).status().code(),
            absl::StatusCode::kResourceExhausted);
}

TEST(ContinuousCrIrl, BadShapesAreInvalidArgument) {
  ContinuousCrIrlOptions o = DefaultOptions();
  o.covariance = Matrix::Identity(2, 2);
  auto r = SolveContinuous(Case1D().data, o);
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(r.status(), StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(std::string(r.status().message()), HasSubstr("covariance"));

  ContinuousCrIrlOptions t = DefaultOptions();
  t.theta = Vector::Zero(3);
  r = SolveContinuous(Case1D().data, t);
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(r.status(), StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(std::string(r.status().message()), HasSubstr("theta"));

  ContinuousDataset bad = Case1D().data;
  bad.gamma = 0.0;
  r = SolveContinuous(bad, DefaultOptions());
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(std::string(r.status().message()), HasSubstr("gamma"));
}

TEST(ContinuousCrIrl, CancellationStopsWithCancelled) {
  std::vector<std::string> phases;
  auto r = SolveContinuous(Case1D().data, DefaultOptions(), [&](const Progress& p) {
    phases.push_back(p.phase);
    return p.phase != "eco_r";
  });
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(r.status(), StatusIs(absl::StatusCode::kCancelled));
  EXPECT_EQ(phases.back(), "eco_r");
}

// The authors' V estimate, written out from its definition: row i of
// pi_tilde puts weight pi(a_j | s_j) / sum on each of the 10 samples nearest
// to s_i in state space (i included) and 0 elsewhere.
TEST(ValueAveraging, AuthorsEstimatorIsRowNormalisedOwnDensityOverTenNeighbours) {
  const ContinuousDataset& d = Case1D().data;
  const Matrix states = d.StackedStates(), actions = d.StackedActions();
  const GaussianLinearPolicy policy = *GaussianLinearPolicy::Create(Case1D().sigma, 1);
  const Vector theta = Vector::Constant(1, Case1D().gain(0, 0));
  ContinuousCrIrlOptions o = DefaultOptions();
  o.value_estimator = ValueEstimator::kAuthors;
  double h = -1.0;
  const absl::StatusOr<SparseMatrix> op =
      ValueAveragingOperator(policy, theta, states, actions, o, &h);
  ASSERT_TRUE(op.ok()) << op.status();
  EXPECT_EQ(h, 0.0);  // no kernel
  const Eigen::Index n = states.rows();
  const Matrix dense = Matrix(*op);
  for (Eigen::Index i = 0; i < n; i += 37) {
    std::vector<std::pair<double, Eigen::Index>> by_distance;
    for (Eigen::Index j = 0; j < n; ++j) {
      by_distance.push_back({std::abs(states(j, 0) - states(i, 0)), j});
    }
    std::sort(by_distance.begin(), by_distance.end());
    Vector expected = Vector::Zero(n);
    double sum = 0.0;
    for (int q = 0; q < 10; ++q) {
      const Eigen::Index j = by_distance[q].second;
      expected(j) = std::exp(policy.LogDensity(theta, states.row(j).transpose(),
                                               actions.row(j).transpose()));
      sum += expected(j);
    }
    expected /= sum;
    EXPECT_LT((dense.row(i).transpose() - expected).cwiseAbs().maxCoeff(), 1e-12) << i;
    EXPECT_GT(dense(i, i), 0.0);  // i is among its own neighbours
  }
  EXPECT_LT((dense.rowwise().sum().array() - 1.0).abs().maxCoeff(), 1e-12);
}

// The adaptive bandwidth: row i's kernel width is its own distance to its
// 10th neighbour, so the farthest of its neighbours keeps weight
// exp(-1/2) x its importance ratio, relative to i itself (distance 0,
// ratio 1); the median rule gives one h to every row.
TEST(ValueAveraging, AdaptiveBandwidthSpreadsEveryRowOverItsNeighbours) {
  const ContinuousDataset& d = Case1D().data;
  const Matrix states = d.StackedStates(), actions = d.StackedActions();
  const GaussianLinearPolicy policy = *GaussianLinearPolicy::Create(Case1D().sigma, 1);
  const Vector theta = Vector::Constant(1, Case1D().gain(0, 0));
  const Eigen::Index n = states.rows();
  double max_self_median = 0.0, max_self_adaptive = 0.0;
  for (ValueBandwidthRule rule : {ValueBandwidthRule::kMedianNeighbour,
                                  ValueBandwidthRule::kAdaptive,
                                  ValueBandwidthRule::kStateScale}) {
    ContinuousCrIrlOptions o = DefaultOptions();
    o.value_bandwidth_rule = rule;
    double h = 0.0;
    const absl::StatusOr<SparseMatrix> op =
        ValueAveragingOperator(policy, theta, states, actions, o, &h);
    ASSERT_TRUE(op.ok()) << op.status();
    EXPECT_GT(h, 0.0);
    const Matrix dense = Matrix(*op);
    EXPECT_LT((dense.rowwise().sum().array() - 1.0).abs().maxCoeff(), 1e-12);
    double max_self = 0.0;
    for (Eigen::Index i = 0; i < n; ++i) max_self = std::max(max_self, dense(i, i));
    if (rule == ValueBandwidthRule::kMedianNeighbour) max_self_median = max_self;
    if (rule == ValueBandwidthRule::kAdaptive) max_self_adaptive = max_self;
    if (rule == ValueBandwidthRule::kStateScale) {
      // Silverman: h = std(s) (4 / (3 n))^(1/5) in 1D.
      const double mean = states.col(0).mean();
      const double sd = std::sqrt((states.col(0).array() - mean).square().sum() / n);
      EXPECT_NEAR(h, sd * std::pow(4.0 / (3.0 * n), 0.2), 1e-12 * sd);
    }
  }
  std::cout << "largest self weight: median h " << max_self_median << ", adaptive h "
            << max_self_adaptive << "\n";
  // In the sparse tails the median h collapses a row onto its own sample;
  // the adaptive one never gives a sample much more than its share.
  EXPECT_GT(max_self_median, 0.9);
  EXPECT_LT(max_self_adaptive, max_self_median);
  ContinuousCrIrlOptions bad = DefaultOptions();
  EXPECT_EQ(ValueAveragingOperator(policy, Vector::Zero(2), states, actions, bad, nullptr)
                .status()
                .code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(ValueAveraging, NamesRoundTrip) {
  for (ValueEstimator e : {ValueEstimator::kKernelImportance, ValueEstimator::kAuthors}) {
    EXPECT_EQ(*ParseValueEstimator(ValueEstimatorName(e)), e);
  }
  for (ValueBandwidthRule r : {ValueBandwidthRule::kMedianNeighbour, ValueBandwidthRule::kAdaptive,
                               ValueBandwidthRule::kStateScale}) {
    EXPECT_EQ(*ParseValueBandwidthRule(ValueBandwidthRuleName(r)), r);
  }
  EXPECT_THAT(ParseValueEstimator("nearest").status().message(), HasSubstr("value_estimator"));
  EXPECT_THAT(ParseValueBandwidthRule("cv").status().message(), HasSubstr("value_bandwidth_rule"));
}

TEST(ContinuousCrIrl, UserThetaSkipsBehaviouralCloning) {
  ContinuousCrIrlOptions o = DefaultOptions();
  o.theta = Vector::Constant(1, Case1D().gain(0, 0));
  auto r = SolveContinuous(Case1D().data, o);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_TRUE(r->summary.theta_given);
  EXPECT_EQ(r->theta(0), Case1D().gain(0, 0));
}

// 1D: the reduced path hands the projector the samples sorted by state
// (T is banded in that order; KLU then factorises the transient block as
// given). The reward is the one of the index-order reference to 1e-9.
TEST(ContinuousCrIrl, SortedStateOrderGivesTheIndexOrderReward) {
  auto data = testutil::SampleLqgExpert(lqg::Spec1D(), 1.0, /*num_episodes=*/60, /*seed=*/21);
  ASSERT_TRUE(data.ok()) << data.status();
  ContinuousCrIrlOptions o = DefaultOptions();
  o.solver = SolverPath::kReduced;
  auto sorted = testutil::SolveContinuousWithProjector(*data, o);
  ASSERT_TRUE(sorted.ok()) << sorted.status();
  o.projector.use_banded_order = false;
  auto index_order = testutil::SolveContinuousWithProjector(*data, o);
  ASSERT_TRUE(index_order.ok()) << index_order.status();
  EXPECT_TRUE(sorted->summary.projector->given_order);
  EXPECT_FALSE(index_order->summary.projector->given_order);
  EXPECT_EQ(sorted->summary.eco_r.dimension, index_order->summary.eco_r.dimension);
  EXPECT_LT((sorted->reward - index_order->reward).norm(), 1e-9 * index_order->reward.norm())
      << "sorted " << sorted->reward.head(3).transpose() << " vs index order "
      << index_order->reward.head(3).transpose();
}

}  // namespace
}  // namespace crirl

namespace crirl {
namespace {

// Thesis Table 5.3 (20 trajectories): CR-IRL's [0,1]-scaled reward has a
// strongly negative Hessian at k_ML, the original reward's is near -6.
TEST(ContinuousCrIrlThesis, ScaledRewardHessianIsStronglyNegativeOnTwentyTrajectories) {
  for (double variance : {1.0, 0.01}) {
    const Matrix sigma = Matrix::Constant(1, 1, variance);
    auto data = testutil::SampleLqgExpert(lqg::Spec1D(), variance, /*num_episodes=*/20,
                                          /*seed=*/2017);
    ASSERT_TRUE(data.ok()) << data.status();
    ContinuousCrIrlOptions o;
    o.covariance = sigma;
    auto r = SolveContinuous(*data, o);
    ASSERT_TRUE(r.ok()) << r.status();
    ASSERT_EQ(r->scaled_reward_hessian_eigenvalues.size(), 1);
    ASSERT_TRUE(r->data_reward_hessian_eigenvalues.has_value());
    const double crirl = r->scaled_reward_hessian_eigenvalues(0);
    const double original = (*r->data_reward_hessian_eigenvalues)(0);
    std::cout << "sigma^2 = " << variance << ": k_ML = " << r->theta(0)
              << ", Hessian of the [0,1]-scaled CR-IRL reward " << crirl
              << ", of the [0,1]-scaled original reward " << original << "\n";
    EXPECT_LT(crirl, 0.0);
    // "Strongly negative": far below the original reward's curvature under
    // the same scaling (measured: -1676 vs -20.3 at sigma^2 = 1, -35898 vs
    // -112.7 at 0.01; thesis -1854 and -28702 for CR-IRL).
    EXPECT_LT(crirl, 20.0 * std::min(original, -1.0));
  }
}

}  // namespace
}  // namespace crirl
