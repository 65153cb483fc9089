// proto/convert/dataset: stored content <-> core datasets.
#include "proto/convert/dataset.h"

#include <cmath>
#include <cstdint>
#include <functional>
#include <initializer_list>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "core/envs/taxi.h"
#include "core/finite/finite_mdp.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/proto/convert/convert_fixtures.h"
#include "tests/support/status_matchers.h"

namespace crirl::convert {
namespace {

using ::crirl::testutil::ExpectInvalid;

// ------------------------------------------------------------ round trips

TEST(ToFiniteDataset, TaxiRoundTripMatches) {
  const TaxiData& taxi = Taxi();
  v1::DatasetInfo info;
  const v1::store::DatasetContent content = Build(taxi.header, taxi.chunks, &info);
  EXPECT_EQ(info.num_steps(), taxi.dataset.NumSteps());
  EXPECT_EQ(info.num_episodes(), static_cast<int64_t>(taxi.dataset.episodes.size()));
  auto back = ToFiniteDataset(content);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->num_states, taxi::kNumStates);
  EXPECT_EQ(back->num_actions, taxi::kNumActions);
  EXPECT_DOUBLE_EQ(back->gamma, taxi::kGamma);
  ASSERT_EQ(back->episodes.size(), taxi.dataset.episodes.size());
  for (size_t e = 0; e < back->episodes.size(); ++e) {
    const Episode& a = back->episodes[e];
    const Episode& b = taxi.dataset.episodes[e];
    EXPECT_EQ(a.terminated, b.terminated) << "episode " << e;
    ASSERT_EQ(a.steps.size(), b.steps.size()) << "episode " << e;
    for (size_t t = 0; t < a.steps.size(); ++t) {
      EXPECT_EQ(a.steps[t].state, b.steps[t].state);
      EXPECT_EQ(a.steps[t].action, b.steps[t].action);
      EXPECT_EQ(a.steps[t].reward, b.steps[t].reward);
    }
  }
  const Matrix features = StateFeatures(content.header().finite());
  EXPECT_EQ(features, taxi::Features());
}

TEST(ToFiniteDataset, MissingRewardsBecomeNaN) {
  auto back = ToFiniteDataset(Build(SmallFiniteHeader(), {SmallChunk()}, nullptr));
  ASSERT_TRUE(back.ok()) << back.status();
  ASSERT_EQ(back->episodes.size(), 2u);
  EXPECT_TRUE(back->episodes[0].terminated);
  EXPECT_FALSE(back->episodes[1].terminated);
  EXPECT_TRUE(std::isnan(back->episodes[0].steps[0].reward));
  EXPECT_FALSE(back->HasRewards());
  EXPECT_EQ(StateFeatures(SmallFiniteHeader().finite()).size(), 0);
}

TEST(ToFiniteDataset, RejectsContinuousContent) {
  v1::StepChunk c;
  AddContinuousStep(&c, 0, 0, {0.0, 1.0}, {1.0});
  ExpectInvalid(ToFiniteDataset(Build(SmallContinuousHeader(), {c}, nullptr)).status(),
                "header.domain");
  ExpectInvalid(ToContinuousDataset(Build(SmallFiniteHeader(), {SmallChunk()}, nullptr)).status(),
                "header.domain");
}

TEST(ToContinuousDataset, RoundTripMatches) {
  v1::StepChunk c;
  AddContinuousStep(&c, 4, 0, {0.0, 1.0}, {0.5})->set_reward(-1.0);
  AddContinuousStep(&c, 4, 1, {0.1, 1.1}, {0.6})->set_reward(-2.0);
  AddContinuousStep(&c, 9, 0, {2.0, 3.0}, {0.7})->set_reward(-3.0);
  c.mutable_continuous_steps(1)->set_done(true);
  auto back = ToContinuousDataset(Build(SmallContinuousHeader(), {c}, nullptr));
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->state_dim, 2);
  EXPECT_EQ(back->action_dim, 1);
  EXPECT_DOUBLE_EQ(back->gamma, 0.95);
  ASSERT_EQ(back->episodes.size(), 2u);
  EXPECT_EQ(back->episodes[0].num_steps(), 2);
  EXPECT_TRUE(back->episodes[0].terminated);
  EXPECT_FALSE(back->episodes[1].terminated);
  EXPECT_DOUBLE_EQ(back->episodes[0].states(1, 1), 1.1);
  EXPECT_DOUBLE_EQ(back->episodes[1].actions(0, 0), 0.7);
  EXPECT_DOUBLE_EQ(back->episodes[0].rewards(1), -2.0);
  EXPECT_TRUE(back->HasRewards());
}

}  // namespace
}  // namespace crirl::convert
