// proto <-> core conversion: header and step validation (every error names
// the field), content ids (sha-256 of the deterministic serialisation),
// round trips to the core datasets, job spec -> options mapping, stored
// results, on real Taxi data (reward evaluation: reward_evaluator_test).
#include "proto/convert/content_id.h"
#include "proto/convert/dataset.h"
#include "proto/convert/dataset_builder.h"
#include "proto/convert/job_spec.h"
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
#include "absl/strings/str_cat.h"
#include "core/continuous/continuous_crirl.h"
#include "core/envs/taxi.h"
#include "core/envs/taxi_expert.h"
#include "core/finite/finite_mdp.h"
#include "core/formats/result_json.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/dataset_headers.h"
#include "tests/support/status_matchers.h"
#include "tests/support/taxi_fixture.h"

namespace crirl::convert {
namespace {

using ::crirl::testutil::ExpectInvalid;
using ::crirl::testutil::IsOkAndHolds;
using ::crirl::testutil::StatusIs;

using ::testing::HasSubstr;
using ::testing::MatchesRegex;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// ------------------------------------------------------------ fixtures

v1::DatasetHeader SmallFiniteHeader() {
  v1::DatasetHeader h = testutil::FiniteHeader(4, 2);
  h.set_horizon(10);
  return h;
}

v1::DatasetHeader SmallContinuousHeader() {
  return testutil::ContinuousHeader(2, 1, 0.95);
}

v1::FiniteStep* AddStep(v1::StepChunk* chunk, int64_t episode, int32_t t, int32_t state,
                        int32_t action, bool done = false) {
  v1::FiniteStep* s = chunk->add_finite_steps();
  s->set_episode(episode);
  s->set_t(t);
  s->set_state(state);
  s->set_action(action);
  s->set_done(done);
  return s;
}

v1::ContinuousStep* AddContinuousStep(v1::StepChunk* chunk, int64_t episode, int32_t t,
                                      std::vector<double> state, std::vector<double> action) {
  v1::ContinuousStep* s = chunk->add_continuous_steps();
  s->set_episode(episode);
  s->set_t(t);
  for (double v : state) s->add_state(v);
  for (double v : action) s->add_action(v);
  return s;
}

// Two episodes of the small finite domain: ids 7 (3 steps, done) and 3.
v1::StepChunk SmallChunk() {
  v1::StepChunk c;
  AddStep(&c, 7, 0, 0, 1);
  AddStep(&c, 7, 1, 1, 0);
  AddStep(&c, 7, 2, 2, 1, /*done=*/true);
  AddStep(&c, 3, 0, 3, 0);
  AddStep(&c, 3, 1, 0, 0);
  return c;
}

// Builds content from `header` and `chunks`, failing the test on errors.
v1::store::DatasetContent Build(const v1::DatasetHeader& header,
                                const std::vector<v1::StepChunk>& chunks,
                                v1::DatasetInfo* info) {
  auto builder = DatasetBuilder::Create(header);
  EXPECT_TRUE(builder.ok()) << builder.status();
  for (const v1::StepChunk& c : chunks) {
    absl::Status st = builder->Add(c);
    EXPECT_TRUE(st.ok()) << st;
  }
  auto content = builder->Finish(info);
  EXPECT_TRUE(content.ok()) << content.status();
  return *content;
}

std::string IdOf(const v1::DatasetHeader& header, const std::vector<v1::StepChunk>& chunks) {
  v1::DatasetInfo info;
  Build(header, chunks, &info);
  return info.dataset_id();
}

// Taxi (thesis 5.2): expert episodes and the header with the policy features.
struct TaxiData {
  FiniteDataset dataset;
  v1::DatasetHeader header;
  std::vector<v1::StepChunk> chunks;  // 100 steps per chunk
};

const TaxiData& Taxi() {
  static const TaxiData* data = [] {
    auto* d = new TaxiData();
    // 100 episodes: 30 eps = 0 episodes leave no ECO-R direction on the
    // thesis's 240 parameters (the policy rank fills |D|).
    d->dataset = testutil::SampleTaxi(100, 2718);
    d->header = testutil::TaxiHeader({{"env", "taxi"}});
    d->chunks = testutil::ToChunks(d->dataset, /*rewards=*/true, testutil::Chunking::kEvery100Steps);
    return d;
  }();
  return *data;
}

// First Add error of a builder on `header` fed `chunk`.
absl::Status AddError(const v1::DatasetHeader& header, const v1::StepChunk& chunk) {
  auto builder = DatasetBuilder::Create(header);
  if (!builder.ok()) return builder.status();
  return builder->Add(chunk);
}

// A chunk that a fresh builder of the header must refuse, naming `part`:
// `fill` adds its steps.
struct BadChunk {
  const char* part;
  std::function<void(v1::StepChunk*)> fill;
};

void ExpectChunksInvalid(const v1::DatasetHeader& header, std::initializer_list<BadChunk> cases) {
  for (const BadChunk& c : cases) {
    v1::StepChunk chunk;
    c.fill(&chunk);
    ExpectInvalid(AddError(header, chunk), c.part);
  }
}

// ------------------------------------------------------------ content ids

TEST(ContentId, KnownSha256OfFixedBytes) {
  EXPECT_THAT(ContentId("abc"),
              IsOkAndHolds(
                  "sha256:ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"));
  EXPECT_THAT(ContentId(""),
              IsOkAndHolds(
                  "sha256:e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"));
}

TEST(ContentId, SameContentSameIdWhateverTheChunking) {
  const v1::StepChunk all = SmallChunk();
  std::vector<v1::StepChunk> one_by_one;
  for (const v1::FiniteStep& s : all.finite_steps()) {
    v1::StepChunk c;
    *c.add_finite_steps() = s;
    one_by_one.push_back(c);
  }
  const std::string id = IdOf(SmallFiniteHeader(), {all});
  EXPECT_THAT(id, MatchesRegex("sha256:[0-9a-f]{64}"));
  EXPECT_EQ(IdOf(SmallFiniteHeader(), {all}), id);
  EXPECT_EQ(IdOf(SmallFiniteHeader(), one_by_one), id);
}

TEST(ContentId, MetadataInsertionOrderDoesNotMatter) {
  v1::DatasetHeader forward = SmallFiniteHeader();
  v1::DatasetHeader backward = SmallFiniteHeader();
  for (int i = 0; i < 64; ++i) {
    (*forward.mutable_metadata())[absl::StrCat("key", i)] = absl::StrCat("value", i);
  }
  for (int i = 63; i >= 0; --i) {
    (*backward.mutable_metadata())[absl::StrCat("key", i)] = absl::StrCat("value", i);
  }
  EXPECT_EQ(SerializeDeterministic(forward), SerializeDeterministic(backward));
  EXPECT_EQ(IdOf(forward, {SmallChunk()}), IdOf(backward, {SmallChunk()}));
}

TEST(ContentId, DifferentContentDifferentId) {
  const std::string base = IdOf(SmallFiniteHeader(), {SmallChunk()});
  v1::StepChunk other_action = SmallChunk();
  other_action.mutable_finite_steps(4)->set_action(1);
  EXPECT_NE(IdOf(SmallFiniteHeader(), {other_action}), base);
  v1::DatasetHeader other_gamma = SmallFiniteHeader();
  other_gamma.set_gamma(0.91);
  EXPECT_NE(IdOf(other_gamma, {SmallChunk()}), base);
  v1::DatasetHeader labelled = SmallFiniteHeader();
  (*labelled.mutable_metadata())["source"] = "test";
  EXPECT_NE(IdOf(labelled, {SmallChunk()}), base);
}

TEST(ContentId, IdIsTheSha256OfTheDeterministicContent) {
  v1::DatasetInfo info;
  const v1::store::DatasetContent content = Build(SmallFiniteHeader(), {SmallChunk()}, &info);
  EXPECT_THAT(ContentId(SerializeDeterministic(content)), IsOkAndHolds(info.dataset_id()));
}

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

// ------------------------------------------------------------ options

TEST(ToFiniteOptions, DefaultsForAnEmptySpec) {
  auto o = ToFiniteOptions(v1::JobSpec(), Taxi().header);
  ASSERT_TRUE(o.ok()) << o.status();
  const CrIrlOptions d;
  EXPECT_EQ(o->eps, 0.0);
  EXPECT_FALSE(o->theta.has_value());
  EXPECT_EQ(o->bc.l2, d.bc.l2);
  EXPECT_EQ(o->eco_r.mode, EcoRMode::kModelFree);
  EXPECT_EQ(o->selection.criterion, Criterion::kTraceProjection);
  EXPECT_EQ(o->eco_q.relative_tolerance, d.eco_q.relative_tolerance);
  EXPECT_EQ(o->eco_r.relative_tolerance, d.eco_r.relative_tolerance);
  EXPECT_EQ(o->selection.definiteness_ratio, d.selection.definiteness_ratio);
  EXPECT_FALSE(o->completion.unvisited_penalty.has_value());
  EXPECT_EQ(o->completion.absorbing_state, taxi::kAbsorbingState);

  auto none = ToFiniteOptions(v1::JobSpec(), SmallFiniteHeader());
  ASSERT_TRUE(none.ok());
  EXPECT_EQ(none->completion.absorbing_state, -1);
}

TEST(ToFiniteOptions, MapsEveryField) {
  v1::JobSpec spec;
  spec.mutable_boltzmann()->set_eps(0.1);
  for (int i = 0; i < taxi::kNumActions * taxi::kNumFeatures; ++i) spec.add_theta(0.01 * i);
  spec.set_bc_l2(1e-3);
  spec.set_eco_r_mode(v1::ECO_R_MODE_MODEL_BASED);
  spec.set_criterion(v1::CRITERION_TR_HEU);
  spec.set_eco_q_tolerance(1e-5);
  spec.set_eco_r_tolerance(1e-8);
  spec.set_definiteness_ratio(0.0);  // explicitly set: the strict rule
  spec.set_unvisited_penalty(-5.0);
  auto o = ToFiniteOptions(spec, Taxi().header);
  ASSERT_TRUE(o.ok()) << o.status();
  EXPECT_EQ(o->eps, 0.1);
  ASSERT_TRUE(o->theta.has_value());
  EXPECT_EQ(o->theta->size(), taxi::kNumActions * taxi::kNumFeatures);
  EXPECT_DOUBLE_EQ((*o->theta)(7), 0.07);
  EXPECT_EQ(o->bc.l2, 1e-3);
  EXPECT_EQ(o->eco_r.mode, EcoRMode::kModelBased);
  EXPECT_EQ(o->selection.criterion, Criterion::kTraceHeuristic);
  EXPECT_EQ(o->eco_q.relative_tolerance, 1e-5);
  EXPECT_EQ(o->eco_r.relative_tolerance, 1e-8);
  EXPECT_EQ(o->selection.definiteness_ratio, 0.0);
  EXPECT_EQ(o->completion.unvisited_penalty, -5.0);

  spec.set_eco_r_mode(v1::ECO_R_MODE_MODEL_FREE);
  spec.set_criterion(v1::CRITERION_TR_PROJ);
  o = ToFiniteOptions(spec, Taxi().header);
  ASSERT_TRUE(o.ok()) << o.status();
  EXPECT_EQ(o->eco_r.mode, EcoRMode::kModelFree);
  EXPECT_EQ(o->selection.criterion, Criterion::kTraceProjection);
}

TEST(ToFiniteOptions, OneHotThetaSizeWithoutFeatures) {
  v1::JobSpec spec;
  for (int i = 0; i < 4 * 2; ++i) spec.add_theta(0.0);
  EXPECT_TRUE(ToFiniteOptions(spec, SmallFiniteHeader()).ok());
  spec.add_theta(0.0);
  ExpectInvalid(ToFiniteOptions(spec, SmallFiniteHeader()).status(), "spec.theta");
}

TEST(ToFiniteOptions, GaussianPolicyOnFiniteDataIsInvalid) {
  v1::JobSpec spec;
  spec.mutable_gaussian_linear()->add_sigma(1.0);
  ExpectInvalid(ToFiniteOptions(spec, Taxi().header).status(), "spec.policy");
}

TEST(ToFiniteOptions, ContinuousHeaderIsInvalid) {
  ExpectInvalid(ToFiniteOptions(v1::JobSpec(), SmallContinuousHeader()).status(),
                "spec.dataset_id");
}

struct BadSpecCase {
  const char* name;
  void (*mutate)(v1::JobSpec*);
  const char* field;
};

class ToFiniteOptionsBadSpec : public ::testing::TestWithParam<BadSpecCase> {};

TEST_P(ToFiniteOptionsBadSpec, IsInvalidArgumentNamingTheField) {
  v1::JobSpec spec;
  GetParam().mutate(&spec);
  const absl::Status st = ToFiniteOptions(spec, Taxi().header).status();
  ExpectInvalid(st, GetParam().field);
}

INSTANTIATE_TEST_SUITE_P(
    Fields, ToFiniteOptionsBadSpec,
    ::testing::Values(
        BadSpecCase{"EpsOne", [](v1::JobSpec* s) { s->mutable_boltzmann()->set_eps(1.0); },
                    "spec.boltzmann.eps"},
        BadSpecCase{"EpsNegative",
                    [](v1::JobSpec* s) { s->mutable_boltzmann()->set_eps(-0.1); },
                    "spec.boltzmann.eps"},
        BadSpecCase{"EpsNaN", [](v1::JobSpec* s) { s->mutable_boltzmann()->set_eps(kNaN); },
                    "spec.boltzmann.eps"},
        BadSpecCase{"ThetaSize", [](v1::JobSpec* s) { s->add_theta(1.0); }, "spec.theta"},
        BadSpecCase{"ThetaNaN",
                    [](v1::JobSpec* s) {
                      for (int i = 0; i < taxi::kNumActions * taxi::kNumFeatures; ++i) s->add_theta(i == 3 ? kNaN : 0.0);
                    },
                    "spec.theta[3]"},
        BadSpecCase{"BcL2Negative", [](v1::JobSpec* s) { s->set_bc_l2(-1.0); }, "spec.bc_l2"},
        BadSpecCase{"BcL2Inf", [](v1::JobSpec* s) { s->set_bc_l2(kInf); }, "spec.bc_l2"},
        BadSpecCase{"EcoRMode",
                    [](v1::JobSpec* s) { s->set_eco_r_mode(static_cast<v1::EcoRMode>(9)); },
                    "spec.eco_r_mode"},
        BadSpecCase{"Criterion",
                    [](v1::JobSpec* s) { s->set_criterion(static_cast<v1::Criterion>(7)); },
                    "spec.criterion"},
        BadSpecCase{"EcoQTolNegative", [](v1::JobSpec* s) { s->set_eco_q_tolerance(-1e-6); },
                    "spec.eco_q_tolerance"},
        BadSpecCase{"EcoQTolOne", [](v1::JobSpec* s) { s->set_eco_q_tolerance(1.0); },
                    "spec.eco_q_tolerance"},
        BadSpecCase{"EcoRTolNaN", [](v1::JobSpec* s) { s->set_eco_r_tolerance(kNaN); },
                    "spec.eco_r_tolerance"},
        BadSpecCase{"EcoRTolLarge", [](v1::JobSpec* s) { s->set_eco_r_tolerance(2.0); },
                    "spec.eco_r_tolerance"},
        BadSpecCase{"RatioLarge", [](v1::JobSpec* s) { s->set_definiteness_ratio(1.5); },
                    "spec.definiteness_ratio"},
        BadSpecCase{"RatioNegative", [](v1::JobSpec* s) { s->set_definiteness_ratio(-0.1); },
                    "spec.definiteness_ratio"},
        BadSpecCase{"PenaltyInf", [](v1::JobSpec* s) { s->set_unvisited_penalty(-kInf); },
                    "spec.unvisited_penalty"},
        BadSpecCase{"KnnOnFinite", [](v1::JobSpec* s) { s->mutable_knn()->set_neighbors(3); },
                    "spec.knn"}),
    [](const ::testing::TestParamInfo<BadSpecCase>& info) { return info.param.name; });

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
  EXPECT_EQ(d.summary_json(), io::SummaryToJson(sum).dump());
  const nlohmann::json j = nlohmann::json::parse(d.summary_json());
  EXPECT_EQ(j["data"]["num_pairs"], sum.num_pairs);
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

// GaussianRbfPolicySpec -> the RBF options of eq. (5.8); 0 fields = defaults.
v1::DatasetHeader ContinuousHeader(int32_t state_dim, int32_t action_dim) {
  v1::DatasetHeader h = SmallContinuousHeader();
  h.mutable_continuous()->set_state_dim(state_dim);
  h.mutable_continuous()->set_action_dim(action_dim);
  return h;
}

TEST(ToContinuousOptions, GaussianRbfSpecSetsThePolicyOptions) {
  v1::JobSpec spec;
  v1::GaussianRbfPolicySpec* r = spec.mutable_gaussian_rbf();
  r->set_centres_per_dim(4);
  r->set_width(0.25);
  r->set_sigma(0.1);
  r->set_bias(true);
  for (int i = 0; i < 4 * 4 + 1; ++i) spec.add_theta(0.5);
  auto o = ToContinuousOptions(spec, ContinuousHeader(2, 1));
  ASSERT_TRUE(o.ok()) << o.status();
  EXPECT_EQ(o->policy, ContinuousPolicyModel::kGaussianRbf);
  EXPECT_EQ(o->rbf.centres_per_dim, 4);
  EXPECT_EQ(o->rbf.width, 0.25);
  EXPECT_TRUE(o->rbf.bias);
  ASSERT_EQ(o->covariance.rows(), 1);
  EXPECT_DOUBLE_EQ(o->covariance(0, 0), 0.01);
  ASSERT_TRUE(o->theta.has_value());
  EXPECT_EQ(o->theta->size(), 17);

  // All zero: the core's defaults (5 per dimension, grid width, sigma 1).
  v1::JobSpec defaults;
  defaults.mutable_gaussian_rbf();
  o = ToContinuousOptions(defaults, ContinuousHeader(2, 1));
  ASSERT_TRUE(o.ok()) << o.status();
  EXPECT_EQ(o->rbf.centres_per_dim, RbfPolicyOptions().centres_per_dim);
  EXPECT_EQ(o->rbf.width, 0.0);
  EXPECT_FALSE(o->rbf.bias);
  EXPECT_EQ(o->covariance(0, 0), 1.0);

  // No policy: the linear one, as before.
  o = ToContinuousOptions(v1::JobSpec(), ContinuousHeader(2, 1));
  ASSERT_TRUE(o.ok()) << o.status();
  EXPECT_EQ(o->policy, ContinuousPolicyModel::kGaussianLinear);
}

// Its square is the variance: a sigma whose square overflows (1e200: it was
// "spec: covariance") or underflows to 0 (1e-200: it was accepted and the
// job failed later) is refused on its field.
TEST(ToContinuousOptions, SigmaWhoseSquareIsNoNormalDoubleNamesTheField) {
  for (const double sigma : {1e200, 1e-200, 0.0, kInf}) {
    v1::JobSpec spec;
    spec.mutable_gaussian_linear()->add_sigma(sigma);
    const absl::Status st = ToContinuousOptions(spec, ContinuousHeader(1, 1)).status();
    ExpectInvalid(st, "spec.gaussian_linear.sigma[0]");
    EXPECT_NE(std::string(st.message()).find("must be in [1e-100, 1e+100]"), std::string::npos)
        << st;
  }
  v1::JobSpec fine;
  fine.mutable_gaussian_linear()->add_sigma(1e-50);
  EXPECT_TRUE(ToContinuousOptions(fine, ContinuousHeader(1, 1)).ok());
}

// The kNN extension's checks are the core's; their errors name the spec's
// fields, not the core's (penalty.alpha).
TEST(ToContinuousOptions, BadKnnSpecNamesTheWireField) {
  v1::JobSpec spec;
  spec.mutable_knn()->set_alpha(2.0);
  absl::Status st = ToContinuousOptions(spec, ContinuousHeader(1, 1)).status();
  EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(st.message(), "spec.knn.alpha: 2 is outside [0, 1]");
  spec.mutable_knn()->set_alpha(0.5);
  spec.mutable_knn()->set_penalty_bandwidth(-1.0);
  st = ToContinuousOptions(spec, ContinuousHeader(1, 1)).status();
  EXPECT_EQ(st.message().substr(0, 27), "spec.knn.penalty_bandwidth:") << st;
}

TEST(ToContinuousOptions, BadGaussianRbfSpecNamesTheField) {
  auto bad = [](void (*mutate)(v1::JobSpec*), int32_t state_dim, int32_t action_dim,
                const std::string& field) {
    v1::JobSpec spec;
    spec.mutable_gaussian_rbf();
    mutate(&spec);
    ExpectInvalid(ToContinuousOptions(spec, ContinuousHeader(state_dim, action_dim)).status(),
                  field);
  };
  bad([](v1::JobSpec* s) { s->mutable_gaussian_rbf()->set_centres_per_dim(-1); }, 2, 1,
      "spec.gaussian_rbf.centres_per_dim");
  // 100^2 = 10000 centres exceed the 4096 limit.
  bad([](v1::JobSpec* s) { s->mutable_gaussian_rbf()->set_centres_per_dim(100); }, 2, 1,
      "spec.gaussian_rbf.centres_per_dim");
  bad([](v1::JobSpec* s) { s->mutable_gaussian_rbf()->set_width(-0.5); }, 2, 1,
      "spec.gaussian_rbf.width");
  bad([](v1::JobSpec* s) { s->mutable_gaussian_rbf()->set_width(kNaN); }, 2, 1,
      "spec.gaussian_rbf.width");
  bad([](v1::JobSpec* s) { s->mutable_gaussian_rbf()->set_sigma(-1.0); }, 2, 1,
      "spec.gaussian_rbf.sigma");
  bad([](v1::JobSpec* s) { s->mutable_gaussian_rbf()->set_sigma(1e200); }, 2, 1,
      "spec.gaussian_rbf.sigma");
  bad([](v1::JobSpec* s) { s->add_theta(1.0); }, 2, 1, "spec.theta");
  bad([](v1::JobSpec*) {}, 2, 2, "spec.gaussian_rbf");
  v1::JobSpec spec;
  spec.mutable_gaussian_rbf();
  ExpectInvalid(ToFiniteOptions(spec, Taxi().header).status(), "spec.policy");
}

}  // namespace
}  // namespace crirl::convert

