// Continuous trajectories / points CSV (core/formats/continuous_csv.h) and the
// reward model / continuous result JSON (core/formats/reward_model_json.h).
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <functional>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "absl/status/status.h"
#include "core/continuous/continuous_crirl.h"
#include "core/continuous/knn_reward.h"
#include "core/envs/lqg.h"
#include "core/formats/continuous_csv.h"
#include "core/formats/result_json.h"
#include "core/formats/reward_model_json.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/expert_data.h"
#include "tests/support/same_bits.h"
#include "tests/support/status_matchers.h"
#include "tests/support/temp_dir.h"

namespace crirl::formats {
namespace {

using ::crirl::testutil::ExpectInvalid;
using ::crirl::testutil::ExpectSameBits;
using ::crirl::testutil::ExpectSameEpisodes;
using ::crirl::testutil::ProcessTempFile;
using ::crirl::testutil::SameBits;
using ::crirl::testutil::StatusIs;

using ::testing::HasSubstr;
using Json = nlohmann::json;


absl::StatusOr<ContinuousDataset> Parse(const std::string& text,
                                        const ContinuousCsvOptions& options = {}) {
  std::istringstream in(text);
  return ReadContinuousTrajectories(in, "demo.csv", options);
}

absl::StatusOr<ContinuousPoints> ParsePoints(const std::string& text,
                                             const PointsCsvOptions& options = {}) {
  std::istringstream in(text);
  return ReadPoints(in, "points.csv", options);
}

// Values that stress shortest round-trip formatting.
constexpr double kTricky[] = {0.1, -1.0 / 3.0, 1e-310, 6.02214076e23, -0.0,
                              std::numeric_limits<double>::denorm_min(),
                              std::numeric_limits<double>::max(), 2.0 / 7.0,
                              -std::numeric_limits<double>::max(), 1.0, 123456789.0123};

ContinuousDataset TrickyDataset(bool with_rewards) {
  ContinuousDataset d;
  d.state_dim = 2;
  d.action_dim = 3;
  int k = 0;
  const int n = static_cast<int>(std::size(kTricky));
  for (int e = 0; e < 3; ++e) {
    ContinuousEpisode episode;
    const int steps = e + 1;
    episode.states.resize(steps, 2);
    episode.actions.resize(steps, 3);
    if (with_rewards) episode.rewards.resize(steps);
    for (int t = 0; t < steps; ++t) {
      for (int j = 0; j < 2; ++j) episode.states(t, j) = kTricky[k++ % n];
      for (int j = 0; j < 3; ++j) episode.actions(t, j) = kTricky[k++ % n];
      if (with_rewards) episode.rewards(t) = kTricky[k++ % n];
    }
    episode.terminated = e != 1;
    d.episodes.push_back(episode);
  }
  return d;
}

// ---------------------------------------------------------------------------
// Trajectories: reading.

TEST(ReadContinuousTrajectories, InfersDimensionsAndParsesAllColumns) {
  const auto result = Parse(
      "episode,t,state_0,state_1,action_0,reward,done\n"
      "7,0,-4,0.5,1.25,-16.2,0\n"
      "7,1,-3,0.25,-1,-9,1\n"
      "3,0,1e-3,2,0,0.5,0\n",
      {.gamma = 0.9});
  ASSERT_TRUE(result.ok()) << result.status();
  const ContinuousDataset& d = *result;
  EXPECT_EQ(d.state_dim, 2);
  EXPECT_EQ(d.action_dim, 1);
  EXPECT_EQ(d.gamma, 0.9);
  ASSERT_EQ(d.episodes.size(), 2u);
  EXPECT_TRUE(d.episodes[0].terminated);
  EXPECT_FALSE(d.episodes[1].terminated);
  ASSERT_EQ(d.episodes[0].num_steps(), 2);
  EXPECT_EQ(d.episodes[0].states(1, 0), -3.0);
  EXPECT_EQ(d.episodes[0].states(1, 1), 0.25);
  EXPECT_EQ(d.episodes[0].actions(1, 0), -1.0);
  EXPECT_EQ(d.episodes[0].rewards(1), -9.0);
  EXPECT_EQ(d.episodes[1].states(0, 0), 1e-3);
  EXPECT_TRUE(d.HasRewards());
}

TEST(ReadContinuousTrajectories, ColumnsInAnyOrderAndGammaDefault) {
  const auto result = Parse(
      "action_1,state_1,t,done,action_0,episode,state_0\n"
      "11,21,0,0,10,0,20\n"
      "12,22,1,1,13,0,23\n");
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->gamma, ContinuousDataset().gamma);
  ASSERT_EQ(result->episodes.size(), 1u);
  const ContinuousEpisode& e = result->episodes[0];
  EXPECT_EQ(e.states(0, 0), 20.0);
  EXPECT_EQ(e.states(0, 1), 21.0);
  EXPECT_EQ(e.actions(0, 0), 10.0);
  EXPECT_EQ(e.actions(0, 1), 11.0);
  EXPECT_EQ(e.states(1, 0), 23.0);
  EXPECT_EQ(e.actions(1, 0), 13.0);
  EXPECT_TRUE(e.terminated);
  EXPECT_EQ(e.rewards.size(), 0);
  EXPECT_FALSE(result->HasRewards());
}

TEST(ReadContinuousTrajectories, CrlfCommentsBomAndPhysicalLineNumbers) {
  const auto ok = Parse(
      "\xEF\xBB\xBF# lqg\r\n\r\nepisode, t ,state_0,action_0  \r\n"
      "0,0,1,2\r\n# c\r\n 0 , 1 , 3 , 4 \r\n");
  ASSERT_TRUE(ok.ok()) << ok.status();
  EXPECT_EQ(ok->episodes[0].num_steps(), 2);
  ExpectInvalid(Parse("# c\n\nepisode,t,state_0,action_0\r\n\r\n0,0,x,1\r\n"),
                {"demo.csv:5:3 (state_0)", "\"x\" is not a number"});
}

// ---------------------------------------------------------------------------
// Trajectories: header errors.

TEST(ReadContinuousTrajectories, EmptyInputs) {
  ExpectInvalid(Parse(""), {"demo.csv: no data rows (the file is empty)"});
  ExpectInvalid(Parse("episode,t,state_0,action_0\n# nothing\n"),
                {"demo.csv: no data rows (only a header)"});
}

TEST(ReadContinuousTrajectories, UnknownColumnNamesItsPosition) {
  ExpectInvalid(Parse("episode,t,state_0,action_0,speed\n0,0,1,1,1\n"),
                {"demo.csv:1:5 (speed): unknown column \"speed\""});
  ExpectInvalid(Parse("0,0,1,1\n"), {"demo.csv:1:1 (0)", "the first row must be the header"});
}

TEST(ReadContinuousTrajectories, FiniteColumnNamesGetAHint) {
  ExpectInvalid(Parse("episode,t,state,action_0\n0,0,1,1\n"),
                {"demo.csv:1:3 (state): unknown column", "finite format"});
}

TEST(ReadContinuousTrajectories, DuplicateColumns) {
  ExpectInvalid(Parse("episode,t,state_0,state_0,action_0\n"),
                {"demo.csv:1:4 (state_0): duplicate column \"state_0\" (also column 3)"});
  ExpectInvalid(Parse("episode,t,state_0,action_0,t\n"),
                {"demo.csv:1:5 (t): duplicate column \"t\" (also column 2)"});
}

TEST(ReadContinuousTrajectories, VectorColumnsMustBeNumberedWithoutGaps) {
  ExpectInvalid(Parse("episode,t,state_0,state_2,action_0\n0,0,1,1,1\n"),
                {"demo.csv:1:4 (state_2): state_2 without state_1"});
  ExpectInvalid(Parse("episode,t,state_0,action_1\n0,0,1,1\n"),
                {"demo.csv:1:4 (action_1): action_1 without action_0"});
}

TEST(ReadContinuousTrajectories, BadVectorColumnIndex) {
  for (const char* name : {"state_01", "state_", "state_x", "state_-1", "state_1234567890"}) {
    ExpectInvalid(Parse(std::string("episode,t,action_0,") + name + "\n"),
                  {"demo.csv:1:4 (", name, "): bad column name"});
  }
}

TEST(ReadContinuousTrajectories, MissingColumns) {
  ExpectInvalid(Parse("episode,t,state_0\n0,0,1\n"),
                {"demo.csv:1:1: the header has no action columns"});
  ExpectInvalid(Parse("episode,t,action_0\n0,0,1\n"),
                {"demo.csv:1:1: the header has no state columns"});
  ExpectInvalid(Parse("episode,state_0,action_0\n0,1,1\n"),
                {"demo.csv:1:1: the header is missing the required column \"t\""});
  ExpectInvalid(Parse("t,state_0,action_0\n0,1,1\n"),
                {"demo.csv:1:1: the header is missing the required column \"episode\""});
  ExpectInvalid(Parse("episode,,t,state_0,action_0\n"),
                {"demo.csv:1:2: empty column name in the header"});
}

// ---------------------------------------------------------------------------
// Trajectories: row errors.

constexpr char kHeader[] = "episode,t,state_0,state_1,action_0,reward,done\n";

// Rows after kHeader and the parts of the error each must give.
struct RowErrorCase {
  std::string rows;
  std::vector<std::string> parts;
};

TEST(ReadContinuousTrajectories, RowErrorsNameLineColumnAndField) {
  const RowErrorCase cases[] = {
      // Bad values.
      {"0,0,1,2,3,4,0\n0,1,1,oops,3,4,0\n", {"demo.csv:3:4 (state_1): \"oops\" is not a number"}},
      {"0,0,1,2,nan,4,0\n", {"demo.csv:2:5 (action_0): \"nan\" is not a finite number"}},
      {"0,0,1,2,3,-inf,0\n", {"demo.csv:2:6 (reward): \"-inf\" is not a finite number"}},
      {"0,0,1,2,3,1e999,0\n",
       {"demo.csv:2:6 (reward): \"1e999\" is out of the range of a double"}},
      {"0,0,1,,3,4,0\n", {"demo.csv:2:4 (state_1): \"\" is not a number"}},
      {"e,0,1,2,3,4,0\n", {"demo.csv:2:1 (episode): \"e\" is not an integer"}},
      {"0,0.5,1,2,3,4,0\n", {"demo.csv:2:2 (t): \"0.5\" is not an integer"}},
      {"0,0,1,2,3,4,2\n", {"demo.csv:2:7 (done): \"2\" is not 0 or 1"}},
      // Field counts.
      {"0,0,1,2\n",
       {"demo.csv:2:5 (action_0): missing field: the row has 4 fields but the header has 7"}},
      {"0,0,1,2,3,4,0,9\n",
       {"demo.csv:2:8: extra field: the row has 8 fields but the header has 7"}},
      // Grouping into episodes.
      {"0,1,1,2,3,4,0\n",
       {"demo.csv:2:2 (t): expected t = 0 in episode 0 (its first row), got 1"}},
      {"0,0,1,2,3,4,0\n0,2,1,2,3,4,0\n", {"demo.csv:3:2 (t): expected t = 1 in episode 0, got 2"}},
      {"5,0,1,2,3,4,0\n6,0,1,2,3,4,0\n5,0,1,2,3,4,0\n",
       {"demo.csv:4:1 (episode): episode 5 reappears after episode 6", "episode 5 ended on line 2"}},
      {"0,0,1,2,3,4,1\n0,1,1,2,3,4,0\n",
       {"demo.csv:2:7 (done): done = 1 on a row that is not the last of episode 0",
        "line 3 continues"}},
  };
  for (const RowErrorCase& c : cases) {
    SCOPED_TRACE(c.rows);
    const auto result = Parse(kHeader + c.rows);
    ASSERT_FALSE(result.ok());
    for (const std::string& part : c.parts) ExpectInvalid(result.status(), part);
  }
}

TEST(ReadContinuousTrajectories, DatasetValidationIsPrefixedWithTheSource) {
  ExpectInvalid(Parse("episode,t,state_0,action_0\n0,0,1,1\n", {.gamma = 1.5}),
                {"demo.csv: gamma: 1.5 is outside (0, 1]"});
}

TEST(ReadContinuousTrajectories, MissingFileIsNotFound) {
  const auto result = ReadContinuousTrajectories(ProcessTempFile("does_not_exist.csv"));
  ASSERT_FALSE(result.ok());
  EXPECT_THAT(result.status(), StatusIs(absl::StatusCode::kNotFound));
  EXPECT_THAT(std::string(result.status().message()), HasSubstr("does_not_exist.csv"));
}

// ---------------------------------------------------------------------------
// Trajectories: writing and round trips.

TEST(WriteContinuousTrajectories, WritesHeaderInIndexOrder) {
  ContinuousDataset d;
  d.state_dim = 2;
  d.action_dim = 1;
  ContinuousEpisode e;
  e.states = (Matrix(2, 2) << 1, 2, 3, 4).finished();
  e.actions = (Matrix(2, 1) << 0.5, -0.0).finished();
  e.terminated = true;
  d.episodes.push_back(e);
  std::ostringstream out;
  ASSERT_TRUE(WriteContinuousTrajectories(d, out).ok());
  EXPECT_EQ(out.str(),
            "episode,t,state_0,state_1,action_0,done\n"
            "0,0,1,2,0.5,0\n"
            "0,1,3,4,-0,1\n");
}

TEST(WriteContinuousTrajectories, RoundTripIsBitIdentical) {
  for (bool rewards : {true, false}) {
    const ContinuousDataset original = TrickyDataset(rewards);
    std::ostringstream out;
    ASSERT_TRUE(WriteContinuousTrajectories(original, out).ok());
    const auto back = Parse(out.str());
    ASSERT_TRUE(back.ok()) << back.status() << "\n" << out.str();
    ExpectSameEpisodes(original, *back);
    EXPECT_EQ(back->HasRewards(), rewards);
  }
}

TEST(WriteContinuousTrajectories, FileRoundTripOfSampledLqgData) {
  const lqg::LqgSpec spec = lqg::Spec2DCoupled();
  const auto data = testutil::SampleLqgExpert(spec, 1.0, /*num_episodes=*/3, /*seed=*/7);
  ASSERT_TRUE(data.ok()) << data.status();
  const std::string path = ProcessTempFile("lqg.csv");
  ASSERT_TRUE(WriteContinuousTrajectories(*data, path).ok());
  const auto back = ReadContinuousTrajectories(path, {.gamma = spec.gamma});
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->gamma, spec.gamma);
  ExpectSameEpisodes(*data, *back);
  std::filesystem::remove(path);
}

