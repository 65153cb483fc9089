#include "core/steps/episode_transitions.h"

#include <cstdint>
#include <tuple>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "tests/support/status_matchers.h"

namespace crirl {
namespace {

using testutil::IsOk;
using testutil::StatusIs;
using ::testing::ElementsAre;

// (episode, t, state, action, successor) of one visit.
using Visit = std::tuple<size_t, size_t, int32_t, int32_t, int32_t>;

FiniteDataset TwoEpisodes() {
  FiniteDataset data;
  Episode terminated;
  terminated.steps = {{3, 0}, {5, 1}};
  terminated.terminated = true;
  Episode truncated;
  truncated.steps = {{4, 1}, {4, 0}, {7, 1}};
  data.episodes = {terminated, truncated};
  return data;
}

TEST(EpisodeTransitions, EveryStepInOrderWithItsSuccessor) {
  std::vector<Visit> visits;
  ForEachTransition(TwoEpisodes(), [&](size_t i, size_t t, const Step& step, int32_t next) {
    visits.emplace_back(i, t, step.state, step.action, next);
  });
  EXPECT_THAT(visits, ElementsAre(Visit{0, 0, 3, 0, 5}, Visit{0, 1, 5, 1, kAbsorbedSuccessor},
                                  Visit{1, 0, 4, 1, 4}, Visit{1, 1, 4, 0, 7},
                                  Visit{1, 2, 7, 1, kUnknownSuccessor}));
}

TEST(EpisodeTransitions, TheVisitsFirstErrorEndsTheWalk) {
  int visits = 0;
  const absl::Status st = ForEachTransition(
      TwoEpisodes(), [&](size_t i, size_t t, const Step&, int32_t) -> absl::Status {
        ++visits;
        if (i == 1 && t == 1) return absl::InvalidArgumentError("episodes[1].steps[1]: stop");
        return absl::OkStatus();
      });
  EXPECT_THAT(st, StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_EQ(st.message(), "episodes[1].steps[1]: stop");
  EXPECT_EQ(visits, 4);
  EXPECT_THAT(ForEachTransition(TwoEpisodes(),
                                [](size_t, size_t, const Step&, int32_t) -> absl::Status {
                                  return absl::OkStatus();
                                }),
              IsOk());
}

}  // namespace
}  // namespace crirl
