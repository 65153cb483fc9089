// proto/convert/dataset_builder: upload validation (header, steps) and the
// canonical content it builds.
#include "proto/convert/dataset_builder.h"

#include <cmath>
#include <cstdint>
#include <functional>
#include <initializer_list>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/proto/convert/convert_fixtures.h"
#include "tests/support/status_matchers.h"

namespace crirl::convert {
namespace {

using ::crirl::testutil::ExpectInvalid;
using ::crirl::testutil::StatusIs;
using ::testing::HasSubstr;

// ------------------------------------------------------------ header

TEST(ValidateHeader, AcceptsValidHeaders) {
  EXPECT_TRUE(ValidateHeader(SmallFiniteHeader()).ok());
  EXPECT_TRUE(ValidateHeader(SmallContinuousHeader()).ok());
  EXPECT_TRUE(ValidateHeader(Taxi().header).ok());
  v1::DatasetHeader h = SmallFiniteHeader();
  h.set_gamma(1.0);
  h.mutable_finite()->set_absorbing_state(-1);
  EXPECT_TRUE(ValidateHeader(h).ok());
  h.mutable_finite()->set_absorbing_state(0);  // 0 is a valid id
  EXPECT_TRUE(ValidateHeader(h).ok());
}

TEST(ValidateHeader, MissingDomain) {
  v1::DatasetHeader h;
  h.set_gamma(0.9);
  ExpectInvalid(ValidateHeader(h), "header.domain");
}

TEST(ValidateHeader, SizesAndDimsMustBePositive) {
  const struct {
    v1::DatasetHeader valid;
    const char* field;
    void (*breaks)(v1::DatasetHeader&);
  } cases[] = {
      {SmallFiniteHeader(), "header.finite.num_states",
       [](v1::DatasetHeader& h) { h.mutable_finite()->set_num_states(0); }},
      {SmallFiniteHeader(), "header.finite.num_actions",
       [](v1::DatasetHeader& h) { h.mutable_finite()->set_num_actions(-2); }},
      {SmallContinuousHeader(), "header.continuous.state_dim",
       [](v1::DatasetHeader& h) { h.mutable_continuous()->set_state_dim(0); }},
      {SmallContinuousHeader(), "header.continuous.action_dim",
       [](v1::DatasetHeader& h) { h.mutable_continuous()->set_action_dim(0); }},
  };
  for (const auto& c : cases) {
    v1::DatasetHeader h = c.valid;
    c.breaks(h);
    ExpectInvalid(ValidateHeader(h), c.field);
  }
}

TEST(ValidateHeader, GammaOutsideUnitInterval) {
  for (double gamma : {0.0, -0.5, 1.5, kNaN}) {
    v1::DatasetHeader h = SmallFiniteHeader();
    h.set_gamma(gamma);
    const absl::Status st = ValidateHeader(h);
    ExpectInvalid(st, "header.gamma");
  }
  v1::DatasetHeader h = SmallFiniteHeader();
  h.set_gamma(1.5);
  EXPECT_EQ(ValidateHeader(h).message(), "header.gamma: 1.5 is outside (0, 1]");
}

TEST(ValidateHeader, NegativeHorizon) {
  v1::DatasetHeader h = SmallFiniteHeader();
  h.set_horizon(-1);
  ExpectInvalid(ValidateHeader(h), "header.horizon");
}

TEST(ValidateHeader, FeatureRowsMustMatchStates) {
  v1::DatasetHeader h = SmallFiniteHeader();
  for (int s = 0; s < 3; ++s) h.mutable_finite()->add_state_features()->add_values(1.0);
  ExpectInvalid(ValidateHeader(h), "header.finite.state_features");
}

TEST(ValidateHeader, FeatureRowsMustHaveEqualWidth) {
  v1::DatasetHeader h = SmallFiniteHeader();
  for (int s = 0; s < 4; ++s) {
    v1::FeatureRow* row = h.mutable_finite()->add_state_features();
    row->add_values(1.0);
    if (s != 2) row->add_values(0.0);
  }
  ExpectInvalid(ValidateHeader(h), "header.finite.state_features[2]");
}

TEST(ValidateHeader, FeatureRowsMustBeNonEmptyAndFinite) {
  v1::DatasetHeader h = SmallFiniteHeader();
  for (int s = 0; s < 4; ++s) h.mutable_finite()->add_state_features();
  ExpectInvalid(ValidateHeader(h), "header.finite.state_features[0]");
  h = SmallFiniteHeader();
  for (int s = 0; s < 4; ++s) {
    h.mutable_finite()->add_state_features()->add_values(s == 1 ? kInf : 1.0);
  }
  ExpectInvalid(ValidateHeader(h), "header.finite.state_features[1].values[0]");
}

TEST(ValidateHeader, AbsorbingStateOutOfRange) {
  for (int32_t absorbing : {4, -2}) {
    v1::DatasetHeader h = SmallFiniteHeader();
    h.mutable_finite()->set_absorbing_state(absorbing);
    ExpectInvalid(ValidateHeader(h), "header.finite.absorbing_state");
  }
}

TEST(DatasetBuilder, CreateRejectsAnInvalidHeader) {
  v1::DatasetHeader h = SmallFiniteHeader();
  h.set_gamma(2.0);
  ExpectInvalid(DatasetBuilder::Create(h).status(), "header.gamma");
}

// ------------------------------------------------------------ steps

TEST(DatasetBuilder, StateOutOfRangeNamesTheStepInTheChunk) {
  v1::DatasetHeader h = Taxi().header;
  v1::StepChunk c;
  AddStep(&c, 0, 0, 1, 0);
  AddStep(&c, 0, 1, 2, 0);
  AddStep(&c, 0, 2, 3, 0);
  AddStep(&c, 0, 3, 512, 0);
  const absl::Status st = AddError(h, c);
  EXPECT_THAT(st, StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_EQ(st.message(), "chunk.finite_steps[3].state: 512 is out of range [0, 501)");
}

TEST(DatasetBuilder, NegativeStateAndActionOutOfRange) {
  ExpectChunksInvalid(
      SmallFiniteHeader(),
      {{"chunk.finite_steps[0].state", [](v1::StepChunk* c) { AddStep(c, 0, 0, -1, 0); }},
       {"chunk.finite_steps[0].action", [](v1::StepChunk* c) { AddStep(c, 0, 0, 0, 2); }}});
}

TEST(DatasetBuilder, TimeMustStartAtZeroAndIncrease) {
  ExpectChunksInvalid(SmallFiniteHeader(),
                      {{"chunk.finite_steps[0].t", [](v1::StepChunk* c) { AddStep(c, 0, 1, 0, 0); }},
                       {"chunk.finite_steps[1].t",
                        [](v1::StepChunk* c) {
                          AddStep(c, 0, 0, 0, 0);
                          AddStep(c, 0, 2, 0, 0);
                        }},
                       {"chunk.finite_steps[1].t", [](v1::StepChunk* c) {
                          AddStep(c, 0, 0, 0, 0);
                          AddStep(c, 1, 1, 0, 0);  // a new episode restarts at t = 0
                        }}});
}

TEST(DatasetBuilder, EpisodeMayNotReappear) {
  v1::StepChunk c;
  AddStep(&c, 5, 0, 0, 0);
  AddStep(&c, 2, 0, 0, 0);
  AddStep(&c, 5, 0, 0, 0);
  const absl::Status st = AddError(SmallFiniteHeader(), c);
  ExpectInvalid(st, "chunk.finite_steps[2].episode");
  EXPECT_THAT(std::string(st.message()), HasSubstr("reappears"));
}

TEST(DatasetBuilder, DoneOnlyOnTheLastStep) {
  v1::StepChunk c;
  AddStep(&c, 0, 0, 0, 0, /*done=*/true);
  AddStep(&c, 0, 1, 1, 0);
  ExpectInvalid(AddError(SmallFiniteHeader(), c), "chunk.finite_steps[1].episode");
}

TEST(DatasetBuilder, RewardsOnEveryStepOrNone) {
  ExpectChunksInvalid(SmallFiniteHeader(),
                      {{"chunk.finite_steps[1].reward",
                        [](v1::StepChunk* c) {
                          AddStep(c, 0, 0, 0, 0)->set_reward(1.0);
                          AddStep(c, 0, 1, 1, 0);
                        }},
                       {"chunk.finite_steps[1].reward",
                        [](v1::StepChunk* c) {
                          AddStep(c, 0, 0, 0, 0);
                          AddStep(c, 1, 0, 1, 0)->set_reward(1.0);
                        }},
                       {"chunk.finite_steps[0].reward",
                        [](v1::StepChunk* c) { AddStep(c, 0, 0, 0, 0)->set_reward(kNaN); }}});
}

TEST(DatasetBuilder, StepKindMustMatchTheDomain) {
  ExpectChunksInvalid(SmallFiniteHeader(), {{"chunk.continuous_steps", [](v1::StepChunk* c) {
                                               AddContinuousStep(c, 0, 0, {0.0, 0.0}, {1.0});
                                             }}});
  ExpectChunksInvalid(SmallContinuousHeader(),
                      {{"chunk.finite_steps", [](v1::StepChunk* c) { AddStep(c, 0, 0, 0, 0); }}});
}

TEST(DatasetBuilder, ContinuousStepDimensionsAndValues) {
  ExpectChunksInvalid(
      SmallContinuousHeader(),
      {{"chunk.continuous_steps[0].state",
        [](v1::StepChunk* c) { AddContinuousStep(c, 0, 0, {0.0}, {1.0}); }},
       {"chunk.continuous_steps[0].action",
        [](v1::StepChunk* c) { AddContinuousStep(c, 0, 0, {0.0, 1.0}, {1.0, 2.0}); }},
       {"chunk.continuous_steps[1].state[1]",
        [](v1::StepChunk* c) {
          AddContinuousStep(c, 0, 0, {0.0, 1.0}, {1.0});
          AddContinuousStep(c, 0, 1, {0.0, kNaN}, {1.0});
        }},
       {"chunk.continuous_steps[0].action[0]",
        [](v1::StepChunk* c) { AddContinuousStep(c, 0, 0, {0.0, 1.0}, {kInf}); }},
       {"chunk.continuous_steps[0].reward",
        [](v1::StepChunk* c) { AddContinuousStep(c, 0, 0, {0.0, 1.0}, {1.0})->set_reward(kInf); }},
       {"chunk.continuous_steps[1].t", [](v1::StepChunk* c) {
          AddContinuousStep(c, 0, 0, {0.0, 1.0}, {1.0});
          AddContinuousStep(c, 0, 3, {0.0, 1.0}, {1.0});
        }}});
}

TEST(DatasetBuilder, FirstErrorSticks) {
  auto builder = DatasetBuilder::Create(SmallFiniteHeader());
  ASSERT_TRUE(builder.ok());
  v1::StepChunk bad;
  AddStep(&bad, 0, 0, 9, 0);
  const absl::Status first = builder->Add(bad);
  ExpectInvalid(first, "chunk.finite_steps[0].state");
  v1::StepChunk good;
  AddStep(&good, 0, 0, 0, 0);
  EXPECT_EQ(builder->Add(good), first);
  v1::DatasetInfo info;
  EXPECT_EQ(builder->Finish(&info).status(), first);
}

TEST(DatasetBuilder, FinishWithoutStepsIsInvalid) {
  auto builder = DatasetBuilder::Create(SmallFiniteHeader());
  ASSERT_TRUE(builder.ok());
  ASSERT_TRUE(builder->Add(v1::StepChunk()).ok());
  v1::DatasetInfo info;
  ExpectInvalid(builder->Finish(&info).status(), "dataset");
}

TEST(DatasetBuilder, RenumbersEpisodesAndCountsBytes) {
  auto builder = DatasetBuilder::Create(SmallFiniteHeader());
  ASSERT_TRUE(builder.ok());
  v1::StepChunk c = SmallChunk();
  AddStep(&c, 10, 0, 1, 1);
  ASSERT_TRUE(builder->Add(c).ok());
  EXPECT_EQ(builder->num_steps(), 6);
  EXPECT_EQ(builder->num_episodes(), 3);
  const int64_t counted = builder->size_bytes();
  v1::DatasetInfo info;
  auto content = builder->Finish(&info);
  ASSERT_TRUE(content.ok()) << content.status();
  EXPECT_EQ(counted, static_cast<int64_t>(content->ByteSizeLong()));
  EXPECT_EQ(info.size_bytes(), counted);
  EXPECT_EQ(info.num_steps(), 6);
  EXPECT_EQ(info.num_episodes(), 3);
  EXPECT_EQ(info.header().finite().num_states(), 4);
  std::vector<int64_t> episodes;
  for (const v1::FiniteStep& s : content->finite_steps()) episodes.push_back(s.episode());
  EXPECT_EQ(episodes, (std::vector<int64_t>{0, 0, 0, 1, 1, 2}));
}

}  // namespace
}  // namespace crirl::convert