TEST(WriteContinuousTrajectories, RejectsAnInvalidDataset) {
  ContinuousDataset d = TrickyDataset(true);
  d.episodes[1].states.resize(0, 2);
  std::ostringstream out;
  const absl::Status st = WriteContinuousTrajectories(d, out);
  EXPECT_THAT(st, StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(std::string(st.message()), HasSubstr("episodes[1].states"));
  EXPECT_EQ(WriteContinuousTrajectories(TrickyDataset(true), "/nonexistent-dir/x.csv").code(),
            absl::StatusCode::kNotFound);
}

// ---------------------------------------------------------------------------
// Format detection.

TEST(DetectTrajectoryFormat, LooksAtTheHeaderOnly) {
  auto detect = [](const std::string& text) {
    std::istringstream in(text);
    return DetectTrajectoryFormat(in);
  };
  EXPECT_EQ(detect("episode,t,state,action\n0,0,1,1\n"), TrajectoryFormat::kFinite);
  EXPECT_EQ(detect("# c\n\nepisode,t,state_0,action_0\n"), TrajectoryFormat::kContinuous);
  EXPECT_EQ(detect("episode,t,state_3,action\n"), TrajectoryFormat::kContinuous);
  EXPECT_EQ(detect("\xEF\xBB\xBF" "episode,t,action_0,state\n"), TrajectoryFormat::kContinuous);
  EXPECT_EQ(detect(""), TrajectoryFormat::kFinite);
  const auto missing = DetectTrajectoryFormat(ProcessTempFile("missing.csv"));
  EXPECT_THAT(missing.status(), StatusIs(absl::StatusCode::kNotFound));
}

// ---------------------------------------------------------------------------
// Points.

TEST(ReadPoints, ParsesColumnsInAnyOrder) {
  const auto points = ParsePoints("action_0,state_1,state_0\n1,2,3\n-1,-2,-3\n",
                                  {.state_dim = 2, .action_dim = 1});
  ASSERT_TRUE(points.ok()) << points.status();
  EXPECT_EQ(points->states, (Matrix(2, 2) << 3, 2, -3, -2).finished());
  EXPECT_EQ(points->actions, (Matrix(2, 1) << 1, -1).finished());
}

TEST(ReadPoints, Errors) {
  ExpectInvalid(ParsePoints("state_0,action_0\n1,2\n", {.state_dim = 2}),
                {"points.csv:1:1: the header has 1 state column, expected state_dim = 2"});
  ExpectInvalid(ParsePoints("state_0,state_1,state_2,action_0\n1,2,3,4\n", {.state_dim = 2}),
                {"points.csv:1:3 (state_2): the header has 3 state columns, "
                 "expected state_dim = 2"});
  ExpectInvalid(ParsePoints("state_0,action_0,action_1\n1,2,3\n", {.action_dim = 1}),
                {"points.csv:1:3 (action_1): the header has 2 action columns"});
  ExpectInvalid(ParsePoints("episode,state_0,action_0\n"),
                {"points.csv:1:1 (episode): unknown column \"episode\"", "state_0.., action_0.."});
  ExpectInvalid(ParsePoints("state_0,action_0,reward\n"),
                {"points.csv:1:3 (reward): unknown column"});
  ExpectInvalid(ParsePoints("state_0,action_0\n1,2\n1,x\n"),
                {"points.csv:3:2 (action_0): \"x\" is not a number"});
  ExpectInvalid(ParsePoints("state_0,action_0\n1\n"), {"points.csv:2:2 (action_0): missing field"});
  ExpectInvalid(ParsePoints("state_0,action_0\n"), {"points.csv: no data rows (only a header)"});
  ExpectInvalid(ParsePoints(""), {"points.csv: no data rows (the file is empty)"});
  EXPECT_EQ(ReadPoints(ProcessTempFile("missing_points.csv")).status().code(),
            absl::StatusCode::kNotFound);
}

TEST(ReadPoints, OptionalDoneColumnSaysHowEachTransitionEnds) {
  auto points = ParsePoints("state_0,action_0,done\n1,2,0\n3,4,1\n5,6,2\n");
  ASSERT_TRUE(points.ok()) << points.status();
  EXPECT_EQ(points->done, (std::vector<uint8_t>{0, 1, 2}));
  points = ParsePoints("state_0,action_0\n1,2\n");
  ASSERT_TRUE(points.ok());
  EXPECT_TRUE(points->done.empty());
  ExpectInvalid(ParsePoints("state_0,action_0,done\n1,2,3\n"),
                {"points.csv:2:3 (done): \"3\" is not 0, 1 or 2"});
  ExpectInvalid(ParsePoints("state_0,action_0,done\n1,2,yes\n"), {"(done): \"yes\""});
}

TEST(WriteEvaluatedPoints, WritesOneRowPerPoint) {
  const Matrix states = (Matrix(2, 2) << 1, 2, 3, 0.1).finished();
  const Matrix actions = (Matrix(2, 1) << -1, 1e-310).finished();
  const Vector rewards = (Vector(2) << 1.0 / 3.0, std::nan("")).finished();
  std::ostringstream out;
  ASSERT_TRUE(WriteEvaluatedPoints(states, actions, rewards, out).ok());
  EXPECT_EQ(out.str(),
            "state_0,state_1,action_0,reward\n"
            "1,2,-1,0.3333333333333333\n"
            "3,0.1,1e-310,nan\n");
  const absl::Status st = WriteEvaluatedPoints(states, actions, Vector(3), out);
  EXPECT_THAT(st, StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(std::string(st.message()), HasSubstr("rewards"));
}

// Issue 25: the interval columns, named as the finite `reward eval` output.
TEST(WriteEvaluatedPoints, WithIntervalsAddsLowerAndUpperColumns) {
  const Matrix states = (Matrix(2, 1) << 1, 3).finished();
  const Matrix actions = (Matrix(2, 1) << -1, 0.5).finished();
  const Vector rewards = (Vector(2) << 0.25, 0.5).finished();
  const Vector lower = (Vector(2) << 0.125, 0.375).finished();
  const Vector upper = (Vector(2) << 0.5, 0.75).finished();
  std::ostringstream out;
  ASSERT_TRUE(WriteEvaluatedPoints(states, actions, rewards, lower, upper, out).ok());
  EXPECT_EQ(out.str(),
            "state_0,action_0,reward,lower,upper\n"
            "1,-1,0.25,0.125,0.5\n"
            "3,0.5,0.5,0.375,0.75\n");
  const absl::Status st = WriteEvaluatedPoints(states, actions, rewards, lower, Vector(1), out);
  EXPECT_THAT(st, StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("lower, upper")));
}

// ---------------------------------------------------------------------------
// Reward model JSON.

// Options with no field at its default, so the round trip shows each one.
KnnRewardOptions ModelOptions(bool penalty) {
  return {.num_neighbors = 3,
          .state_bandwidth = 0.7,
          .action_bandwidth = 1.3,
          .penalty = {.enabled = penalty, .alpha = 0.3, .bandwidth = 0.9, .num_neighbors = 4}};
}

KnnRewardModel RandomModel(bool penalty, uint64_t seed = 5) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 2.0);
  const int n = 40;
  Matrix states(n, 2), actions(n, 1);
  Vector values(n);
  for (int i = 0; i < n; ++i) {
    states(i, 0) = normal(rng);
    states(i, 1) = normal(rng);
    actions(i, 0) = normal(rng);
    values(i) = normal(rng) / 7.0;
  }
  auto model = KnnRewardModel::Create(states, actions, values, ModelOptions(penalty));
  EXPECT_TRUE(model.ok()) << model.status();
  return *model;
}

