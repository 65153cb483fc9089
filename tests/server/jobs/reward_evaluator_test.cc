// RewardEvaluator: finite table lookups and the continuous kNN model on
// stored results of real CR-IRL runs (Taxi, 1D LQG), every error naming the
// field, and the model cache (same values from a cached model; at most
// cache_size models kept).
#include "server/jobs/reward_evaluator.h"

#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "core/continuous/continuous_crirl.h"
#include "core/crirl.h"
#include "core/envs/lqg.h"
#include "core/envs/taxi.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "proto/convert/dataset.h"
#include "proto/convert/job_spec.h"
#include "proto/convert/stored_result.h"
#include "tests/support/expert_data.h"
#include "tests/support/status_matchers.h"
#include "tests/support/taxi_fixture.h"

namespace crirl::jobs {
namespace {

using ::crirl::testutil::StatusIs;
using ::testing::HasSubstr;

// A job solved once per process: the core's result and the stored result
// built from it.
template <typename Result>
struct Solved {
  Result result;
  v1::store::StoredResult stored;
};
using SolvedTaxi = Solved<CrIrlResult>;
using SolvedLqg = Solved<ContinuousCrIrlResult>;

const SolvedTaxi& Taxi() {
  static const SolvedTaxi* solved = [] {
    auto* s = new SolvedTaxi();
    const testutil::BuiltDataset built = testutil::BuildContent(
        testutil::TaxiHeader(), testutil::ToChunks(testutil::SampleTaxi(100, 2718), true,
                                                   testutil::Chunking::kOneChunk));
    auto dataset = convert::ToFiniteDataset(built.content);
    EXPECT_TRUE(dataset.ok()) << dataset.status();
    auto options = convert::ToFiniteOptions(v1::JobSpec(), built.content.header());
    EXPECT_TRUE(options.ok()) << options.status();
    const Matrix features = convert::StateFeatures(built.content.header().finite());
    auto result = SolveFinite(*dataset, &features, *options);
    EXPECT_TRUE(result.ok()) << result.status();
    s->result = *std::move(result);
    s->stored = convert::ToStoredResult("job-taxi", s->result);
    return s;
  }();
  return *solved;
}

const SolvedLqg& Lqg() {
  static const SolvedLqg* solved = [] {
    auto* s = new SolvedLqg();
    const Matrix sigma = Matrix::Constant(1, 1, 1.0);
    auto data = testutil::SampleLqgExpert(lqg::Spec1D(), 1.0, /*num_episodes=*/8, /*seed=*/11);
    EXPECT_TRUE(data.ok()) << data.status();
    ContinuousCrIrlOptions o;
    o.covariance = sigma;
    auto result = SolveContinuous(*data, o);
    EXPECT_TRUE(result.ok()) << result.status();
    s->result = *std::move(result);
    s->stored = convert::ToStoredResult("job-lqg", s->result);
    return s;
  }();
  return *solved;
}

v1::EvaluateRewardRequest ContinuousQuery(const std::vector<std::pair<double, double>>& points) {
  v1::EvaluateRewardRequest r;
  for (const auto& [s, a] : points) {
    r.add_query_states(s);
    r.add_query_actions(a);
  }
  return r;
}

TEST(RewardEvaluator, LooksUpTheFiniteTable) {
  const SolvedTaxi& s = Taxi();
  RewardEvaluator evaluator;
  v1::EvaluateRewardRequest req;
  const std::vector<std::pair<int32_t, int32_t>> queries = {{0, 0}, {17, 3}, {500, 5}, {250, 4}};
  for (const auto& [st, a] : queries) {
    req.add_states(st);
    req.add_actions(a);
  }
  auto r = evaluator.Evaluate("job-taxi", s.stored, req);
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_EQ(r->size(), 4);
  const Matrix& table = *s.result.table;
  EXPECT_EQ((*r)(0), table(0, 0));
  EXPECT_EQ((*r)(1), table(17, 3));
  EXPECT_EQ((*r)(2), 0.0);
  EXPECT_EQ((*r)(3), table(250, 4));
  auto empty = evaluator.Evaluate("job-taxi", s.stored, v1::EvaluateRewardRequest());
  ASSERT_TRUE(empty.ok());
  EXPECT_EQ(empty->size(), 0);
}

TEST(RewardEvaluator, FiniteErrorsNameTheField) {
  const SolvedTaxi& s = Taxi();
  RewardEvaluator evaluator;
  v1::EvaluateRewardRequest req;
  req.add_states(0);
  req.add_states(501);
  req.add_actions(0);
  req.add_actions(0);
  EXPECT_THAT(evaluator.Evaluate("job-taxi", s.stored, req),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       "states[1]: 501 is out of range [0, 501)"));
  req.set_states(1, 3);
  req.set_actions(0, -1);
  EXPECT_THAT(evaluator.Evaluate("job-taxi", s.stored, req),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("actions[0]")));
  req.add_actions(1);
  EXPECT_THAT(evaluator.Evaluate("job-taxi", s.stored, req),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("actions: 3 values")));
  EXPECT_THAT(evaluator.Evaluate("job-taxi", s.stored, ContinuousQuery({{0.5, 0.1}})),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("query_states: job job-taxi has a finite reward table")));
  v1::EvaluateRewardRequest ok;
  ok.add_states(0);
  ok.add_actions(0);
  EXPECT_THAT(evaluator.Evaluate("job-x", v1::store::StoredResult(), ok),
              StatusIs(absl::StatusCode::kFailedPrecondition));
}

