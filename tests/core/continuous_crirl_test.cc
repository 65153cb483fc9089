#include "core/continuous_crirl.h"

#include <algorithm>
#include <iostream>
#include <random>
#include <vector>

#include "core/envs/lqg.h"
#include "core/gaussian_policy.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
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
    lqg::SamplingOptions so;
    so.num_episodes = 8;
    so.seed = 11;
    out->data = *lqg::SampleEpisodes(out->spec, out->gain, out->sigma, so);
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

TEST(ContinuousCrIrl, UserThetaSkipsBehaviouralCloning) {
  ContinuousCrIrlOptions o = DefaultOptions();
  o.theta = Vector::Constant(1, Case1D().gain(0, 0));
  auto r = SolveContinuous(Case1D().data, o);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_TRUE(r->summary.theta_given);
  EXPECT_EQ(r->theta(0), Case1D().gain(0, 0));
}

}  // namespace
}  // namespace crirl

namespace crirl {
namespace {

// Thesis Table 5.3 (20 trajectories): CR-IRL's [0,1]-scaled reward has a
// strongly negative Hessian at k_ML, the original reward's is near -6.
TEST(ContinuousCrIrlThesis, ScaledRewardHessianIsStronglyNegativeOnTwentyTrajectories) {
  const lqg::LqgSpec spec = lqg::Spec1D();
  const Matrix gain = *lqg::OptimalGain(spec);
  for (double variance : {1.0, 0.01}) {
    const Matrix sigma = Matrix::Constant(1, 1, variance);
    lqg::SamplingOptions so;
    so.num_episodes = 20;
    so.seed = 2017;
    auto data = lqg::SampleEpisodes(spec, gain, sigma, so);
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
