#include "core/steps/generalization.h"

#include <algorithm>
#include <cmath>
#include <iostream>
#include <limits>
#include <vector>

#include "core/continuous/continuous_crirl.h"
#include "core/envs/lqg.h"
#include "absl/strings/str_join.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/expert_data.h"
#include "tests/support/status_matchers.h"

namespace crirl {
namespace {

using ::crirl::testutil::StatusIs;
using ::testing::HasSubstr;

// J_R(k) of the 1D Gaussian policy N(k s, s2) under `model`'s reward, by
// Monte Carlo with common random numbers (the same seed for every k).
double ModelReturn(const KnnRewardModel& model, double k, double s2, uint64_t seed) {
  const lqg::LqgSpec spec = lqg::Spec1D();
  lqg::SamplingOptions so;
  so.num_episodes = 100;
  so.seed = seed;
  const ContinuousDataset data =
      *lqg::SampleEpisodes(spec, Matrix::Constant(1, 1, k), Matrix::Constant(1, 1, s2), so);
  const Vector r = *model.Evaluate(data.StackedStates(), data.StackedActions());
  double total = 0.0;
  Eigen::Index row = 0;
  for (const ContinuousEpisode& e : data.episodes) {
    double discount = 1.0;
    for (Eigen::Index t = 0; t < e.num_steps(); ++t, ++row) {
      total += discount * r(row);
      discount *= spec.gamma;
    }
  }
  return total / so.num_episodes;
}

// The maximiser of ModelReturn over k = -1.2, -1.15, ..., 0.
double LandscapeArgmax(const KnnRewardModel& model, double s2, uint64_t seed) {
  double best = -std::numeric_limits<double>::infinity(), arg = 0.0;
  for (int i = -24; i <= 0; ++i) {
    const double j = ModelReturn(model, 0.05 * i, s2, seed);
    if (j > best) {
      best = j;
      arg = 0.05 * i;
    }
  }
  return arg;
}

TEST(Generalization, NamesRoundTripAndUnknownNamesAreRefused) {
  for (Generalization g :
       {Generalization::kNone, Generalization::kQBasis, Generalization::kRewardBasis,
        Generalization::kScaledExtension, Generalization::kQBasisScaled,
        Generalization::kRewardBasisScaled}) {
    auto parsed = ParseGeneralization(GeneralizationName(g));
    ASSERT_TRUE(parsed.ok()) << parsed.status();
    EXPECT_EQ(*parsed, g);
  }
  EXPECT_EQ(BasisOf(Generalization::kRewardBasisScaled), Generalization::kRewardBasis);
  EXPECT_EQ(BasisOf(Generalization::kQBasisScaled), Generalization::kQBasis);
  EXPECT_EQ(BasisOf(Generalization::kScaledExtension), Generalization::kNone);
  EXPECT_TRUE(ScalesExtension(Generalization::kScaledExtension));
  EXPECT_FALSE(ScalesExtension(Generalization::kRewardBasis));
  EXPECT_THAT(ParseGeneralization("smooth").status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("generalize: unknown")));
}

TEST(Generalization, NullSpaceAnnihilatesTheConstraintAndIsOrthonormal) {
  Matrix c(2, 5);
  c << 1, 2, 0, -1, 3, 2, 4, 0, -2, 6;  // rank 1
  int32_t rank = -1;
  const Matrix n = NullSpace(c, &rank);
  EXPECT_EQ(rank, 1);
  ASSERT_EQ(n.cols(), 4);
  EXPECT_LT((c * n).norm(), 1e-12);
  EXPECT_LT((n.transpose() * n - Matrix::Identity(4, 4)).norm(), 1e-12);
  EXPECT_EQ(NullSpace(Matrix::Zero(1, 3), &rank).cols(), 3);
  EXPECT_EQ(rank, 0);
  Matrix a(4, 3);
  a << 1, 2, 3, 0, 1, 1, 1, 3, 4, 2, 0, 2;  // column 3 = column 1 + column 2
  const Matrix u = OrthonormalSpan(a);
  ASSERT_EQ(u.cols(), 2);
  EXPECT_LT((u.transpose() * u - Matrix::Identity(2, 2)).norm(), 1e-12);
  EXPECT_LT((a - u * (u.transpose() * a)).norm(), 1e-10);
}

TEST(Generalization, RbfFeaturesAreOneAtTheirCentresAndDeterministic) {
  Matrix z(6, 2);
  z << 0, 0, 1, 0, 0, 1, 2, 2, -1, 0.5, 0.1, 0.1;
  GeneralizeOptions o;
  o.basis_size = 3;
  double width = 0.0;
  auto b = RbfFeatures(z, o, &width);
  ASSERT_TRUE(b.ok()) << b.status();
  ASSERT_EQ(b->rows(), 6);
  ASSERT_EQ(b->cols(), 3);
  EXPECT_GT(width, 0.0);
  // Farthest-point sampling: the first centre is the sample nearest the mean
  // (0.35, 0.6): sample 2 (0, 1); the next the one farthest from it.
  EXPECT_DOUBLE_EQ((*b)(2, 0), 1.0);
  EXPECT_DOUBLE_EQ((*b)(3, 1), 1.0);  // (2, 2)
  EXPECT_LE(b->maxCoeff(), 1.0);
  EXPECT_GT(b->minCoeff(), 0.0);
  auto again = RbfFeatures(z, o, &width);
  EXPECT_EQ(*again, *b);
  o.basis_size = 100;  // capped at the number of samples
  EXPECT_EQ(RbfFeatures(z, o, &width)->cols(), 6);
  o.basis_size = 0;
  EXPECT_THAT(RbfFeatures(z, o, &width).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("generalize.basis_size")));
}