TEST(RewardEvaluator, ContinuousMatchesTheCoreModelAndTheCacheKeepsIt) {
  const SolvedLqg& s = Lqg();
  ASSERT_TRUE(s.result.model.has_value());
  RewardEvaluator evaluator(/*cache_size=*/1);
  const std::vector<std::pair<double, double>> points = {{0.0, 0.0}, {0.5, -0.2}, {-1.0, 0.7}};
  Matrix states(3, 1), actions(3, 1);
  for (int i = 0; i < 3; ++i) {
    states(i, 0) = points[i].first;
    actions(i, 0) = points[i].second;
  }
  auto expected = s.result.model->Evaluate(states, actions);
  ASSERT_TRUE(expected.ok()) << expected.status();
  for (int round = 0; round < 2; ++round) {  // built, then cached
    auto got = evaluator.Evaluate("job-lqg", s.stored, ContinuousQuery(points));
    ASSERT_TRUE(got.ok()) << got.status();
    ASSERT_EQ(got->size(), 3);
    for (int i = 0; i < 3; ++i) EXPECT_DOUBLE_EQ((*got)(i), (*expected)(i)) << i;
  }
  // Another job evicts the first (cache_size 1); both still answer right.
  auto other = evaluator.Evaluate("job-lqg-2", s.stored, ContinuousQuery(points));
  ASSERT_TRUE(other.ok());
  auto again = evaluator.Evaluate("job-lqg", s.stored, ContinuousQuery(points));
  ASSERT_TRUE(again.ok());
  EXPECT_DOUBLE_EQ((*again)(1), (*expected)(1));
}

TEST(RewardEvaluator, ContinuousErrorsNameTheField) {
  const SolvedLqg& s = Lqg();
  RewardEvaluator evaluator;
  v1::EvaluateRewardRequest finite;
  finite.add_states(0);
  finite.add_actions(0);
  EXPECT_THAT(evaluator.Evaluate("job-lqg", s.stored, finite),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("states: job job-lqg has a continuous reward")));
  v1::EvaluateRewardRequest both = ContinuousQuery({{0.0, 0.0}});
  both.add_states(0);
  EXPECT_THAT(evaluator.Evaluate("job-lqg", s.stored, both),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("not both")));
  v1::EvaluateRewardRequest short_actions = ContinuousQuery({{0.0, 0.0}, {1.0, 1.0}});
  short_actions.mutable_query_actions()->RemoveLast();
  EXPECT_THAT(evaluator.Evaluate("job-lqg", s.stored, short_actions),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("query_actions: 1 values, expected 2 x 1")));
  v1::store::StoredResult broken = s.stored;
  broken.mutable_header()->mutable_continuous_model()->mutable_values()->RemoveLast();
  EXPECT_THAT(evaluator.Evaluate("job-broken", broken, ContinuousQuery({{0.0, 0.0}})),
              StatusIs(absl::StatusCode::kDataLoss));
}

