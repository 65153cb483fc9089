#include "core/eval/policy_gradient.h"

#include <cmath>
#include <cstdio>
#include <vector>

#include "absl/status/status.h"
#include "core/base/types.h"
#include "core/continuous/gaussian_policy.h"
#include "core/envs/lqg.h"
#include "core/eval/finite_policy_gradient.h"
#include "core/finite/boltzmann_policy.h"
#include "core/finite/finite_mdp.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/status_matchers.h"

namespace crirl::eval {
namespace {

using ::crirl::testutil::StatusIs;

using ::testing::HasSubstr;

// 3 live states + absorbing state 3; action 1 in state 2 ends the episode
// with probability 0.5, so episodes have different lengths.
FiniteMdp ChainMdp() {
  FiniteMdp mdp{.num_states = 4, .num_actions = 2, .gamma = 0.9};
  mdp.absorbing_state = 3;
  mdp.transitions.resize(8);
  mdp.transitions[0 * 2 + 0] = {{0, 0.8}, {1, 0.2}};
  mdp.transitions[0 * 2 + 1] = {{1, 0.7}, {0, 0.3}};
  mdp.transitions[1 * 2 + 0] = {{0, 0.6}, {1, 0.4}};
  mdp.transitions[1 * 2 + 1] = {{2, 0.9}, {1, 0.1}};
  mdp.transitions[2 * 2 + 0] = {{1, 1.0}};
  mdp.transitions[2 * 2 + 1] = {{3, 0.5}, {2, 0.5}};
  mdp.transitions[3 * 2 + 0] = {{3, 1.0}};
  mdp.transitions[3 * 2 + 1] = {{3, 1.0}};
  mdp.reward.resize(4, 2);
  mdp.reward << 0.0, -0.5, 0.2, -0.1, 1.0, 2.0, 0.0, 0.0;
  mdp.initial = Vector::Zero(4);
  mdp.initial << 0.6, 0.4, 0.0, 0.0;
  return mdp;
}

struct FiniteCase {
  FiniteMdp mdp = ChainMdp();
  BoltzmannPolicy policy = *BoltzmannPolicy::CreateTabular(4, 2, 0.0);
  Vector theta;
  int32_t horizon = 12;
  FiniteCase() {
    theta = Vector::Zero(policy.num_params());
    theta << 0.3, -0.2, 0.1, 0.0, -0.4, 0.5, 0.2, 0.0;
  }
  double ExactReturn(const Vector& th) const {
    return ExactFiniteHorizonReturn(mdp, mdp.reward, policy.ProbabilityTable(th), horizon)
        ->discounted;
  }
  Vector ExactGradient() const {
    Vector g(theta.size());
    const double h = 1e-5;
    for (Eigen::Index j = 0; j < theta.size(); ++j) {
      Vector p = theta, q = theta;
      p(j) += h;
      q(j) -= h;
      g(j) = (ExactReturn(p) - ExactReturn(q)) / (2 * h);
    }
    return g;
  }
  std::vector<ScoredEpisode> Sample(int32_t num_episodes, uint64_t seed) const {
    SamplingOptions opts;
    opts.num_episodes = num_episodes;
    opts.horizon = horizon;
    opts.seed = seed;
    FiniteDataset data = *SampleEpisodes(mdp, policy.ProbabilityTable(theta), opts);
    std::vector<ScoredEpisode> out(data.episodes.size());
    for (size_t i = 0; i < out.size(); ++i) {
      const auto& steps = data.episodes[i].steps;
      out[i].scores.resize(steps.size(), policy.num_params());
      out[i].rewards.resize(steps.size());
      for (size_t t = 0; t < steps.size(); ++t) {
        out[i].scores.row(t) = policy.Score(theta, steps[t].state, steps[t].action).transpose();
        out[i].rewards(t) = steps[t].reward;
      }
    }
    return out;
  }
};

TEST(PolicyGradient, ExactFiniteHorizonReturnMatchesSampledMean) {
  FiniteCase c;
  SamplingOptions opts;
  opts.num_episodes = 20000;
  opts.horizon = c.horizon;
  FiniteDataset data = *SampleEpisodes(c.mdp, c.policy.ProbabilityTable(c.theta), opts);
  double sum = 0, sum_sq = 0, und = 0;
  for (const auto& e : data.episodes) {
    double g = 0, d = 1;
    for (const auto& s : e.steps) {
      g += d * s.reward;
      und += s.reward;
      d *= c.mdp.gamma;
    }
    sum += g;
    sum_sq += g * g;
  }
  const double n = opts.num_episodes, mean = sum / n;
  const double se = std::sqrt((sum_sq / n - mean * mean) / n);
  const FiniteHorizonReturn exact =
      *ExactFiniteHorizonReturn(c.mdp, c.mdp.reward, c.policy.ProbabilityTable(c.theta), c.horizon);
  std::printf("exact %.5f sampled %.5f se %.5f; undiscounted exact %.5f sampled %.5f\n",
              exact.discounted, mean, se, exact.undiscounted, und / n);
  EXPECT_LT(std::abs(exact.discounted - mean), 3 * se);
  EXPECT_GT(exact.undiscounted, exact.discounted);  // rewards mostly positive here
}

TEST(PolicyGradient, EstimatesMatchExactGradientOnChainMdp) {
  FiniteCase c;
  const Vector exact = c.ExactGradient();
  const std::vector<ScoredEpisode> episodes = c.Sample(4000, 7);
  for (GradientEstimator est : {GradientEstimator::kReinforce, GradientEstimator::kGpomdp}) {
    const GradientEstimate g = *EstimateGradient(episodes, c.mdp.gamma, est);
    for (Eigen::Index j = 0; j < exact.size(); ++j) {
      std::printf("%s j=%ld exact %+.5f est %+.5f se %.5f z %+.2f\n",
                  est == GradientEstimator::kReinforce ? "RF" : "GP", static_cast<long>(j),
                  exact(j), g.gradient(j), g.standard_error(j),
                  (g.gradient(j) - exact(j)) / g.standard_error(j));
      // The absorbing state's parameters have zero gradient and zero error.
      EXPECT_LE(std::abs(g.gradient(j) - exact(j)), 3.0 * g.standard_error(j) + 1e-9) << "j=" << j;
    }
    // The test only has teeth if the errors are small against the gradient.
    EXPECT_LT(g.standard_error.maxCoeff(), 0.1 * exact.cwiseAbs().maxCoeff());
  }
}

// 1D LQG (Table 5.1) with a Gaussian policy: d/dk of the closed-form
// ExpectedReturn against both estimators, and G(PO)MDP's variance below
// REINFORCE's on the same episodes.
TEST(PolicyGradient, EstimatesMatchClosedFormGradientOnLqg) {
  const lqg::LqgSpec spec = lqg::Spec1D();
  const double k = -0.4, variance = 0.1;
  const Matrix sigma = Matrix::Constant(1, 1, variance);
  const double h = 1e-5;
  const double exact = (*lqg::ExpectedReturn(spec, Matrix::Constant(1, 1, k + h), sigma) -
                        *lqg::ExpectedReturn(spec, Matrix::Constant(1, 1, k - h), sigma)) /
                       (2 * h);
  GaussianLinearPolicy policy = *GaussianLinearPolicy::Create(sigma, 1);
  const Vector theta = Vector::Constant(1, k);
  lqg::SamplingOptions opts;
  opts.num_episodes = 1000;
  opts.seed = 3;
  const ContinuousDataset data = *lqg::SampleEpisodes(spec, policy.Gain(theta), sigma, opts);
  std::vector<ScoredEpisode> episodes;
  for (const auto& e : data.episodes) {
    episodes.push_back({policy.ScoreMatrix(theta, e.states, e.actions), e.rewards});
  }
  const GradientEstimate rf = *EstimateGradient(episodes, spec.gamma, GradientEstimator::kReinforce);
  const GradientEstimate gp = *EstimateGradient(episodes, spec.gamma, GradientEstimator::kGpomdp);
  std::printf("exact %.4f  RF %.4f (se %.4f)  GPOMDP %.4f (se %.4f)  variance ratio GP/RF %.4f\n",
              exact, rf.gradient(0), rf.standard_error(0), gp.gradient(0), gp.standard_error(0),
              std::pow(gp.standard_error(0) / rf.standard_error(0), 2));
  EXPECT_LT(std::abs(rf.gradient(0) - exact), 3 * rf.standard_error(0));
  EXPECT_LT(std::abs(gp.gradient(0) - exact), 3 * gp.standard_error(0));
  EXPECT_LT(rf.standard_error(0), 0.2 * std::abs(exact));
  EXPECT_LT(gp.standard_error(0), rf.standard_error(0));
}

TEST(PolicyGradient, ReinforceBaselineIsTheOptimalComponentWiseRatio) {
  // Two episodes, one parameter: g = (1, 2), R = (3, -1):
  // b = (1*3 + 4*(-1)) / 5 = -0.2, x = (1 * 3.2, 2 * -0.8) = (3.2, -1.6).
  std::vector<ScoredEpisode> episodes(2);
  episodes[0].scores = Matrix::Constant(1, 1, 1.0);
  episodes[0].rewards = Vector::Constant(1, 3.0);
  episodes[1].scores = Matrix::Constant(1, 1, 2.0);
  episodes[1].rewards = Vector::Constant(1, -1.0);
  const GradientEstimate g = *EstimateGradient(episodes, 0.9, GradientEstimator::kReinforce);
  EXPECT_NEAR(g.baseline(0), -0.2, 1e-12);
  EXPECT_NEAR(g.gradient(0), 0.8, 1e-12);
  EXPECT_NEAR(g.standard_error(0), std::sqrt(2 * 2.4 * 2.4 / 1.0 / 2.0), 1e-12);
  // One step per episode: G(PO)MDP is the same estimator.
  const GradientEstimate p = *EstimateGradient(episodes, 0.9, GradientEstimator::kGpomdp);
  EXPECT_NEAR(p.gradient(0), 0.8, 1e-12);
}

TEST(PolicyGradient, RejectsBadInput) {
  std::vector<ScoredEpisode> one(1);
  one[0].scores = Matrix::Zero(2, 1);
  one[0].rewards = Vector::Zero(2);
  EXPECT_EQ(EstimateGradient(one, 0.9, GradientEstimator::kReinforce).status().code(),
            absl::StatusCode::kInvalidArgument);
  std::vector<ScoredEpisode> two = {one[0], one[0]};
  two[1].rewards = Vector::Zero(3);
  EXPECT_THAT(EstimateGradient(two, 0.9, GradientEstimator::kGpomdp).status().message(),
              HasSubstr("episodes[1].rewards"));
  two[1].rewards = Vector::Zero(2);
  EXPECT_EQ(EstimateGradient(two, 1.5, GradientEstimator::kGpomdp).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(Adam, MinimisesAQuadratic) {
  // f(x) = 1/2 (x - c)^T D (x - c), badly scaled.
  Vector c(3);
  c << 1.0, -2.0, 0.5;
  Vector d(3);
  d << 100.0, 1.0, 0.01;
  AdamOptions opts;
  opts.learning_rate = 0.05;
  Adam adam = *Adam::Create(3, opts);
  Vector x = Vector::Zero(3);
  for (int i = 0; i < 3000; ++i) {
    const Vector grad = d.cwiseProduct(x - c);
    ASSERT_TRUE(adam.Ascend(-grad, &x).ok());
  }
  std::printf("Adam after 3000 steps: |x - c|_inf = %.3g\n", (x - c).cwiseAbs().maxCoeff());
  EXPECT_LT((x - c).cwiseAbs().maxCoeff(), 1e-2);
  EXPECT_EQ(adam.num_steps(), 3000);
}

TEST(Adam, FirstStepIsLearningRateTimesSign) {
  // Bias correction makes the first step alpha * g / (|g| + eps).
  Adam adam = *Adam::Create(2, {});
  Vector x = Vector::Zero(2);
  Vector g(2);
  g << 5.0, -0.3;
  ASSERT_TRUE(adam.Ascend(g, &x).ok());
  EXPECT_NEAR(x(0), 0.001, 1e-9);
  EXPECT_NEAR(x(1), -0.001, 1e-9);
  AdamOptions bad;
  bad.beta1 = 1.0;
  EXPECT_THAT(Adam::Create(2, bad).status(), StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(adam.Ascend(Vector::Zero(3), &x), StatusIs(absl::StatusCode::kInvalidArgument));
}

// The thesis authors' Adam (no bias correction): step t is
// alpha m_t / (sqrt(v_t) + eps) with m_t, v_t the raw moving averages; for a
// constant gradient g, m_t = (1 - b1^t) g and v_t = (1 - b2^t) g^2, so the
// first step is alpha (1 - b1) / sqrt(1 - b2) = 3.162 alpha (the issue's
// "about 3.2 x lr"), and it decays towards alpha as t grows.
TEST(Adam, WithoutBiasCorrectionFirstStepsAreAboutThreeTimesLarger) {
  AdamOptions o;
  o.learning_rate = 0.008;
  o.bias_correction = false;
  Adam raw = *Adam::Create(1, o);
  Adam corrected = *Adam::Create(1, AdamOptions{.learning_rate = 0.008});
  Vector x = Vector::Zero(1), y = Vector::Zero(1);
  const Vector g = Vector::Constant(1, 2.5);
  double previous = 0.0;
  for (int t = 1; t <= 50; ++t) {
    ASSERT_TRUE(raw.Ascend(g, &x).ok());
    ASSERT_TRUE(corrected.Ascend(g, &y).ok());
    const double step = x(0) - previous;
    previous = x(0);
    const double expected = 0.008 * (1 - std::pow(0.9, t)) /
                            (std::sqrt(1 - std::pow(0.999, t)) * 2.5 + 1e-8) * 2.5;
    EXPECT_NEAR(step, expected, 1e-12) << t;
    if (t == 1) EXPECT_NEAR(step / 0.008, 0.1 / std::sqrt(0.001), 1e-6);
  }
  // The corrected Adam moved 50 alpha; the raw one further.
  EXPECT_NEAR(y(0), 50 * 0.008, 1e-8);
  EXPECT_GT(x(0), 1.5 * y(0));
}

}  // namespace
}  // namespace crirl::eval