void ExpectSameEvaluations(const KnnRewardModel& a, const KnnRewardModel& b) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> normal(0.0, 3.0);
  Matrix states(200, 2), actions(200, 1);
  for (Eigen::Index i = 0; i < 200; ++i) {
    states(i, 0) = normal(rng);
    states(i, 1) = normal(rng);
    actions(i, 0) = normal(rng);
  }
  const auto ra = a.Evaluate(states, actions);
  const auto rb = b.Evaluate(states, actions);
  ASSERT_TRUE(ra.ok() && rb.ok());
  ExpectSameBits(*ra, *rb, "Evaluate");
}

TEST(RewardModelJson, RoundTripKeepsFieldsAndEvaluations) {
  for (bool penalty : {false, true}) {
    const KnnRewardModel model = RandomModel(penalty);
    const Json json = Json::parse(RewardModelToJson(model).dump(2));
    EXPECT_EQ(json["format"], "crirl.knn_reward_model.v1");
    EXPECT_EQ(json["support_states"].size(), 40u);
    const auto back = RewardModelFromJson(json);
    ASSERT_TRUE(back.ok()) << back.status();
    ExpectSameBits(model.support_states(), back->support_states(), "support_states");
    ExpectSameBits(model.support_actions(), back->support_actions(), "support_actions");
    ExpectSameBits(model.rewards(), back->rewards(), "values");
    const KnnRewardOptions& o = back->options();
    const KnnRewardOptions expected = ModelOptions(penalty);
    EXPECT_EQ(o.num_neighbors, expected.num_neighbors);
    EXPECT_EQ(o.state_bandwidth, expected.state_bandwidth);
    EXPECT_EQ(o.action_bandwidth, expected.action_bandwidth);
    EXPECT_EQ(o.penalty.enabled, expected.penalty.enabled);
    EXPECT_EQ(o.penalty.alpha, expected.penalty.alpha);
    EXPECT_EQ(o.penalty.bandwidth, expected.penalty.bandwidth);
    EXPECT_EQ(o.penalty.num_neighbors, expected.penalty.num_neighbors);
    EXPECT_TRUE(SameBits(model.penalty_normalizer(), back->penalty_normalizer()));
    ExpectSameEvaluations(model, *back);
  }
}