// A stored LQG result with terminal rewards (an LQG episode never
// terminates, so they are set by hand, as a Car on the Hill solve sets them).
v1::store::StoredResult WithTerminalRewards(v1::store::StoredResult stored) {
  v1::TerminalRewards* t =
      stored.mutable_header()->mutable_continuous_model()->mutable_terminal();
  t->set_continuing_offset(0.25);
  t->set_absorbing_constant(3.5);
  t->set_absorbing_replaces_pair_reward(false);
  t->set_other_terminal_constant(-2.0);
  return stored;
}

TEST(RewardEvaluator, QueryEndsGiveTheTransitionRewardsOfTheLocalModel) {
  const SolvedLqg& s = Lqg();
  ASSERT_TRUE(s.result.model.has_value());
  const v1::store::StoredResult stored = WithTerminalRewards(s.stored);
  const std::vector<std::pair<double, double>> points = {
      {0.0, 0.0}, {0.5, -0.2}, {-1.0, 0.7}, {2.0, -1.0}};
  const std::vector<TransitionEnd> ends = {TransitionEnd::kContinues, TransitionEnd::kAbsorbing,
                                           TransitionEnd::kOtherTerminal,
                                           TransitionEnd::kAbsorbing};
  Matrix states(4, 1), actions(4, 1);
  for (int i = 0; i < 4; ++i) {
    states(i, 0) = points[i].first;
    actions(i, 0) = points[i].second;
  }
  // The local model (what `crirl reward eval --model` evaluates) with the
  // same terminal rewards.
  auto local = s.result.model->WithTerminal(KnnTerminalRewards{
      .continuing_offset = 0.25, .absorbing_constant = 3.5, .other_terminal_constant = -2.0});
  ASSERT_TRUE(local.ok()) << local.status();
  auto expected = local->EvaluateTransitions(states, actions, ends);
  ASSERT_TRUE(expected.ok()) << expected.status();
  auto plain = s.result.model->Evaluate(states, actions);
  ASSERT_TRUE(plain.ok());
  RewardEvaluator evaluator;
  v1::EvaluateRewardRequest req = ContinuousQuery(points);
  for (TransitionEnd e : ends) req.add_query_ends(static_cast<v1::TransitionEnd>(e));
  auto got = evaluator.Evaluate("job-lqg-terminal", stored, req);
  ASSERT_TRUE(got.ok()) << got.status();
  ASSERT_EQ(got->size(), 4);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR((*got)(i), (*expected)(i), 1e-12) << i;
  // The ends change the answer as the terminal rewards say.
  EXPECT_NEAR((*got)(0), (*plain)(0) + 0.25, 1e-12);
  EXPECT_NEAR((*got)(1), (*plain)(1) + 0.25 + 3.5, 1e-12);
  EXPECT_NEAR((*got)(2), (*plain)(2) + 0.25 - 2.0, 1e-12);
  // Without query_ends every transition continues: the plain R(s, a).
  auto no_ends = evaluator.Evaluate("job-lqg-terminal", stored, ContinuousQuery(points));
  ASSERT_TRUE(no_ends.ok()) << no_ends.status();
  for (int i = 0; i < 4; ++i) EXPECT_NEAR((*no_ends)(i), (*plain)(i), 1e-12) << i;
}

TEST(RewardEvaluator, QueryEndsErrorsNameTheField) {
  const SolvedLqg& s = Lqg();
  const v1::store::StoredResult stored = WithTerminalRewards(s.stored);
  RewardEvaluator evaluator;
  v1::EvaluateRewardRequest short_ends = ContinuousQuery({{0.0, 0.0}, {1.0, 1.0}});
  short_ends.add_query_ends(v1::TRANSITION_END_ABSORBING);
  EXPECT_THAT(evaluator.Evaluate("job-lqg", stored, short_ends),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       "query_ends: 1 values, expected 0 or 2 (one per query point)"));
  v1::EvaluateRewardRequest bad = ContinuousQuery({{0.0, 0.0}, {1.0, 1.0}});
  bad.add_query_ends(v1::TRANSITION_END_CONTINUES);
  bad.add_query_ends(static_cast<v1::TransitionEnd>(3));
  EXPECT_THAT(evaluator.Evaluate("job-lqg", stored, bad),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("query_ends[1]: 3 is out of "
                                                                     "range [0, 3)")));
  bad.set_query_ends(1, static_cast<v1::TransitionEnd>(-1));
  EXPECT_THAT(evaluator.Evaluate("job-lqg", stored, bad),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("query_ends[1]: -1")));
  // A finite job has no transitions to end.
  v1::EvaluateRewardRequest finite;
  finite.add_states(0);
  finite.add_actions(0);
  finite.add_query_ends(v1::TRANSITION_END_ABSORBING);
  EXPECT_THAT(evaluator.Evaluate("job-taxi", Taxi().stored, finite),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("query_ends: ")));
}

