#include "core/eval/evaluate.h"

#include <cmath>
#include <iostream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/continuous/knn_reward.h"
#include "core/envs/lqg.h"
#include "core/envs/taxi.h"
#include "tests/support/status_matchers.h"

namespace crirl::eval {
namespace {

using ::crirl::testutil::StatusIs;

using ::testing::HasSubstr;

TEST(EvaluateTaxi, TrueRewardImprovesReturnAndKlOverRuns) {
  TaxiEvaluationOptions o;
  o.runs = 2;
  o.iterations = 60;
  o.eval_every = 20;
  o.seed = 7;
  auto r = EvaluateTaxiReward(nullptr, o);
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_EQ(r->iterations, (std::vector<int32_t>{0, 20, 40, 60}));
  EXPECT_EQ(r->seeds, (std::vector<uint64_t>{7, 8}));
  const MetricCurves* ret = r->Find("return");
  const MetricCurves* kl = r->Find("kl");
  ASSERT_NE(ret, nullptr);
  ASSERT_NE(kl, nullptr);
  ASSERT_EQ(ret->runs.size(), 2u);
  const double uniform = *r->Reference("uniform_return");
  const double expert = *r->Reference("expert_return");
  std::cout << "uniform " << uniform << " expert " << expert << " return mean "
            << ret->summary.mean.transpose() << " kl " << kl->summary.mean.transpose() << "\n";
  // Iteration 0 is theta = 0, the uniform policy, in every run.
  EXPECT_NEAR(ret->runs[0](0), uniform, 1e-9 * std::abs(uniform));
  EXPECT_NEAR(ret->runs[1](0), uniform, 1e-9 * std::abs(uniform));
  EXPECT_GT(ret->summary.mean(3), ret->summary.mean(0) + 50.0);
  EXPECT_LT(kl->summary.mean(3), kl->summary.mean(0));
  EXPECT_LE(ret->summary.lower(3), ret->summary.mean(3));
  EXPECT_GE(ret->summary.upper(3), ret->summary.mean(3));
}

TEST(EvaluateTaxi, ValueIterationOnTrueRewardReachesTheOptimum) {
  TaxiEvaluationOptions o;
  o.learner = FiniteLearner::kValueIteration;
  o.runs = 5;  // forced to 1: deterministic
  o.iterations = 30;
  o.eval_every = 5;
  auto r = EvaluateTaxiReward(nullptr, o);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->seeds.size(), 1u);
  const MetricCurves* ret = r->Find("return");
  const double optimal = *r->Reference("optimal_return");
  std::cout << "VI return " << ret->summary.mean.transpose() << " optimal " << optimal << "\n";
  // The Taxi's longest optimal episode is < 30 steps, so 30 sweeps suffice.
  EXPECT_NEAR(ret->summary.mean(ret->summary.mean.size() - 1), optimal, 1e-9 * std::abs(optimal));
  EXPECT_NEAR(ret->summary.mean(0), *r->Reference("uniform_return"), 1e-9);
}

TEST(EvaluateTaxi, RejectsAWrongShapeNamingTheReward) {
  Matrix bad = Matrix::Zero(10, 6);
  TaxiEvaluationOptions o;
  o.runs = 1;
  o.iterations = 1;
  auto r = EvaluateTaxiReward(&bad, o);
  ASSERT_THAT(r.status(), StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(r.status().message(), HasSubstr("reward"));
  o.runs = 0;
  EXPECT_THAT(EvaluateTaxiReward(nullptr, o).status().message(), HasSubstr("runs"));
  EXPECT_THAT(ParseFiniteLearner("sarsa").status(), StatusIs(absl::StatusCode::kInvalidArgument));
}

TEST(EvaluateTaxi, PolicyEvaluationOfTheUniformPolicyMatchesTheReference) {
  TaxiEvaluationOptions o;
  auto r = EvaluateTaxiPolicy(Matrix::Constant(taxi::kNumStates, taxi::kNumActions, 1.0 / 6), o);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_NEAR(r->Find("return")->summary.mean(0), *r->Reference("uniform_return"), 1e-12);
}

TEST(EvaluateLqg, TrueRewardGainApproachesOptimum) {
  LqgEvaluationOptions o;
  o.runs = 2;
  o.learner.iterations = 300;
  o.record_every = 100;
  auto r = EvaluateLqgReward(lqg::Spec1D(), LqgTrueReward(lqg::Spec1D()), o);
  ASSERT_TRUE(r.ok()) << r.status();
  const MetricCurves* k = r->Find("k");
  const MetricCurves* err = r->Find("gain_error");
  std::cout << "LQG k " << k->summary.mean.transpose() << " err "
            << err->summary.mean.transpose() << "\n";
  EXPECT_NEAR(k->summary.mean(0), -0.2, 1e-12);
  EXPECT_NEAR(*r->Reference("optimal_gain"), -0.61525, 1e-4);
  EXPECT_LT(err->summary.mean(3), 0.5 * err->summary.mean(0));
}

TEST(EvaluateLqg, KnnWrapperOfTheSampledTrueRewardBehavesLikeTheTrueReward) {
  // A kNN model whose support values are the true reward on a dense grid
  // evaluates (nearly) the true reward; the wrapper must pass it through.
  const lqg::LqgSpec spec = lqg::Spec1D();
  const int n = 41;
  Matrix s(n * n, 1), a(n * n, 1);
  Vector v(n * n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      s(i * n + j, 0) = -10 + 0.5 * i;
      a(i * n + j, 0) = -8 + 0.4 * j;
      v(i * n + j) = -0.9 * s(i * n + j, 0) * s(i * n + j, 0) - 0.9 * a(i * n + j, 0) * a(i * n + j, 0);
    }
  KnnRewardOptions ko;
  ko.num_neighbors = 1;
  auto model = KnnRewardModel::Create(s, a, v, ko);
  ASSERT_TRUE(model.ok());
  BatchReward r = KnnBatchReward(*model);
  Matrix qs(1, 1), qa(1, 1);
  qs << 1.0;
  qa << -0.4;
  auto out = r(qs, qa);
  ASSERT_TRUE(out.ok());
  EXPECT_NEAR((*out)(0), -0.9 - 0.9 * 0.16, 1e-12);
  Matrix bad(1, 2);
  bad << 1, 2;
  EXPECT_THAT(r(bad, qa).status(), StatusIs(absl::StatusCode::kInvalidArgument));
  auto t = KnnTransitionReward(*model);
  const Matrix inside = (Matrix(1, 2) << 0.0, 0.0).finished();  // a non-terminal (p, v)
  auto out2 = t(qs, qa, inside);
  ASSERT_TRUE(out2.ok());
  EXPECT_DOUBLE_EQ((*out2)(0), (*out)(0));
  EXPECT_THAT(t(qs, qa, qs).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("next_states")));
}

// Issue 23: the Car transition reward tells the goal (the absorbing state of
// the expert's episodes) from the other terminal states by the next state.
TEST(KnnTransitionReward, CarGoalIsTheAbsorbingStateOtherTerminalsAreOutside) {
  auto model = KnnRewardModel::Create((Matrix(1, 2) << 0.0, 0.0).finished(),
                                      (Matrix(1, 1) << 4.0).finished(),
                                      (Vector(1) << 0.5).finished());
  ASSERT_TRUE(model.ok());
  auto with = model->WithTerminal(KnnTerminalRewards{
      .continuing_offset = -2.0, .absorbing_constant = 0.0, .other_terminal_constant = -38.0});
  ASSERT_TRUE(with.ok());
  const Matrix s = Matrix::Zero(4, 2);
  const Matrix a = Matrix::Constant(4, 1, 4.0);
  // Continues; enters the +1 region (p > 1, |v| <= 3); off the left edge;
  // too fast.
  const Matrix next = (Matrix(4, 2) << 0.5, 1.0, 1.01, 2.0, -1.01, 0.0, 0.5, 3.5).finished();
  auto r = KnnTransitionReward(*with)(s, a, next);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_DOUBLE_EQ((*r)(0), 0.5 - 2.0);
  EXPECT_DOUBLE_EQ((*r)(1), 0.5 - 2.0);
  EXPECT_DOUBLE_EQ((*r)(2), 0.5 - 2.0 - 38.0);
  EXPECT_DOUBLE_EQ((*r)(3), 0.5 - 2.0 - 38.0);
  // A model without terminal rewards: R(s, a) whatever the end.
  r = KnnTransitionReward(*model)(s, a, next);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(*r, Vector::Constant(4, 0.5));
}

TEST(EvaluateCar, TrueRewardFqiCurvesHaveOnePointPerIteration) {
  CarEvaluationOptions o;
  o.runs = 2;
  o.fqi.num_random_episodes = 150;
  o.fqi.fqi.iterations = 4;
  o.fqi.fqi.trees.num_trees = 10;
  auto r = EvaluateCarReward(car_on_hill::CarOnHillSpec{}, car_on_hill::TrueRewardFunction(), o);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->curves.iterations, (std::vector<int32_t>{1, 2, 3, 4}));
  EXPECT_EQ(r->trajectories.size(), 2u);
  const MetricCurves* ret = r->curves.Find("return");
  std::cout << "Car return " << ret->summary.mean.transpose() << "\n";
  for (int i = 0; i < 4; ++i) {
    EXPECT_GE(ret->summary.mean(i), -1.0);
    EXPECT_LE(ret->summary.mean(i), 1.0);
  }
  EXPECT_EQ(r->curves.seeds, (std::vector<uint64_t>{1, 2}));
}

}  // namespace
}  // namespace crirl::eval