TEST(RewardModelJson, FileRoundTrip) {
  const KnnRewardModel model = RandomModel(true, 9);
  const std::string path = ProcessTempFile("model.json");
  ASSERT_TRUE(WriteRewardModelJson(model, path).ok());
  const auto back = ReadRewardModelJson(path);
  ASSERT_TRUE(back.ok()) << back.status();
  ExpectSameEvaluations(model, *back);
  std::filesystem::remove(path);
  EXPECT_THAT(ReadRewardModelJson(path).status(), StatusIs(absl::StatusCode::kNotFound));
  EXPECT_EQ(WriteRewardModelJson(model, "/nonexistent-dir/m.json").code(),
            absl::StatusCode::kNotFound);
}

TEST(RewardModelJson, TerminalRewardsRoundTrip) {
  for (bool with_other : {false, true}) {
    KnnTerminalRewards t{.continuing_offset = -1.0,
                         .absorbing_constant = 1.0 / 3.0,
                         .absorbing_replaces_pair_reward = !with_other};
    if (with_other) t.other_terminal_constant = -19.000000000000004;
    const auto model = RandomModel(true).WithTerminal(t);
    ASSERT_TRUE(model.ok());
    const Json json = Json::parse(RewardModelToJson(*model).dump(2));
    EXPECT_EQ(json["terminal"].contains("other_terminal_constant"), with_other);
    const auto back = RewardModelFromJson(json);
    ASSERT_TRUE(back.ok()) << back.status();
    ASSERT_TRUE(back->terminal().has_value());
    EXPECT_TRUE(SameBits(back->terminal()->continuing_offset, t.continuing_offset));
    EXPECT_TRUE(SameBits(back->terminal()->absorbing_constant, t.absorbing_constant));
    EXPECT_EQ(back->terminal()->absorbing_replaces_pair_reward, !with_other);
    EXPECT_EQ(back->terminal()->other_terminal_constant, t.other_terminal_constant);
  }
  // A model without terminal rewards writes no "terminal" key (the format
  // of every model written before issue 23).
  EXPECT_FALSE(RewardModelToJson(RandomModel(false)).contains("terminal"));
  Json bad = RewardModelToJson(*RandomModel(false).WithTerminal(KnnTerminalRewards{}));
  bad["terminal"].erase("absorbing_constant");
  ExpectInvalid(RewardModelFromJson(bad), {"model.terminal.absorbing_constant: missing"});
  bad["terminal"]["absorbing_constant"] = "x";
  ExpectInvalid(RewardModelFromJson(bad), {"model.terminal.absorbing_constant: expected a number"});
  bad["terminal"] = 3;
  ExpectInvalid(RewardModelFromJson(bad), {"model.terminal: expected an object"});
}