// Bootstrap intervals (issue 25): a result without them has none; with them,
// a finite query gets its pair's interval (NaN outside D) and a continuous one
// the extension of the support ends, which contains the point value whenever
// every support value lies inside its interval (here: [r - 0.1, r + 0.2]).
TEST(RewardEvaluatorIntervals, FromTheStoredBootstrap) {
  RewardEvaluator evaluator;
  const SolvedTaxi& taxi = Taxi();
  v1::EvaluateRewardRequest finite;
  finite.add_states(taxi.result.pair_state[0]);
  finite.add_actions(taxi.result.pair_action[0]);
  finite.add_states(taxi.result.pair_state[1]);
  finite.add_actions(taxi.result.pair_action[1]);
  auto none = evaluator.EvaluateInterval("job-taxi", taxi.stored, finite);
  ASSERT_TRUE(none.ok()) << none.status();
  EXPECT_FALSE(none->has_value());

  BootstrapIntervals b;
  b.replicates = 10;
  const Eigen::Index n = taxi.result.reward.size();
  b.lower = taxi.result.reward.array() - 0.1;
  b.upper = taxi.result.reward.array() + 0.2;
  b.visited = Vector::Ones(n);
  v1::store::StoredResult with = taxi.stored;
  *with.mutable_header()->mutable_bootstrap() =
      convert::ToBootstrapProto(b, &taxi.result.pair_state, &taxi.result.pair_action);
  // A pair outside D: the absorbing state's.
  finite.add_states(taxi::kAbsorbingState);
  finite.add_actions(0);
  auto some = evaluator.EvaluateInterval("job-taxi-b", with, finite);
  ASSERT_TRUE(some.ok()) << some.status();
  ASSERT_TRUE(some->has_value());
  EXPECT_EQ((*some)->lower(0), b.lower(0));
  EXPECT_EQ((*some)->upper(1), b.upper(1));
  EXPECT_TRUE(std::isnan((*some)->lower(2)));

  const SolvedLqg& lqg = Lqg();
  BootstrapIntervals c;
  c.lower = lqg.result.reward.array() - 0.1;
  c.upper = lqg.result.reward.array() + 0.2;
  c.visited = Vector::Ones(lqg.result.reward.size());
  v1::store::StoredResult cont = lqg.stored;
  *cont.mutable_header()->mutable_bootstrap() = convert::ToBootstrapProto(c, nullptr, nullptr);
  const v1::EvaluateRewardRequest q = ContinuousQuery({{0.5, -0.3}, {-1.0, 1.0}, {2.0, 0.0}});
  auto point = evaluator.Evaluate("job-lqg-b", cont, q);
  ASSERT_TRUE(point.ok()) << point.status();
  auto interval = evaluator.EvaluateInterval("job-lqg-b", cont, q);
  ASSERT_TRUE(interval.ok()) << interval.status();
  ASSERT_TRUE(interval->has_value());
  for (int j = 0; j < 3; ++j) {
    EXPECT_NEAR((*interval)->lower(j), (*point)(j) - 0.1, 1e-12);
    EXPECT_NEAR((*interval)->upper(j), (*point)(j) + 0.2, 1e-12);
  }
  // Intervals that do not match the model's support are the store's fault.
  cont.mutable_header()->mutable_bootstrap()->mutable_lower()->RemoveLast();
  EXPECT_THAT(evaluator.EvaluateInterval("job-lqg-b", cont, q).status(),
              StatusIs(absl::StatusCode::kDataLoss, HasSubstr("bootstrap")));
}

}  // namespace
}  // namespace crirl::jobs
