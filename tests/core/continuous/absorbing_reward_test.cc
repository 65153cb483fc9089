// The absorbing state in the continuous reward (issue 23): the terminal
// rewards of core/absorbing_reward.h and KnnRewardModel::EvaluateTransitions.
#include "core/continuous/absorbing_reward.h"

#include <cmath>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/status_matchers.h"

namespace crirl {
namespace {

using ::crirl::testutil::ExpectInvalid;

// Two 1D episodes of 2 and 3 steps; the first terminated (done = 1), the
// second truncated. Recovered rewards over the 5 samples: -1, 3 | 0, 1, 2.
ContinuousDataset TwoEpisodes(bool first_terminated, bool second_terminated, double gamma) {
  ContinuousDataset d;
  d.state_dim = 1;
  d.action_dim = 1;
  d.gamma = gamma;
  ContinuousEpisode a;
  a.states = (Matrix(2, 1) << 0.0, 1.0).finished();
  a.actions = (Matrix(2, 1) << 0.5, 0.5).finished();
  a.terminated = first_terminated;
  ContinuousEpisode b;
  b.states = (Matrix(3, 1) << 10.0, 11.0, 12.0).finished();
  b.actions = (Matrix(3, 1) << -0.5, -0.5, -0.5).finished();
  b.terminated = second_terminated;
  d.episodes = {a, b};
  return d;
}

KnnRewardModel Model(const ContinuousDataset& d, bool penalty) {
  KnnRewardOptions o;
  o.num_neighbors = 1;
  o.penalty.enabled = penalty;
  auto m = KnnRewardModel::Create(d.StackedStates(), d.StackedActions(),
                                  (Vector(5) << -1.0, 3.0, 0.0, 1.0, 2.0).finished(), o);
  EXPECT_TRUE(m.ok()) << m.status();
  return *m;
}

TEST(AbsorbingReward, RuleNamesRoundTripAndUnknownIsRejected) {
  for (AbsorbingRule r : {AbsorbingRule::kNone, AbsorbingRule::kAuthors, AbsorbingRule::kBest,
                          AbsorbingRule::kEcoR}) {
    auto parsed = ParseAbsorbingRule(AbsorbingRuleName(r));
    ASSERT_TRUE(parsed.ok());
    EXPECT_EQ(*parsed, r);
  }
  ExpectInvalid(ParseAbsorbingRule("goal"), "absorbing: unknown rule 'goal'");
}

TEST(AbsorbingReward, NoTerminatedEpisodeGivesNoTerminalRewards) {
  const ContinuousDataset d = TwoEpisodes(false, false, 0.95);
  for (AbsorbingRule r : {AbsorbingRule::kNone, AbsorbingRule::kAuthors, AbsorbingRule::kBest,
                          AbsorbingRule::kEcoR}) {
    auto t = AbsorbingTerminalRewards(Model(d, false), d, {.rule = r});
    ASSERT_TRUE(t.ok()) << t.status();
    EXPECT_FALSE(t->has_value()) << AbsorbingRuleName(r);
  }
}

TEST(AbsorbingReward, AuthorsRuleIsTheDiscountedWindowTimesTheScaledLastReward) {
  // Both episodes terminated: last steps 3 and 2, scaled over [-1, 3] to 1
  // and 0.75, mean 0.875; window sum_{t=20}^{99} 0.95^t.
  const ContinuousDataset d = TwoEpisodes(true, true, 0.95);
  auto t = AbsorbingTerminalRewards(Model(d, true), d, {.rule = AbsorbingRule::kAuthors});
  ASSERT_TRUE(t.ok()) << t.status();
  ASSERT_TRUE(t->has_value());
  double window = 0.0;
  for (int k = 20; k < 100; ++k) window += std::pow(0.95, k);
  EXPECT_NEAR((*t)->absorbing_constant, window * 0.875, 1e-12);
  EXPECT_TRUE((*t)->absorbing_replaces_pair_reward);
  EXPECT_EQ((*t)->continuing_offset, 0.0);
  EXPECT_FALSE((*t)->other_terminal_constant.has_value());
  // Only the terminated episode's last step counts: scaled 1.
  const ContinuousDataset one = TwoEpisodes(true, false, 0.95);
  t = AbsorbingTerminalRewards(Model(one, true), one, {.rule = AbsorbingRule::kAuthors});
  ASSERT_TRUE(t.ok() && t->has_value());
  EXPECT_NEAR((*t)->absorbing_constant, window, 1e-12);
}

TEST(AbsorbingReward, BestRuleTranslatesByTheUpperBoundAndPenalisesOtherTerminals) {
  const ContinuousDataset d = TwoEpisodes(true, false, 0.9);
  // Penalised model: values in [0, 1]; margin 0: r_abs = 1.
  auto t = AbsorbingTerminalRewards(Model(d, true), d,
                                    {.rule = AbsorbingRule::kBest, .margin = 0.0});
  ASSERT_TRUE(t.ok() && t->has_value()) << t.status();
  EXPECT_EQ((*t)->continuing_offset, -1.0);
  EXPECT_EQ((*t)->absorbing_constant, 0.0);
  EXPECT_FALSE((*t)->absorbing_replaces_pair_reward);
  EXPECT_NEAR(*(*t)->other_terminal_constant, 0.9 * (0.0 - 1.0) / 0.1, 1e-12);
  // Plain model: values in [-1, 3].
  t = AbsorbingTerminalRewards(Model(d, false), d,
                               {.rule = AbsorbingRule::kBest, .margin = 0.0});
  ASSERT_TRUE(t.ok() && t->has_value()) << t.status();
  EXPECT_EQ((*t)->continuing_offset, -3.0);
  EXPECT_NEAR(*(*t)->other_terminal_constant, 0.9 * (-1.0 - 3.0) / 0.1, 1e-12);
  // The default margin 1: r_abs = 3 + 1 x 4 = 7.
  t = AbsorbingTerminalRewards(Model(d, false), d, {.rule = AbsorbingRule::kBest});
  ASSERT_TRUE(t.ok() && t->has_value()) << t.status();
  EXPECT_EQ((*t)->continuing_offset, -7.0);
  EXPECT_EQ((*t)->absorbing_constant, 0.0);
  EXPECT_NEAR(*(*t)->other_terminal_constant, 0.9 * (-1.0 - 7.0) / 0.1, 1e-12);
}

TEST(AbsorbingReward, EcoRRuleMapsTheRecoveredZeroThroughTheModel) {
  const ContinuousDataset d = TwoEpisodes(true, false, 0.9);
  // Penalised, alpha 0.5: 0.5 x (0 - (-1)) / 4 + 0.5 = 0.625.
  auto t = AbsorbingTerminalRewards(Model(d, true), d, {.rule = AbsorbingRule::kEcoR});
  ASSERT_TRUE(t.ok() && t->has_value()) << t.status();
  EXPECT_DOUBLE_EQ((*t)->continuing_offset, -0.625);
  EXPECT_NEAR(*(*t)->other_terminal_constant, 0.9 * (0.0 - 0.625) / 0.1, 1e-12);
  // Plain: the raw 0.
  t = AbsorbingTerminalRewards(Model(d, false), d, {.rule = AbsorbingRule::kEcoR});
  ASSERT_TRUE(t.ok() && t->has_value());
  EXPECT_EQ((*t)->continuing_offset, 0.0);
  EXPECT_NEAR(*(*t)->other_terminal_constant, 0.9 * (-1.0 - 0.0) / 0.1, 1e-12);
}

TEST(AbsorbingReward, BadInputsAreRejectedNamingTheField) {
  const ContinuousDataset d = TwoEpisodes(true, false, 1.0);
  ExpectInvalid(AbsorbingTerminalRewards(Model(d, false), d, {.rule = AbsorbingRule::kBest}),
                "gamma < 1");
  // gamma = 1 is fine for the authors' window (horizon - first steps).
  auto t = AbsorbingTerminalRewards(Model(d, false), d, {.rule = AbsorbingRule::kAuthors});
  ASSERT_TRUE(t.ok() && t->has_value());
  EXPECT_DOUBLE_EQ((*t)->absorbing_constant, 80.0);
  ContinuousDataset shorter = d;
  shorter.episodes.pop_back();
  ExpectInvalid(AbsorbingTerminalRewards(Model(d, false), shorter, {}), "model: 5 support pairs");
  ExpectInvalid(AbsorbingTerminalRewards(Model(d, false), d, {.authors_first_step = -1}),
                "absorbing.authors_first_step");
  ExpectInvalid(
      AbsorbingTerminalRewards(Model(d, false), d,
                               {.authors_first_step = 30, .authors_horizon = 20}),
      "absorbing.authors_horizon");
  ExpectInvalid(AbsorbingTerminalRewards(Model(d, false), d, {.margin = -0.5}),
                "absorbing.margin");
}

TEST(KnnRewardModelTerminal, EvaluateTransitionsAppliesTheTerminalRewardsByEnd) {
  const ContinuousDataset d = TwoEpisodes(true, false, 0.9);
  const KnnRewardModel plain = Model(d, false);
  const Matrix s = (Matrix(3, 1) << 1.0, 1.0, 1.0).finished();
  const Matrix a = (Matrix(3, 1) << 0.5, 0.5, 0.5).finished();
  const std::vector<TransitionEnd> ends = {TransitionEnd::kContinues, TransitionEnd::kAbsorbing,
                                           TransitionEnd::kOtherTerminal};
  // Without terminal rewards every end is R(s, a) (= 3, the nearest sample).
  auto r = plain.EvaluateTransitions(s, a, ends);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(*r, Vector::Constant(3, 3.0));

  KnnTerminalRewards t{.continuing_offset = -3.0,
                       .absorbing_constant = 0.5,
                       .other_terminal_constant = -40.0};
  auto with = plain.WithTerminal(t);
  ASSERT_TRUE(with.ok());
  EXPECT_FALSE(plain.terminal().has_value());  // a copy: the original is unchanged
  r = with->EvaluateTransitions(s, a, ends);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_DOUBLE_EQ((*r)(0), 0.0);
  EXPECT_DOUBLE_EQ((*r)(1), 0.5);
  EXPECT_DOUBLE_EQ((*r)(2), -40.0);
  // Evaluate itself is the plain R(s, a).
  EXPECT_EQ(*with->Evaluate(s, a), Vector::Constant(3, 3.0));

  t.absorbing_replaces_pair_reward = true;
  t.other_terminal_constant.reset();
  with = plain.WithTerminal(t);
  r = with->EvaluateTransitions(s, a, ends);
  ASSERT_TRUE(r.ok());
  EXPECT_DOUBLE_EQ((*r)(1), 0.5);
  EXPECT_DOUBLE_EQ((*r)(2), 0.0);  // unset: as a continuing transition

  ExpectInvalid(with->EvaluateTransitions(s, a, std::vector<TransitionEnd>(2)), "ends: 2 entries");
  ExpectInvalid(plain.WithTerminal(KnnTerminalRewards{.continuing_offset = NAN}),
                "terminal.continuing_offset");
  ExpectInvalid(
      plain.WithTerminal(KnnTerminalRewards{.other_terminal_constant = INFINITY}),
      "terminal.other_terminal_constant");
}

}  // namespace
}  // namespace crirl