// A model file written by crirl before issue 23 (`crirl car generate
// --episodes 2 --grid 41 --seed 3`, `crirl solve --gamma 0.95 --sigma 4
// --model` at 1c0495e) still loads, has no terminal rewards, and evaluates
// to what that build's `crirl reward eval-model` printed.
TEST(RewardModelJson, ModelWrittenBeforeTerminalRewardsStillLoads) {
  const auto model = ReadRewardModelJson(std::string(CRIRL_SOURCE_DIR) +
                                         "/tests/core/formats/testdata/"
                                         "knn_model_before_issue23.json");
  ASSERT_TRUE(model.ok()) << model.status();
  EXPECT_FALSE(model->terminal().has_value());
  EXPECT_EQ(model->num_support(), 80);
  const Matrix states =
      (Matrix(5, 2) << -0.5, 0, -0.5, 0, 0.2, 1.5, 0.9, 2.1, 1.2, 0.5).finished();
  const Matrix actions = (Matrix(5, 1) << 4, -4, 4, -4, 4).finished();
  const Vector printed = (Vector(5) << -0.0040019148087508255, -0.002078822291135665,
                          0.04668594069212708, 0.005049555319348172, -0.09309419549218483)
                             .finished();
  const auto r = model->Evaluate(states, actions);
  ASSERT_TRUE(r.ok());
  ExpectSameBits(*r, printed, "Evaluate");
  const std::vector<TransitionEnd> ends(5, TransitionEnd::kAbsorbing);
  const auto rt = model->EvaluateTransitions(states, actions, ends);
  ASSERT_TRUE(rt.ok());
  ExpectSameBits(*rt, printed, "EvaluateTransitions");
}

