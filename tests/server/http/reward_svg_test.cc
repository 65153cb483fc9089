// server/http/reward_svg: the web view's reward picture draws a result's
// bootstrap intervals as `crirl plot` does (issue 25).
#include "server/http/reward_svg.h"

#include <string>
#include <tuple>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace crirl::http {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

// A 501 x 6 Taxi table whose state 0 prefers action 0 (1.0) over action 1
// (0.9); every other state ties (unvisited).
Matrix TaxiTable() {
  Matrix t = Matrix::Zero(501, 6);
  t(0, 0) = 1.0;
  t(0, 1) = 0.9;
  return t;
}

TEST(RewardSvg, TaxiCellsTheIntervalsDoNotSettleAreHatched) {
  v1::ResultHeader header;
  header.set_num_states(501);
  header.set_num_actions(6);
  const Matrix table = TaxiTable();
  absl::StatusOr<std::string> plain = RewardSvg(header, table, RewardSvgRequest());
  ASSERT_TRUE(plain.ok()) << plain.status();
  EXPECT_THAT(*plain, Not(HasSubstr("hatched")));

  // Action 1's interval reaches above the greedy pair's lower end: state 0's
  // greedy action is not settled. The intervals are in reward units; the
  // table is the reward shifted by the completion's 0.5.
  header.mutable_diagnostics()->set_summary_json(R"({"completion": {"shift": 0.5}})");
  v1::BootstrapResult* b = header.mutable_bootstrap();
  b->set_replicates(10);
  b->set_level(0.9);
  for (const auto& [action, lower, upper] :
       {std::tuple{0, 1.0, 1.7}, std::tuple{1, 1.2, 1.45}}) {
    v1::BootstrapInterval* p = b->add_pairs();
    p->set_state(0);
    p->set_action(action);
    p->set_lower(lower);
    p->set_upper(upper);
    p->set_visited(1.0);
  }
  absl::StatusOr<std::string> hatched = RewardSvg(header, table, RewardSvgRequest());
  ASSERT_TRUE(hatched.ok()) << hatched.status();
  EXPECT_THAT(*hatched, HasSubstr("hatched"));
  EXPECT_NE(*hatched, *plain);

  // Settled: action 1's interval stays below the greedy pair's lower end.
  b->mutable_pairs(1)->set_upper(1.3);
  b->mutable_pairs(0)->set_lower(1.4);
  absl::StatusOr<std::string> settled = RewardSvg(header, table, RewardSvgRequest());
  ASSERT_TRUE(settled.ok()) << settled.status();
  EXPECT_NE(*settled, *hatched);
}

TEST(RewardSvg, IntervalWidthNeedsAContinuousResultWithIntervals) {
  v1::ResultHeader header;
  RewardSvgRequest request;
  request.interval_width = true;
  absl::StatusOr<std::string> finite = RewardSvg(header, TaxiTable(), request);
  EXPECT_EQ(finite.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(finite.status().message()), HasSubstr("width: "));

  v1::ContinuousRewardModel* m = header.mutable_continuous_model();
  m->set_state_dim(1);
  m->set_action_dim(1);
  for (int i = 0; i < 4; ++i) {
    m->add_support_states(0.1 * i);
    m->add_support_actions(-0.1 * i);
    m->add_values(1.0 - 0.2 * i);
  }
  absl::StatusOr<std::string> none = RewardSvg(header, Matrix(), request);
  EXPECT_EQ(none.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(none.status().message()),
              HasSubstr("width: the job's result has no bootstrap intervals"));
}

}  // namespace
}  // namespace crirl::http