// The G(PO)MDP gradient over features, on the true 1D LQG reward as its one
// feature, against central finite differences of the exact return
// (lqg::ExpectedReturn; no clipping binds at these gains), and ~0 at k*.
TEST(Generalization, ScoreToGoGradientMatchesFiniteDifferencesOfTheExactReturn) {
  const lqg::LqgSpec spec = lqg::Spec1D();
  const double s2 = 1.0;
  const double kstar = (*lqg::OptimalGain(spec))(0, 0);
  const auto estimate = [&](double k, uint64_t seed) {
    lqg::SamplingOptions so;
    so.num_episodes = 4000;
    so.seed = seed;
    const ContinuousDataset data =
        *lqg::SampleEpisodes(spec, Matrix::Constant(1, 1, k), Matrix::Constant(1, 1, s2), so);
    const Matrix st = data.StackedStates(), ac = data.StackedActions();
    const Matrix scores = ((ac - k * st).array() * st.array() / s2).matrix();  // n x 1
    Matrix feature(st.rows(), 1);
    for (Eigen::Index j = 0; j < st.rows(); ++j) {
      feature(j, 0) = lqg::Reward(spec, st.row(j).transpose(), ac.row(j).transpose());
    }
    std::vector<int64_t> lengths;
    for (const auto& e : data.episodes) lengths.push_back(e.num_steps());
    return ScoreToGoGradient(scores, lengths, spec.gamma, feature)(0, 0);
  };
  const double k = -0.3, h = 1e-4;
  const double fd = (*lqg::ExpectedReturn(spec, Matrix::Constant(1, 1, k + h),
                                          Matrix::Constant(1, 1, s2)) -
                     *lqg::ExpectedReturn(spec, Matrix::Constant(1, 1, k - h),
                                          Matrix::Constant(1, 1, s2))) /
                    (2 * h);
  const double g = estimate(k, 21);
  std::cout << "dJ/dk at k = -0.3: G(PO)MDP " << g << ", finite differences " << fd << "\n";
  EXPECT_NEAR(g, fd, 0.1 * std::abs(fd));
  const double at_kstar = estimate(kstar, 22);
  std::cout << "at k* = " << kstar << ": " << at_kstar << "\n";
  EXPECT_LT(std::abs(at_kstar), 0.1 * std::abs(fd));
}