// Each case edits a valid model document and names the expected message.
struct BadModelCase {
  const char* expected;
  std::function<void(Json&)> edit;
};

TEST(RewardModelJson, ValidationNamesTheJsonPath) {
  const Json valid = RewardModelToJson(RandomModel(false));
  const BadModelCase cases[] = {
      {"model.format: expected \"crirl.knn_reward_model.v1\", got \"v0\"",
       [](Json& j) { j["format"] = "v0"; }},
      {"model.format: missing", [](Json& j) { j.erase("format"); }},
      {"model.state_dim: must be >= 1, got 0", [](Json& j) { j["state_dim"] = 0; }},
      {"model.state_dim: expected an integer, got string", [](Json& j) { j["state_dim"] = "2"; }},
      {"model.action_dim: expected an integer, got a non-integer number",
       [](Json& j) { j["action_dim"] = 1.5; }},
      {"model.action_dim: is out of range for a 32-bit integer",
       [](Json& j) { j["action_dim"] = uint64_t{10000000000000000000u}; }},
      {"model.support_states: missing", [](Json& j) { j.erase("support_states"); }},
      {"model.support_states: expected an array of arrays, got object",
       [](Json& j) { j["support_states"] = Json::object(); }},
      {"model.support_states: has no rows", [](Json& j) { j["support_states"] = Json::array(); }},
      {"model.support_states[1]: 1 values, expected state_dim = 2",
       [](Json& j) { j["support_states"][1] = {1.0}; }},
      {"model.support_states[2]: expected an array, got an integer",
       [](Json& j) { j["support_states"][2] = 3; }},
      {"model.support_states[0][1]: expected a number, got null",
       [](Json& j) { j["support_states"][0][1] = nullptr; }},
      {"model.support_actions: 39 rows, expected 40 (the rows of model.support_states)",
       [](Json& j) { j["support_actions"].erase(0); }},
      {"model.support_actions[3][0]: expected a number, got boolean",
       [](Json& j) { j["support_actions"][3][0] = true; }},
      {"model.values: 41 values, expected 40", [](Json& j) { j["values"].push_back(1.0); }},
      {"model.values: expected an array of numbers, got an integer",
       [](Json& j) { j["values"] = 1; }},
      {"model.values[5]: expected a number, got string", [](Json& j) { j["values"][5] = "x"; }},
      {"model.values[6]: must be finite",
       [](Json& j) { j["values"][6] = std::numeric_limits<double>::infinity(); }},
      {"model.kernel: missing", [](Json& j) { j.erase("kernel"); }},
      {"model.kernel: expected an object, got array", [](Json& j) { j["kernel"] = {1, 2}; }},
      {"model.kernel.num_neighbors: must be >= 1, got 0",
       [](Json& j) { j["kernel"]["num_neighbors"] = 0; }},
      {"model.kernel.state_bandwidth: must be > 0, got 0",
       [](Json& j) { j["kernel"]["state_bandwidth"] = 0; }},
      {"model.kernel.action_bandwidth: must be > 0, got -1",
       [](Json& j) { j["kernel"]["action_bandwidth"] = -1.0; }},
      {"model.kernel.action_bandwidth: missing",
       [](Json& j) { j["kernel"].erase("action_bandwidth"); }},
      {"model.penalty: missing", [](Json& j) { j.erase("penalty"); }},
      {"model.penalty.enabled: expected true or false, got string",
       [](Json& j) { j["penalty"]["enabled"] = "yes"; }},
      {"model.penalty.alpha: must be in [0, 1], got 1.5",
       [](Json& j) { j["penalty"]["alpha"] = 1.5; }},
      {"model.penalty.bandwidth: must be > 0, got -2",
       [](Json& j) { j["penalty"]["bandwidth"] = -2; }},
      {"model.penalty.num_neighbors: expected an integer, got null",
       [](Json& j) { j["penalty"]["num_neighbors"] = nullptr; }},
  };
  for (const BadModelCase& c : cases) {
    Json json = valid;
    c.edit(json);
    ExpectInvalid(RewardModelFromJson(json), {c.expected});
  }
  ExpectInvalid(RewardModelFromJson(Json::array()), {"model: expected an object, got array"});
  ExpectInvalid(RewardModelFromJson(valid.at("kernel"), "doc.m"), {"doc.m.format: missing"});
}

