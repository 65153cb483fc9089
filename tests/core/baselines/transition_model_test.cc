// EstimateTransitionModel (thesis eq. 5.2): exact counts on a hand-made
// dataset, the unvisited-pair rules, and convergence to the true gridworld
// model as every pair is sampled more often.
#include "core/baselines/transition_model.h"

#include <cmath>
#include <cstdint>
#include <iostream>
#include <vector>

#include "absl/status/status.h"
#include "core/finite/finite_mdp.h"
#include "gtest/gtest.h"
#include "tests/core/baselines/gridworld.h"
#include "tests/support/status_matchers.h"

namespace crirl {
namespace {

using ::crirl::testutil::StatusIs;

Episode MakeEpisode(std::vector<std::pair<int32_t, int32_t>> pairs, bool terminated) {
  Episode e;
  for (auto [s, a] : pairs) e.steps.push_back({s, a});
  e.terminated = terminated;
  return e;
}

// Dense P(s'|s, a) row.
Vector DenseRow(const FiniteMdp& mdp, int32_t s, int32_t a) {
  Vector row = Vector::Zero(mdp.num_states);
  for (const auto& [sp, p] : mdp.transitions[static_cast<size_t>(s) * mdp.num_actions + a])
    row(sp) += p;
  return row;
}

TEST(TransitionModel, CountsConsecutiveStepsTerminalAndTruncatedEnds) {
  FiniteDataset data;
  data.num_states = 4;
  data.num_actions = 2;
  data.gamma = 0.9;
  data.episodes.push_back(MakeEpisode({{0, 0}, {1, 1}}, /*terminated=*/true));
  data.episodes.push_back(MakeEpisode({{0, 0}, {2, 0}}, /*terminated=*/false));
  data.episodes.push_back(MakeEpisode({{2, 1}, {2, 1}, {0, 0}, {1, 1}}, true));
  TransitionModelOptions options;
  options.absorbing_state = 3;
  auto model = EstimateTransitionModel(data, 4, 2, options);
  ASSERT_TRUE(model.ok()) << model.status();
  const FiniteMdp& mdp = model->mdp;
  // (0, 0) -> 1 twice, -> 2 once.
  EXPECT_NEAR(DenseRow(mdp, 0, 0)(1), 2.0 / 3.0, 1e-15);
  EXPECT_NEAR(DenseRow(mdp, 0, 0)(2), 1.0 / 3.0, 1e-15);
  EXPECT_EQ(DenseRow(mdp, 1, 1)(3), 1.0);  // terminal step -> absorbing
  EXPECT_EQ(DenseRow(mdp, 2, 1)(2), 0.5);
  EXPECT_EQ(DenseRow(mdp, 2, 1)(0), 0.5);
  EXPECT_EQ(DenseRow(mdp, 2, 0)(2), 1.0);  // only a truncated last step: self-loop
  EXPECT_EQ(DenseRow(mdp, 1, 0)(1), 1.0);  // never visited: self-loop
  EXPECT_EQ(DenseRow(mdp, 3, 0)(3), 1.0);  // absorbing
  EXPECT_NEAR(mdp.initial(0), 2.0 / 3.0, 1e-15);
  EXPECT_NEAR(mdp.initial(2), 1.0 / 3.0, 1e-15);
  EXPECT_EQ(mdp.gamma, 0.9);
  EXPECT_EQ(mdp.absorbing_state, 3);
  EXPECT_EQ(model->counts(0, 0), 3.0);
  EXPECT_EQ(model->counts(2, 0), 0.0);
  const TransitionModelSummary& s = model->summary;
  EXPECT_EQ(s.counted_transitions, 7);
  EXPECT_EQ(s.terminal_transitions, 2);
  EXPECT_EQ(s.unknown_successors, 1);
  EXPECT_EQ(s.modelled_pairs, 3);
  EXPECT_EQ(s.unmodelled_pairs, 3);  // (0, 1), (1, 0), (2, 0); the absorbing row is not counted
  EXPECT_EQ(s.initial_states, 2);

  options.unvisited = UnvisitedTransition::kAbsorbing;
  auto absorbing = EstimateTransitionModel(data, 4, 2, options);
  ASSERT_TRUE(absorbing.ok()) << absorbing.status();
  EXPECT_EQ(DenseRow(absorbing->mdp, 2, 0)(3), 1.0);
  EXPECT_EQ(DenseRow(absorbing->mdp, 0, 1)(3), 1.0);
}

TEST(TransitionModel, RejectsTerminatedEpisodesWithoutAbsorbingState) {
  FiniteDataset data;
  data.num_states = 3;
  data.num_actions = 1;
  data.episodes.push_back(MakeEpisode({{0, 0}, {1, 0}}, true));
  auto model = EstimateTransitionModel(data, 3, 1, {});
  EXPECT_THAT(model.status(), StatusIs(absl::StatusCode::kInvalidArgument));
  TransitionModelOptions bad;
  bad.unvisited = UnvisitedTransition::kAbsorbing;  // needs an absorbing state
  EXPECT_EQ(EstimateTransitionModel(data, 3, 1, bad).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(EstimateTransitionModel(data, 1, 1, {}).status().code(),
            absl::StatusCode::kInvalidArgument);  // state 1 does not fit
}

TEST(TransitionModel, ConvergesToTrueGridworldModelWithData) {
  const FiniteMdp mdp = gridworld::Make();
  const Matrix uniform = Matrix::Constant(mdp.num_states, mdp.num_actions, 0.25);
  TransitionModelOptions options;
  options.absorbing_state = mdp.absorbing_state;
  std::vector<double> errors;
  for (int32_t episodes : {30, 300, 3000}) {
    SamplingOptions sampling;
    sampling.num_episodes = episodes;
    sampling.horizon = 50;
    sampling.seed = 11;
    auto data = SampleEpisodes(mdp, uniform, sampling);
    ASSERT_TRUE(data.ok()) << data.status();
    auto model = EstimateTransitionModel(*data, mdp.num_states, mdp.num_actions, options);
    ASSERT_TRUE(model.ok()) << model.status();
    double worst = 0.0;  // max over pairs of the L1 row error
    for (int32_t s = 0; s < mdp.num_states; ++s)
      for (int32_t a = 0; a < mdp.num_actions; ++a)
        worst = std::max(worst, (DenseRow(model->mdp, s, a) - DenseRow(mdp, s, a)).lpNorm<1>());
    std::cout << episodes << " episodes: " << model->summary.counted_transitions
              << " transitions, " << model->summary.unmodelled_pairs
              << " unmodelled pairs, max L1 row error " << worst << "\n";
    if (episodes == 3000) {
      EXPECT_EQ(model->summary.unmodelled_pairs, 0);  // the absorbing row is not counted
      EXPECT_LT((model->mdp.initial - mdp.initial).cwiseAbs().maxCoeff(), 0.02);
    }
    errors.push_back(worst);
  }
  // Measured (seed 11): 0.733, 0.192, 0.050: roughly 1 / sqrt(visits).
  EXPECT_GT(errors[0], errors[1]);
  EXPECT_GT(errors[1], errors[2]);
  EXPECT_LT(errors[2], 0.1);
}

}  // namespace
}  // namespace crirl