TEST(Generalization, HoldoutVerdictFollowsTheNewtonStep) {
  HoldoutDiagnostic d;
  d.folds = 2;
  d.heldout_gradient = Vector::Constant(1, 0.1);
  const Vector theta = Vector::Constant(1, -0.6);
  FinishHoldoutDiagnostic(Matrix::Constant(1, 1, -2.0), theta, 0.1, &d);
  EXPECT_TRUE(d.heldout_negative_definite);
  ASSERT_EQ(d.heldout_step.size(), 1);
  EXPECT_NEAR(d.heldout_step(0), 0.05, 1e-15);  // -H^{-1} g
  EXPECT_DOUBLE_EQ(d.tolerance, 0.1);           // 0.1 * max(1, |theta|)
  EXPECT_TRUE(d.optimum_at_expert);
  EXPECT_THAT(d.verdict, HasSubstr("is at the expert's policy on held-out data"));
  d.heldout_gradient = Vector::Constant(1, 1.0);
  FinishHoldoutDiagnostic(Matrix::Constant(1, 1, -2.0), theta, 0.1, &d);
  EXPECT_NEAR(d.heldout_step_norm, 0.5, 1e-15);
  EXPECT_FALSE(d.optimum_at_expert);
  EXPECT_THAT(d.verdict, HasSubstr("is not at the expert's policy"));
  FinishHoldoutDiagnostic(Matrix::Constant(1, 1, 3.0), theta, 0.1, &d);
  EXPECT_FALSE(d.heldout_negative_definite);
  EXPECT_TRUE(std::isinf(d.heldout_step_norm));
  EXPECT_THAT(d.verdict, HasSubstr("not negative definite"));
}

ContinuousCrIrlOptions LqgOptions(double s2, Generalization g) {
  ContinuousCrIrlOptions o;
  o.covariance = Matrix::Constant(1, 1, s2);
  o.knn.penalty.enabled = true;
  o.generalize.method = g;
  return o;
}

TEST(Generalization, BasisSolvesSatisfyTheirFirstOrderConditionWithinTheBasis) {
  const ContinuousDataset data = *testutil::SampleLqgExpert(lqg::Spec1D(), 1.0, 10, 31);
  for (Generalization g : {Generalization::kQBasis, Generalization::kRewardBasis}) {
    auto r = SolveContinuous(data, LqgOptions(1.0, g));
    ASSERT_TRUE(r.ok()) << r.status();
    const CrIrlSummary& s = r->summary;
    ASSERT_TRUE(s.generalization.has_value());
    EXPECT_EQ(s.generalization->method, g);
    EXPECT_EQ(s.generalization->basis_size, 25);
    EXPECT_EQ(s.generalization->constraint_rank, 1);
    EXPECT_GT(s.generalization->basis_width, 0.0);
    EXPECT_GE(s.generalization->dimension, 20);
    EXPECT_LE(s.generalization->dimension, 24);
    EXPECT_EQ(s.generalization->extension_state_bandwidth, 0.0);
    EXPECT_NEAR(r->reward.norm(), 1.0, 1e-12);
    ASSERT_EQ(s.reward_hessian_eigenvalues.size(), 1);
    EXPECT_LT(s.reward_hessian_eigenvalues(0), 0.0);
    EXPECT_EQ(r->model->options().state_bandwidth, 4.0);  // the thesis's extension
  }
  // reward-basis: the G(PO)MDP gradient of the selected reward vanishes.
  auto r = SolveContinuous(data, LqgOptions(1.0, Generalization::kRewardBasis));
  ASSERT_TRUE(r.ok());
  const Matrix st = data.StackedStates(), ac = data.StackedActions();
  const Matrix scores = ((ac - r->theta(0) * st).array() * st.array()).matrix();
  std::vector<int64_t> lengths;
  for (const auto& e : data.episodes) lengths.push_back(e.num_steps());
  const double g = ScoreToGoGradient(scores, lengths, data.gamma, r->reward)(0, 0);
  const double scale = ScoreToGoGradient(scores, lengths, data.gamma,
                                         Vector::Ones(st.rows()).cwiseProduct(st.col(0)))
                           .norm();
  EXPECT_LT(std::abs(g), 1e-9 * scale);
  // q-basis: ECO-Q within the basis, so the first-order residual of Q is 0
  // only for Q, not R; the reward is the shaped Q.
  auto bad = LqgOptions(1.0, Generalization::kQBasis);
  bad.generalize.basis_size = 0;
  EXPECT_THAT(SolveContinuous(data, bad).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("generalize.basis_size")));
}

