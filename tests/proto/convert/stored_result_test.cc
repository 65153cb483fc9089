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
#include "core/continuous/continuous_crirl.h"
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


TEST(ToStoredResult, HeldoutDiagnosticGoesIntoDiagnostics) {
  // Finite results have none.
  EXPECT_FALSE(Solved().stored.header().diagnostics().has_holdout());
  ContinuousCrIrlResult r;
  r.theta = Vector::Constant(2, -0.5);
  HoldoutDiagnostic h;
  h.folds = 3;
  h.in_sample_gradient = Vector::LinSpaced(2, 0.1, 0.2);
  h.heldout_gradient = Vector::LinSpaced(2, -0.3, 0.4);
  h.in_sample_hessian_eigenvalues = Vector::LinSpaced(2, -2.0, -1.0);
  h.heldout_hessian_eigenvalues = Vector::LinSpaced(2, -3.0, -0.5);
  h.heldout_negative_definite = true;
  h.heldout_step = Vector::LinSpaced(2, 0.01, -0.02);
  h.heldout_step_norm = std::hypot(0.01, 0.02);
  h.tolerance = 0.1;
  h.optimum_at_expert = true;
  h.verdict = "the reward's optimum is at the expert's policy on held-out data";
  r.summary.holdout = h;
  const v1::Diagnostics d = ToStoredResult("job-c", r).header().diagnostics();
  ASSERT_TRUE(d.has_holdout());
  const v1::HeldoutDiagnostic& p = d.holdout();
  EXPECT_EQ(p.folds(), 3);
  EXPECT_TRUE(p.available());
  ASSERT_EQ(p.heldout_gradient_size(), 2);
  EXPECT_EQ(p.heldout_gradient(0), -0.3);
  EXPECT_EQ(p.heldout_gradient(1), 0.4);
  ASSERT_EQ(p.in_sample_gradient_size(), 2);
  EXPECT_EQ(p.in_sample_gradient(1), 0.2);
  ASSERT_EQ(p.heldout_hessian_eigenvalues_size(), 2);
  EXPECT_EQ(p.heldout_hessian_eigenvalues(0), -3.0);
  EXPECT_EQ(p.in_sample_hessian_eigenvalues(1), -1.0);
  EXPECT_TRUE(p.heldout_negative_definite());
  ASSERT_EQ(p.heldout_step_size(), 2);
  EXPECT_EQ(p.heldout_step(1), -0.02);
  EXPECT_EQ(p.heldout_step_norm(), h.heldout_step_norm);
  EXPECT_EQ(p.tolerance(), 0.1);
  EXPECT_TRUE(p.optimum_at_expert());
  EXPECT_EQ(p.verdict(), h.verdict);
  // The summary JSON says the same.
  const nlohmann::json j = nlohmann::json::parse(d.summary_json());
  EXPECT_EQ(j["holdout"]["verdict"], p.verdict());

  // Unavailable: no vectors, an infinite step norm.
  HoldoutDiagnostic u;
  u.folds = 2;
  u.available = false;
  u.heldout_step_norm = std::numeric_limits<double>::infinity();
  u.verdict = "held-out diagnostic unavailable: 1 episodes are too few for 2 folds";
  r.summary.holdout = u;
  const v1::HeldoutDiagnostic q = ToStoredResult("job-c", r).header().diagnostics().holdout();
  EXPECT_FALSE(q.available());
  EXPECT_EQ(q.heldout_gradient_size(), 0);
  EXPECT_TRUE(std::isinf(q.heldout_step_norm()));
  EXPECT_FALSE(q.optimum_at_expert());
  EXPECT_EQ(q.verdict(), u.verdict);
}

}  // namespace
}  // namespace crirl::convert