namespace crirl::convert {
namespace {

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

namespace crirl::convert {
namespace {

TEST(ForClient, CoreOptionPathsBecomeTheSpecFieldsAClientSets) {
  const absl::Status core = absl::FailedPreconditionError(
      "selection: the ECO-R space is empty (every reward over D moves the policy gradient); loosen "
      "eco_q.relative_tolerance or supply more demonstrations");
  const absl::Status client = ForClient(core);
  EXPECT_EQ(client.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(client.message(),
            "selection: the ECO-R space is empty (every reward over D moves the policy gradient); loosen "
            "spec.eco_q_tolerance or supply more demonstrations; with one-hot (tabular) features upload the "
            "dataset's state features (header.finite.state_features, e.g. the features.csv of `crirl taxi "
            "generate`), or set spec.eco_r_mode model-based");
  EXPECT_EQ(ForClient(absl::InvalidArgumentError("raise selection.definiteness_ratio or penalty.alpha; rbf.width"))
                .message(),
            "raise spec.definiteness_ratio or spec.knn.alpha; spec.gaussian_rbf.width");
  EXPECT_EQ(ForClient(absl::InternalError("no option here")).message(), "no option here");
  EXPECT_TRUE(ForClient(absl::OkStatus()).ok());
}

}  // namespace
}  // namespace crirl::convert