TEST(Generalization, ScaledExtensionTakesItsBandwidthsFromTheData) {
  const ContinuousDataset data = *testutil::SampleLqgExpert(lqg::Spec1D(), 0.01, 10, 32);
  auto r = SolveContinuous(data, LqgOptions(0.01, Generalization::kScaledExtension));
  ASSERT_TRUE(r.ok()) << r.status();
  const Matrix st = data.StackedStates();
  const double sd = std::sqrt((st.array() - st.mean()).square().mean());
  const KnnRewardOptions& knn = r->model->options();
  EXPECT_NEAR(knn.state_bandwidth, sd, 1e-12);
  EXPECT_NEAR(knn.action_bandwidth, 0.1, 1e-12);
  EXPECT_NEAR(knn.penalty.bandwidth, 0.1, 1e-12);
  EXPECT_EQ(r->summary.generalization->extension_action_bandwidth, knn.action_bandwidth);
  // A bandwidth the caller chose is kept.
  auto given = LqgOptions(0.01, Generalization::kScaledExtension);
  given.knn.state_bandwidth = 2.0;
  auto kept = SolveContinuous(data, given);
  ASSERT_TRUE(kept.ok());
  EXPECT_EQ(kept->model->options().state_bandwidth, 2.0);
  EXPECT_NEAR(kept->model->options().action_bandwidth, 0.1, 1e-12);
  // The reward over the samples is Alg. 4.1's.
  auto thesis = SolveContinuous(data, LqgOptions(0.01, Generalization::kNone));
  ASSERT_TRUE(thesis.ok());
  EXPECT_LT((r->reward - thesis->reward).norm(), 1e-12);
  EXPECT_FALSE(thesis->summary.generalization.has_value());
}

// The folds' solves report inside the "holdout" phase ("fold 1/2: eco_r"):
// a job's timeline shows each phase of the solve once (they were reported
// again, fold by fold, as bc, occupancy, ... in the web view).
TEST(Generalization, HoldoutFoldsReportInsideTheHoldoutPhase) {
  const ContinuousDataset data = *testutil::SampleLqgExpert(lqg::Spec1D(), 1.0, 10, 33);
  std::vector<std::string> phases;
  std::vector<std::string> fold_messages;
  const ProgressCallback record = [&](const Progress& p) {
    if (phases.empty() || phases.back() != p.phase) phases.push_back(p.phase);
    if (p.phase == "holdout" && !p.message.empty()) fold_messages.push_back(p.message);
    return true;
  };
  auto r = SolveContinuous(data, LqgOptions(1.0, Generalization::kNone), record);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(std::count(phases.begin(), phases.end(), "bc"), 1) << absl::StrJoin(phases, " ");
  EXPECT_EQ(std::count(phases.begin(), phases.end(), "holdout"), 1) << absl::StrJoin(phases, " ");
  ASSERT_FALSE(fold_messages.empty());
  EXPECT_EQ(fold_messages.front().rfind("fold 1/2: ", 0), 0u) << fold_messages.front();
  EXPECT_EQ(fold_messages.back().rfind("fold 2/2: ", 0), 0u) << fold_messages.back();
}

