// Continuous CR-IRL under the Gaussian RBF policy of thesis eq. (5.8), and
// the linear path's numbers pinned bit for bit across the change that made
// SolveContinuous generic over the policy.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "core/continuous/continuous_crirl.h"
#include "core/continuous/gaussian_policy.h"
#include "core/envs/lqg.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace crirl {
namespace {

// The 1D LQG (thesis 5.3) under K* with sigma^2 = 1, 8 episodes: the linear
// path's outputs, recorded (as hexadecimal doubles) from commit c14e7e2,
// before SolveContinuous took either policy. The dense path still matches
// bit for bit; the reduced path to 1e-10 relative since issue 13 (the
// projector's LU is KLU, small closed classes a dense LU, sums in row
// order: measured differences ~1e-12).
TEST(ContinuousCrIrlLinearPin, LinearPathIsBitIdenticalToBeforeTheRbfPolicy) {
  const lqg::LqgSpec spec = lqg::Spec1D();
  const Matrix gain = *lqg::OptimalGain(spec);
  const Matrix sigma = Matrix::Constant(1, 1, 1.0);
  lqg::SamplingOptions so;
  so.num_episodes = 8;
  so.seed = 11;
  const ContinuousDataset data = *lqg::SampleEpisodes(spec, gain, sigma, so);
  for (SolverPath path : {SolverPath::kReduced, SolverPath::kDense}) {
    ContinuousCrIrlOptions o;
    o.covariance = sigma;
    o.solver = path;
    auto r = SolveContinuous(data, o);
    ASSERT_TRUE(r.ok()) << r.status();
    const double values[] = {r->theta(0), r->reward(0), r->reward(17), r->reward.sum(),
                             r->value_bandwidth, r->summary.reward_hessian_trace,
                             r->summary.first_order_residual};
    const std::vector<double> expected =
        path == SolverPath::kReduced
            ? std::vector<double>{-0x1.36a77f544885fp-1, 0x1.7364d8426b959p-6,
                                  0x1.1eac3a1a8561ap-8,  -0x1.80d3635cdd156p-2,
                                  0x1.555fcf3677dep-6,   -0x1.640010f1a08d6p+8,
                                  0x1.dab7479a0b95fp-4}
            : std::vector<double>{-0x1.36a77f544885fp-1, 0x1.78406643413abp-6,
                                  0x1.224de7ae5b5cfp-8,  0x1.c96f6d76aa42ap-3,
                                  0x1.555fcf3677dep-6,   -0x1.5f6771731981p+8,
                                  0x1.65630b9811eaep-4};
    for (size_t i = 0; i < expected.size(); ++i) {
      if (path == SolverPath::kDense) {
        EXPECT_EQ(values[i], expected[i]) << "value " << i << " on the "
                                          << SolverPathName(path) << " path: " << std::hexfloat
                                          << values[i] << " vs " << expected[i];
      } else {
        EXPECT_NEAR(values[i], expected[i], 1e-10 * std::abs(expected[i]))
            << "value " << i << " on the " << SolverPathName(path) << " path";
      }
    }
    EXPECT_EQ(r->summary.policy_model, "gaussian-linear");
    EXPECT_FALSE(r->rbf_policy.has_value());
  }
}

// ---------------------------------------------------------------- RBF

// A 1-D regulator driven by an RBF expert (eq. 5.8): s' = clip(s + 0.5 a +
// N(0, 0.05^2), [-2, 2]), a ~ N(w*^T phi(s), 0.2^2), s_0 ~ U(-2, 2), 20
// steps; w* is the 7-centre RBF fit of the controller a = -(s - 0.5) on
// [-2, 2]. The data's reward is -(s - 0.5)^2.
constexpr double kTarget = 0.5;
constexpr double kSigma = 0.2;

struct RbfCase {
  GaussianRbfPolicy expert;
  Vector weights;
  ContinuousDataset data;
};

ContinuousCrIrlOptions RbfOptions() {
  ContinuousCrIrlOptions o;
  o.policy = ContinuousPolicyModel::kGaussianRbf;
  o.rbf.centres_per_dim = 7;
  o.rbf.lower = Vector::Constant(1, -2.0);
  o.rbf.upper = Vector::Constant(1, 2.0);
  o.covariance = Matrix::Constant(1, 1, kSigma * kSigma);
  o.bc_ridge = 1e-6;
  return o;
}

const RbfCase& Rbf1D() {
  static RbfCase* c = [] {
    // The expert is the policy SolveContinuous builds from RbfOptions().
    const ContinuousCrIrlOptions o = RbfOptions();
    GaussianRbfPolicy expert = *BuildRbfPolicy(o, Matrix::Constant(1, 1, 0.0));
    Matrix grid(201, 1), controller(201, 1);
    for (int i = 0; i < 201; ++i) {
      grid(i, 0) = -2.0 + 0.02 * i;
      controller(i, 0) = -(grid(i, 0) - kTarget);
    }
    Vector weights = *FitGaussianRbfPolicy(expert, grid, controller, 1e-8);
    std::mt19937_64 rng(2017);
    std::uniform_real_distribution<double> start(-2.0, 2.0);
    std::normal_distribution<double> noise(0.0, 0.05);
    ContinuousDataset data;
    data.state_dim = 1;
    data.action_dim = 1;
    data.gamma = 0.9;
    for (int e = 0; e < 60; ++e) {
      const int steps = 10;
      ContinuousEpisode ep;
      ep.states.resize(steps, 1);
      ep.actions.resize(steps, 1);
      ep.rewards.resize(steps);
      double s = start(rng);
      for (int t = 0; t < steps; ++t) {
        const Vector state = Vector::Constant(1, s);
        const double a = expert.Sample(weights, state, &rng);
        ep.states(t, 0) = s;
        ep.actions(t, 0) = a;
        ep.rewards(t) = -(s - kTarget) * (s - kTarget);
        s = std::clamp(s + 0.5 * a + noise(rng), -2.0, 2.0);
      }
      data.episodes.push_back(std::move(ep));
    }
    return new RbfCase{std::move(expert), std::move(weights), std::move(data)};
  }();
  return *c;
}

TEST(ContinuousCrIrlRbf, BehaviouralCloningRecoversTheExpertWeights) {
  const RbfCase& c = Rbf1D();
  auto r = SolveContinuous(c.data, RbfOptions());
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_EQ(r->theta.size(), 7);
  ASSERT_TRUE(r->rbf_policy.has_value());
  EXPECT_EQ(r->rbf_policy->centres(), c.expert.centres());
  EXPECT_EQ(r->summary.policy_model, "gaussian-rbf");
  ASSERT_TRUE(r->summary.rbf.has_value());
  EXPECT_EQ(r->summary.rbf->num_centres, 7);
  EXPECT_NEAR(r->summary.rbf->width, 1.0 / (2.0 * (4.0 / 6.0) * (4.0 / 6.0)), 1e-15);
  EXPECT_EQ(r->summary.rbf->variance, kSigma * kSigma);
  // Wide, overlapping features make single weights poorly determined
  // (measured relative error 0.22), the mean they give is not: over the
  // visited states its RMS error is a fraction of sigma (measured 0.015).
  const double weight_error = (r->theta - c.weights).norm() / c.weights.norm();
  const Matrix states = c.data.StackedStates();
  const Matrix phi = r->rbf_policy->FeatureMatrix(states);
  const double mean_rms =
      (phi * (r->theta - c.weights)).norm() / std::sqrt(static_cast<double>(states.rows()));
  std::printf("RBF BC: relative weight error %.4f, RMS mean error over the samples %.4f\n",
              weight_error, mean_rms);
  EXPECT_LT(weight_error, 0.35);
  EXPECT_LT(mean_rms, 0.1 * kSigma);
  EXPECT_EQ(r->summary.num_params, 7);
  EXPECT_EQ(r->summary.eco_q.policy_rank, 7);
}

TEST(ContinuousCrIrlRbf, RecoveredRewardPrefersTheExpertsAction) {
  const RbfCase& c = Rbf1D();
  for (SolverPath path : {SolverPath::kReduced, SolverPath::kDense}) {
    ContinuousCrIrlOptions o = RbfOptions();
    o.solver = path;
    auto r = SolveContinuous(c.data, o);
    ASSERT_TRUE(r.ok()) << r.status();
    EXPECT_NEAR(r->reward.norm(), 1.0, 1e-12);
    // Thesis Table 5.3 on this problem: under the [0, 1]-scaled recovered
    // reward the BC parameters are a strict local maximum along nearly every
    // direction, far more sharply than under the data's own reward (whose
    // Hessian here is indefinite). Measured: [-395, 0.64] reduced, [-372,
    // 0.62] dense; the data's reward [-3.4, 20.8].
    ASSERT_TRUE(r->data_reward_hessian_eigenvalues.has_value());
    const Vector& ours = r->scaled_reward_hessian_eigenvalues;
    const Vector& original = *r->data_reward_hessian_eigenvalues;
    // The ranking over the samples: the reward falls with the squared
    // deviation of the action from the fitted mean. The episode-level
    // Hessian estimator (2.39) ties a sample's reward to its episode's
    // scores, not to its own action, so the correlation is weak (measured
    // -0.08) but of the sign the second-order criterion asks for.
    const Matrix states = c.data.StackedStates();
    const Matrix actions = c.data.StackedActions();
    const Vector mean = r->rbf_policy->FeatureMatrix(states) * r->theta;
    const Vector deviation = (actions.col(0) - mean).array().square().matrix();
    const Vector x = deviation.array() - deviation.mean();
    const Vector y = r->reward.array() - r->reward.mean();
    const double corr = x.dot(y) / (x.norm() * y.norm());
    std::printf("RBF %s: scaled Hessian eigenvalues [%.4g, %.4g] (data reward [%.4g, %.4g]), "
                "corr(reward, (a - mean)^2) %.3f\n",
                std::string(SolverPathName(path)).c_str(), ours.minCoeff(), ours.maxCoeff(),
                original.minCoeff(), original.maxCoeff(), corr);
    EXPECT_LT(ours.minCoeff(), 50.0 * original.minCoeff());
    EXPECT_LT(ours.maxCoeff(), 0.01 * -ours.minCoeff());
    EXPECT_LT(ours.sum(), 0.0);
    EXPECT_GT(original.maxCoeff(), 0.0);
    EXPECT_LT(corr, -0.05);
    EXPECT_LT(r->summary.reward_hessian_trace, 0.0);
  }
}

TEST(ContinuousCrIrlRbf, DefaultGridSpansTheDataAndTheWidthFollowsItsSpacing) {
  Matrix states(4, 2);
  states << -1, 10, 3, 12, 0, 11, 2, 14;
  ContinuousCrIrlOptions o;
  o.policy = ContinuousPolicyModel::kGaussianRbf;
  o.rbf.centres_per_dim = 3;
  o.rbf.bias = true;
  auto p = BuildRbfPolicy(o, states);
  ASSERT_TRUE(p.ok()) << p.status();
  EXPECT_EQ(p->num_centres(), 9);
  EXPECT_EQ(p->num_params(), 10);
  EXPECT_EQ(p->centres().row(0), (Eigen::RowVector2d(-1, 10)));
  EXPECT_EQ(p->centres().row(8), (Eigen::RowVector2d(3, 14)));
  EXPECT_EQ(p->centres().row(4), (Eigen::RowVector2d(1, 12)));
  // Spacings 2 and 2: delta = 1 / (2 * 2^2).
  EXPECT_DOUBLE_EQ(p->deltas()(0), 0.125);
  EXPECT_EQ(p->variance(), 1.0);
  o.rbf.width = 0.01;
  EXPECT_EQ(BuildRbfPolicy(o, states)->deltas()(0), 0.01);
}

// Row j of the averaging operator under the RBF policy against an
// independent evaluation with LogDensity: w_ji propto K_S(s_j, s_i)
// pi(a_i|s_j) / pi(a_i|s_i) over the k_S nearest (module comment of
// continuous_crirl.h).
TEST(ContinuousCrIrlRbf, ValueAveragingUsesTheRbfDensity) {
  const RbfCase& c = Rbf1D();
  const Matrix states = c.data.StackedStates().topRows(200);
  const Matrix actions = c.data.StackedActions().topRows(200);
  ContinuousCrIrlOptions o = RbfOptions();
  o.value_neighbors = 6;
  o.value_bandwidth = 0.3;
  double h = 0.0;
  auto op = ValueAveragingOperator(c.expert, c.weights, states, actions, o, &h);
  ASSERT_TRUE(op.ok()) << op.status();
  EXPECT_EQ(h, 0.3);
  const Matrix dense = Matrix(*op);
  for (int j : {0, 57, 123, 199}) {
    EXPECT_NEAR(dense.row(j).sum(), 1.0, 1e-12);
    std::vector<double> weights;
    double sum = 0.0;
    for (int i = 0; i < 200; ++i) {
      if (dense(j, i) == 0.0) continue;
      const Vector sj = states.row(j).transpose(), si = states.row(i).transpose();
      const double d = sj(0) - si(0);
      const double w = std::exp(-0.5 * d * d / (0.3 * 0.3) +
                                c.expert.LogDensity(c.weights, sj, actions(i, 0)) -
                                c.expert.LogDensity(c.weights, si, actions(i, 0)));
      weights.push_back(w);
      sum += w;
    }
    ASSERT_EQ(weights.size(), 6u);
    int q = 0;
    for (int i = 0; i < 200; ++i) {
      if (dense(j, i) == 0.0) continue;
      EXPECT_NEAR(dense(j, i), weights[q++] / sum, 1e-12) << "row " << j << " column " << i;
    }
  }
  // Shapes that do not fit the policy.
  EXPECT_EQ(ValueAveragingOperator(c.expert, Vector::Zero(3), states, actions, o, nullptr)
                .status()
                .code(),
            absl::StatusCode::kInvalidArgument);
}

void ExpectInvalid(const ContinuousCrIrlOptions& o, const ContinuousDataset& data,
                   const std::string& field) {
  auto r = SolveContinuous(data, o);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument) << r.status();
  EXPECT_THAT(std::string(r.status().message()), ::testing::StartsWith(field + ":"))
      << r.status();
}