TEST(RewardModelJson, DocumentErrorsStartWithTheSource) {
  auto read = [](const std::string& text) {
    std::istringstream in(text);
    return ReadRewardModelJson(in, "m.json");
  };
  ExpectInvalid(read("{\"format\": "), {"m.json: not valid JSON: parse error at line 1"});
  ExpectInvalid(read(""), {"m.json: not valid JSON"});
  ExpectInvalid(read("[1, 2]"), {"m.json: format: expected \"crirl.knn_reward_model.v1\"",
                                 "got no format"});
  ExpectInvalid(read("{\"format\": \"crirl.finite_result.v1\"}"),
                {"m.json: format:", "got \"crirl.finite_result.v1\""});
  ExpectInvalid(read("{\"format\": \"crirl.continuous_result.v1\"}"), {"m.json: model: missing"});
  Json model = RewardModelToJson(RandomModel(false));
  model["kernel"]["state_bandwidth"] = 0;
  ExpectInvalid(read(model.dump()), {"m.json: model.kernel.state_bandwidth: must be > 0"});
  // A literal too large for a double.
  std::string text = RewardModelToJson(RandomModel(false)).dump();
  const size_t at = text.find("\"state_bandwidth\":") + std::strlen("\"state_bandwidth\":");
  text.replace(at, text.find('}', at) - at, "1e400");
  ExpectInvalid(read(text), {"m.json: not valid JSON: number overflow parsing '1e400'"});
}

// Issue 25: a continuous result document's "bootstrap" block comes with
// the model, one interval per support point (null = NaN); a model document
// has none.
TEST(RewardModelFile, ReadsTheSupportIntervalsOfAResultDocument) {
  const KnnRewardModel model = RandomModel(true);
  const Eigen::Index n = model.num_support();
  BootstrapIntervals b;
  b.replicates = 4;
  b.level = 0.8;
  b.lower = Vector::LinSpaced(n, -1.0, 0.0);
  b.upper = Vector::LinSpaced(n, 0.0, 1.0);
  b.visited = Vector::Constant(n, 0.75);
  b.lower(3) = std::numeric_limits<double>::quiet_NaN();
  Json doc = {{"format", "crirl.continuous_result.v1"},
              {"model", RewardModelToJson(model)},
              {"bootstrap", BootstrapToJson(b, nullptr, nullptr)}};
  auto read = [](const Json& j) {
    std::istringstream in(j.dump());
    return ReadRewardModelFile(in, "r.json");
  };
  const auto file = read(doc);
  ASSERT_TRUE(file.ok()) << file.status();
  ASSERT_TRUE(file->bootstrap.has_value());
  EXPECT_EQ(file->bootstrap->replicates, 4);
  EXPECT_EQ(file->bootstrap->level, 0.8);
  EXPECT_TRUE(std::isnan(file->bootstrap->lower(3)));
  b.lower(3) = file->bootstrap->lower(3);
  ExpectSameBits(file->bootstrap->lower, b.lower, "lower");
  ExpectSameBits(file->bootstrap->upper, b.upper, "upper");
  ExpectSameBits(file->bootstrap->visited, b.visited, "visited");
  ExpectSameEvaluations(file->model, model);

  Json short_block = doc;
  short_block["bootstrap"]["support"].erase(0);
  ExpectInvalid(read(short_block),
                {"r.json: bootstrap.support: ", "entries, expected 40 (one per support point)"});
  Json bad_entry = doc;
  bad_entry["bootstrap"]["support"][2]["upper"] = "high";
  ExpectInvalid(read(bad_entry),
                {"r.json: bootstrap.support[2].upper: expected a number or null"});
  doc.erase("bootstrap");
  const auto plain = read(doc);
  ASSERT_TRUE(plain.ok()) << plain.status();
  EXPECT_FALSE(plain->bootstrap.has_value());
  const auto model_only = read(RewardModelToJson(model));
  ASSERT_TRUE(model_only.ok()) << model_only.status();
  EXPECT_FALSE(model_only->bootstrap.has_value());
}