TEST(Generalization, HoldoutDiagnosticIsInTheSummaryAndCanBeTurnedOff) {
  const ContinuousDataset data = *testutil::SampleLqgExpert(lqg::Spec1D(), 1.0, 10, 33);
  auto r = SolveContinuous(data, LqgOptions(1.0, Generalization::kNone));
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_TRUE(r->summary.holdout.has_value());
  const HoldoutDiagnostic& h = *r->summary.holdout;
  EXPECT_EQ(h.folds, 2);
  EXPECT_EQ(h.heldout_gradient.size(), 1);
  EXPECT_EQ(h.in_sample_gradient.size(), 1);
  EXPECT_EQ(h.heldout_hessian_eigenvalues.size(), 1);
  EXPECT_FALSE(h.verdict.empty());
  EXPECT_EQ(h.optimum_at_expert,
            h.heldout_negative_definite && h.heldout_step_norm <= h.tolerance);
  EXPECT_TRUE(r->summary.seconds.count("holdout"));
  auto o = LqgOptions(1.0, Generalization::kNone);
  o.holdout.folds = 0;
  auto off = SolveContinuous(data, o);
  ASSERT_TRUE(off.ok());
  EXPECT_FALSE(off->summary.holdout.has_value());
  EXPECT_LT((off->reward - r->reward).norm(), 1e-12);  // the diagnostic changes nothing
  // Too few episodes, or a fold whose solve fails: the diagnostic says so
  // and the solve still succeeds.
  const ContinuousDataset two = *testutil::SampleLqgExpert(lqg::Spec1D(), 1.0, 2, 34);
  auto few = SolveContinuous(two, LqgOptions(1.0, Generalization::kNone));
  ASSERT_TRUE(few.ok()) << few.status();
  ASSERT_TRUE(few->summary.holdout.has_value());
  EXPECT_FALSE(few->summary.holdout->available);
  EXPECT_FALSE(few->summary.holdout->optimum_at_expert);
  EXPECT_THAT(few->summary.holdout->verdict,
              HasSubstr("unavailable: 2 episodes are too few for 2 folds"));
  EXPECT_TRUE(h.available);
  o.holdout.folds = 1;
  EXPECT_THAT(SolveContinuous(data, o).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("holdout.folds")));
}

// On fresh 1D LQG data sets (sigma^2 = 0.01, 20 trajectories, the regime
// where Alg. 4.1's reward teaches worst), the return landscape of the
// reward-basis-scaled reward peaks within 0.1 of k* on most data sets, and
// its held-out Newton step is small there.
TEST(Generalization, RewardBasisScaledOptimumIsNearKStarOnFreshData) {
  const lqg::LqgSpec spec = lqg::Spec1D();
  const double kstar = (*lqg::OptimalGain(spec))(0, 0);
  int near = 0, at = 0;
  for (uint64_t seed = 6000; seed < 6004; ++seed) {
    const ContinuousDataset data = *testutil::SampleLqgExpert(spec, 0.01, 20, seed);
    auto r = SolveContinuous(data, LqgOptions(0.01, Generalization::kRewardBasisScaled));
    ASSERT_TRUE(r.ok()) << r.status();
    const double arg = LandscapeArgmax(*r->model, 0.01, seed + 77);
    std::cout << "seed " << seed << ": argmax " << arg << ", held-out step "
              << r->summary.holdout->heldout_step_norm << "\n";
    near += std::abs(arg - kstar) <= 0.1 ? 1 : 0;
    at += r->summary.holdout->optimum_at_expert ? 1 : 0;
  }
  EXPECT_GE(near, 3);
  EXPECT_GE(at, 2);
}

}  // namespace
}  // namespace crirl
