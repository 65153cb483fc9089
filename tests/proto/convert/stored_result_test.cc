// proto/convert/stored_result: solver results -> the stored result, the
// stored kNN model -> core.
#include "proto/convert/stored_result.h"

#include <cmath>
#include <cstdint>
#include <functional>
#include <initializer_list>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "absl/status/status.h"
#include "core/crirl.h"
#include "core/envs/taxi.h"
#include "core/formats/result_json.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "proto/convert/dataset.h"
#include "proto/convert/job_spec.h"
#include "tests/proto/convert/convert_fixtures.h"
#include "tests/support/status_matchers.h"

namespace crirl::convert {
namespace {

// ------------------------------------------------------------ results

struct SolvedTaxi {
  CrIrlResult result;
  v1::store::StoredResult stored;
};

const SolvedTaxi& Solved() {
  static const SolvedTaxi* solved = [] {
    auto* s = new SolvedTaxi();
    const TaxiData& taxi = Taxi();
    const v1::store::DatasetContent content = Build(taxi.header, taxi.chunks, nullptr);
    auto dataset = ToFiniteDataset(content);
    EXPECT_TRUE(dataset.ok()) << dataset.status();
    auto options = ToFiniteOptions(v1::JobSpec(), content.header());
    EXPECT_TRUE(options.ok()) << options.status();
    const Matrix features = StateFeatures(content.header().finite());
    auto result = SolveFinite(*dataset, &features, *options);
    EXPECT_TRUE(result.ok()) << result.status();
    s->result = *std::move(result);
    s->stored = ToStoredResult("job-test", s->result);
    return s;
  }();
  return *solved;
}

TEST(ToStoredResult, FillsHeaderDiagnosticsAndTable) {
  const SolvedTaxi& s = Solved();
  const CrIrlSummary& sum = s.result.summary;
  const v1::ResultHeader& h = s.stored.header();
  EXPECT_EQ(h.job_id(), "job-test");
  EXPECT_EQ(h.num_states(), taxi::kNumStates);
  EXPECT_EQ(h.num_actions(), taxi::kNumActions);
  ASSERT_EQ(s.stored.table_size(), 501);
  for (const v1::FeatureRow& row : s.stored.table()) ASSERT_EQ(row.values_size(), 6);
  const Matrix& table = *s.result.table;
  EXPECT_EQ(s.stored.table(123).values(4), table(123, 4));
  EXPECT_EQ(s.stored.table(taxi::kAbsorbingState).values(0), 0.0);

  ASSERT_EQ(h.theta_size(), s.result.theta.size());
  EXPECT_EQ(h.theta(5), s.result.theta(5));
  ASSERT_EQ(h.visited_rewards_size(), sum.num_pairs);
  EXPECT_EQ(h.visited_rewards(0).state(), s.result.pair_state[0]);
  EXPECT_EQ(h.visited_rewards(0).action(), s.result.pair_action[0]);
  EXPECT_EQ(h.visited_rewards(0).reward(), s.result.reward(0));

  const v1::Diagnostics& d = h.diagnostics();
  EXPECT_EQ(d.num_pairs(), sum.num_pairs);
  EXPECT_EQ(d.policy_rank(), sum.eco_q.policy_rank);
  EXPECT_EQ(d.rank_bound(), sum.eco_q.rank_bound);
  EXPECT_EQ(d.eco_q_dimension(), sum.eco_q.dimension);
  EXPECT_EQ(d.eco_r_dimension(), sum.eco_r.dimension);
  EXPECT_EQ(d.singular_values_size(), sum.eco_q.singular_values.size());
  EXPECT_EQ(d.kept(), sum.selection.kept);
  EXPECT_EQ(d.flipped(), sum.selection.flipped);
  EXPECT_EQ(d.dropped(), sum.selection.dropped);
  EXPECT_EQ(d.hessian_trace(), sum.reward_hessian_trace);
  EXPECT_EQ(d.hessian_eigenvalues_size(), sum.reward_hessian_eigenvalues.size());
  EXPECT_EQ(d.first_order_residual(), sum.first_order_residual);
  EXPECT_EQ(d.gradient_estimate_norm(), sum.gradient_estimate_norm);
  EXPECT_EQ(d.seconds_size(), static_cast<int>(sum.seconds.size()));
  EXPECT_EQ(d.seconds().at("total"), sum.seconds.at("total"));
  EXPECT_EQ(d.summary_json(), formats::SummaryToJson(sum).dump());
  const nlohmann::json j = nlohmann::json::parse(d.summary_json());
  EXPECT_EQ(j["data"]["num_pairs"], sum.num_pairs);
}

// Issue 23: the terminal rewards travel in ContinuousRewardModel.terminal;
// a stored model without them (every result stored before) loads without.
TEST(ToKnnRewardModel, TerminalRewardsRoundTripThroughTheStoredResult) {
  ContinuousCrIrlResult result;
  result.theta = Vector::Zero(2);
  auto model = KnnRewardModel::Create((Matrix(2, 2) << 0, 0, 1, 1).finished(),
                                      (Matrix(2, 1) << -1, 1).finished(),
                                      (Vector(2) << 0.25, -0.5).finished());
  ASSERT_TRUE(model.ok());
  result.model = *model;
  v1::store::StoredResult plain = ToStoredResult("job", result);
  EXPECT_FALSE(plain.header().continuous_model().has_terminal());
  auto back = ToKnnRewardModel(plain.header().continuous_model());
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_FALSE(back->terminal().has_value());

  for (bool other : {false, true}) {
    KnnTerminalRewards t{.continuing_offset = -2.0,
                         .absorbing_constant = 0.75,
                         .absorbing_replaces_pair_reward = !other};
    if (other) t.other_terminal_constant = -38.0;
    result.model = *model->WithTerminal(t);
    const v1::store::StoredResult stored = ToStoredResult("job", result);
    ASSERT_TRUE(stored.header().continuous_model().has_terminal());
    back = ToKnnRewardModel(stored.header().continuous_model());
    ASSERT_TRUE(back.ok()) << back.status();
    ASSERT_TRUE(back->terminal().has_value());
    EXPECT_EQ(back->terminal()->continuing_offset, -2.0);
    EXPECT_EQ(back->terminal()->absorbing_constant, 0.75);
    EXPECT_EQ(back->terminal()->absorbing_replaces_pair_reward, !other);
    EXPECT_EQ(back->terminal()->other_terminal_constant, t.other_terminal_constant);
  }
}

}  // namespace
}  // namespace crirl::convert