// ---------------------------------------------------------------------------
// Continuous result JSON.

TEST(ContinuousResultJson, HoldsTheModelAndReadsBackAsOne) {
  const auto data = testutil::SampleLqgExpert(lqg::Spec1D(), 1.0, /*num_episodes=*/3, /*seed=*/2);
  ASSERT_TRUE(data.ok()) << data.status();
  const auto result = SolveContinuous(*data, ContinuousCrIrlOptions{});
  ASSERT_TRUE(result.ok()) << result.status();

  const Json json = ContinuousResultToJson(*result);
  EXPECT_EQ(json["format"], "crirl.continuous_result.v1");
  EXPECT_EQ(json["summary"]["policy"]["model"], "gaussian-linear");
  EXPECT_EQ(json["summary"]["data"]["num_steps"], 300);
  ASSERT_EQ(json["theta"].size(), 1u);
  EXPECT_TRUE(SameBits(json["theta"][0].get<double>(), result->theta(0)));
  EXPECT_TRUE(SameBits(json["value_bandwidth"].get<double>(), result->value_bandwidth));
  EXPECT_EQ(json["model"]["values"].size(), 300u);

  const std::string path = ProcessTempFile("result.json");
  ASSERT_TRUE(WriteContinuousResultJson(*result, path).ok());
  const auto model = ReadRewardModelJson(path);
  ASSERT_TRUE(model.ok()) << model.status();
  const Matrix states = data->StackedStates();
  const Matrix actions = data->StackedActions();
  const auto original = result->model->Evaluate(states, actions);
  const auto back = model->Evaluate(states, actions);
  ASSERT_TRUE(original.ok() && back.ok());
  ExpectSameBits(*original, *back, "Evaluate");
  std::filesystem::remove(path);

  ContinuousCrIrlResult no_model = *result;
  no_model.model.reset();
  EXPECT_THAT(WriteContinuousResultJson(no_model, path), StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_TRUE(ContinuousResultToJson(no_model)["model"].is_null());
}

// Issue 23: the generalize summary and the held-out diagnostic.
TEST(ContinuousResultJson, HasTheGeneralizationAndTheHeldOutDiagnostic) {
  const auto data = testutil::SampleLqgExpert(lqg::Spec1D(), 1.0, /*num_episodes=*/6, /*seed=*/3);
  ASSERT_TRUE(data.ok()) << data.status();
  ContinuousCrIrlOptions o;
  o.generalize.method = Generalization::kRewardBasisScaled;
  const auto result = SolveContinuous(*data, o);
  ASSERT_TRUE(result.ok()) << result.status();
  const Json json = ContinuousResultToJson(*result);
  const Json& g = json["summary"]["generalization"];
  EXPECT_EQ(g["method"], "reward-basis-scaled");
  EXPECT_EQ(g["basis_size"], 25);
  EXPECT_EQ(g["constraint_rank"], 1);
  EXPECT_TRUE(SameBits(g["extension_action_bandwidth"].get<double>(),
                       result->model->options().action_bandwidth));
  const Json& h = json["summary"]["holdout"];
  const HoldoutDiagnostic& d = *result->summary.holdout;
  EXPECT_EQ(h["folds"], 2);
  ASSERT_EQ(h["heldout_gradient"].size(), 1u);
  EXPECT_TRUE(SameBits(h["heldout_gradient"][0].get<double>(), d.heldout_gradient(0)));
  EXPECT_TRUE(SameBits(h["in_sample_gradient"][0].get<double>(), d.in_sample_gradient(0)));
  EXPECT_TRUE(
      SameBits(h["heldout_hessian_eigenvalues"][0].get<double>(), d.heldout_hessian_eigenvalues(0)));
  EXPECT_EQ(h["optimum_at_expert"], d.optimum_at_expert);
  EXPECT_EQ(h["verdict"], d.verdict);
  EXPECT_EQ(h["heldout_step_norm"].is_null(), !std::isfinite(d.heldout_step_norm));
  // Without the diagnostic and with the thesis's algorithm, neither key.
  o.generalize.method = Generalization::kNone;
  o.holdout.folds = 0;
  const auto plain = SolveContinuous(*data, o);
  ASSERT_TRUE(plain.ok());
  const Json p = ContinuousResultToJson(*plain);
  EXPECT_FALSE(p["summary"].contains("generalization"));
  EXPECT_FALSE(p["summary"].contains("holdout"));
}

}  // namespace
}  // namespace crirl::formats