TEST(ContinuousCrIrlRbf, BadOptionsAreInvalidArgumentNamingTheField) {
  const RbfCase& c = Rbf1D();
  ContinuousCrIrlOptions o = RbfOptions();
  o.rbf.centres_per_dim = 0;
  ExpectInvalid(o, c.data, "rbf.centres_per_dim");
  o = RbfOptions();
  o.rbf.width = -1.0;
  ExpectInvalid(o, c.data, "rbf.width");
  o = RbfOptions();
  o.rbf.upper = Vector::Constant(1, -3.0);
  ExpectInvalid(o, c.data, "rbf.lower");
  o = RbfOptions();
  o.rbf.lower = Vector::Zero(2);
  o.rbf.upper = Vector::Ones(2);
  ExpectInvalid(o, c.data, "rbf.lower");
  o = RbfOptions();
  o.rbf.centres_per_dim = 5000;
  ExpectInvalid(o, c.data, "rbf.centres_per_dim");
  o = RbfOptions();
  o.covariance = Matrix::Identity(2, 2);
  ExpectInvalid(o, c.data, "covariance");
  o = RbfOptions();
  o.covariance = Matrix::Constant(1, 1, -1.0);
  ExpectInvalid(o, c.data, "covariance");
  o = RbfOptions();
  o.gain = GainStructure::kDiagonal;
  ExpectInvalid(o, c.data, "gain");
  o = RbfOptions();
  o.theta = Vector::Zero(3);
  ExpectInvalid(o, c.data, "theta");
  // Nearly constant features (delta 1e-4 on [-2, 2]) without a ridge: the
  // normal equations of B.7 are singular; the error names the option.
  o = RbfOptions();
  o.rbf.width = 1e-4;
  o.bc_ridge = 0.0;
  ExpectInvalid(o, c.data, "bc_ridge");
  // A 2-D action: eq. (5.8) is scalar.
  ContinuousDataset two = c.data;
  two.action_dim = 2;
  for (ContinuousEpisode& e : two.episodes) {
    e.actions.conservativeResize(Eigen::NoChange, 2);
    e.actions.col(1).setZero();
  }
  ExpectInvalid(RbfOptions(), two, "policy");
  EXPECT_EQ(*ParseContinuousPolicyModel("rbf"), ContinuousPolicyModel::kGaussianRbf);
  EXPECT_EQ(*ParseContinuousPolicyModel("linear"), ContinuousPolicyModel::kGaussianLinear);
  EXPECT_EQ(ParseContinuousPolicyModel("quadratic").status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace crirl
