#include "core/formats/csv.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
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

// Bitwise equality of doubles (distinguishes -0.0 from 0.0).
absl::StatusOr<FiniteDataset> ParseTrajectories(const std::string& text,
                                                const TrajectoryCsvOptions& options = {}) {
  std::istringstream in(text);
  return ReadFiniteTrajectories(in, "demo.csv", options);
}

absl::StatusOr<Matrix> ParseFeatures(const std::string& text, int32_t num_states = 0) {
  std::istringstream in(text);
  return ReadStateFeatures(in, "features.csv", num_states);
}

absl::StatusOr<Vector> ParseTheta(const std::string& text) {
  std::istringstream in(text);
  return ReadTheta(in, "theta.csv");
}


std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

FiniteDataset SampleDataset(bool with_rewards) {
  FiniteDataset dataset;
  const double rewards[] = {0.1, -1.0 / 3.0, 1e-310, 6.02214076e23, -0.0,
                            std::numeric_limits<double>::denorm_min(),
                            std::numeric_limits<double>::max(), 2.0 / 7.0};
  int k = 0;
  for (int e = 0; e < 3; ++e) {
    Episode episode;
    episode.terminated = (e != 1);
    for (int t = 0; t < e + 2; ++t) {
      Step step;
      step.state = (e * 7 + t * 3) % 11;
      step.action = (e + t) % 4;
      if (with_rewards) step.reward = rewards[k++ % 8];
      episode.steps.push_back(step);
    }
    dataset.episodes.push_back(episode);
  }
  return dataset;
}

// ---------------------------------------------------------------------------
// What every reader does alike: a text without data rows is INVALID_ARGUMENT,
// a missing path NOT_FOUND naming the path.

struct NoDataText {
  std::string text;
  std::vector<std::string> parts;  // each in the error message
};

struct ReaderCase {
  std::string name;
  std::function<absl::Status(const std::string& text)> parse;
  std::function<absl::Status(const std::string& path)> read;
  std::string missing_file;
  std::vector<NoDataText> no_data;
};

void PrintTo(const ReaderCase& c, std::ostream* os) { *os << c.name; }

class EveryReaderTest : public ::testing::TestWithParam<ReaderCase> {};

TEST_P(EveryReaderTest, TextWithoutDataRowsRejected) {
  for (const NoDataText& c : GetParam().no_data) {
    const absl::Status status = GetParam().parse(c.text);
    for (const std::string& part : c.parts) ExpectInvalid(status, part);
  }
}

TEST_P(EveryReaderTest, PathNotFound) {
  const std::string path = ProcessTempFile(GetParam().missing_file);
  EXPECT_THAT(GetParam().read(path), StatusIs(absl::StatusCode::kNotFound, HasSubstr(path)));
}

INSTANTIATE_TEST_SUITE_P(
    Csv, EveryReaderTest,
    ::testing::Values(
        ReaderCase{"FiniteTrajectories",
                   [](const std::string& text) { return ParseTrajectories(text).status(); },
                   [](const std::string& path) { return ReadFiniteTrajectories(path).status(); },
                   "does_not_exist.csv",
                   {{"", {"demo.csv", "no data rows"}},
                    {"# only a comment\n\n", {"no data rows"}},
                    {"episode,t,state,action\n", {"demo.csv", "no data rows"}},
                    {"episode,t,state,action\r\n\r\n# x\r\n", {"no data rows"}}}},
        ReaderCase{"StateFeatures",
                   [](const std::string& text) { return ParseFeatures(text).status(); },
                   [](const std::string& path) { return ReadStateFeatures(path).status(); },
                   "missing_features.csv",
                   {{"", {"features.csv", "no data rows"}},
                    {"state,f0\n", {"features.csv", "no data rows"}}}},
        ReaderCase{"Theta", [](const std::string& text) { return ParseTheta(text).status(); },
                   [](const std::string& path) { return ReadTheta(path).status(); },
                   "missing_theta.csv",
                   {{"", {"theta.csv", "no data rows"}},
                    {"# nothing\n\n", {"theta.csv", "no data rows"}}}}),
    [](const ::testing::TestParamInfo<ReaderCase>& info) { return info.param.name; });

// ---------------------------------------------------------------------------
// Trajectories: reading.

// The read succeeded with one episode per flag, terminated as the flag says.
void ExpectTerminated(const absl::StatusOr<FiniteDataset>& result,
                      const std::vector<bool>& terminated) {
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_EQ(result->episodes.size(), terminated.size());
  for (size_t e = 0; e < terminated.size(); ++e) {
    EXPECT_EQ(result->episodes[e].terminated, terminated[e]) << "episode " << e;
  }
}

TEST(ReadFiniteTrajectoriesTest, ParsesAllColumns) {
  const auto result = ParseTrajectories(
      "episode,t,state,action,reward,done\n"
      "7,0,0,1,0.5,0\n"
      "7,1,2,0,-1.25,1\n"
      "3,0,4,1,2,0\n",
      {.num_states = 5, .num_actions = 2, .gamma = 0.9});
  ASSERT_TRUE(result.ok()) << result.status();
  const FiniteDataset& d = *result;
  EXPECT_EQ(d.num_states, 5);
  EXPECT_EQ(d.num_actions, 2);
  EXPECT_EQ(d.gamma, 0.9);
  ASSERT_EQ(d.episodes.size(), 2u);
  ASSERT_EQ(d.episodes[0].steps.size(), 2u);
  EXPECT_TRUE(d.episodes[0].terminated);
  EXPECT_EQ(d.episodes[0].steps[1].state, 2);
  EXPECT_EQ(d.episodes[0].steps[1].action, 0);
  EXPECT_EQ(d.episodes[0].steps[1].reward, -1.25);
  ASSERT_EQ(d.episodes[1].steps.size(), 1u);
  EXPECT_FALSE(d.episodes[1].terminated);
  EXPECT_EQ(d.episodes[1].steps[0].state, 4);
  EXPECT_EQ(d.episodes[1].steps[0].reward, 2.0);
}

TEST(ReadFiniteTrajectoriesTest, GammaZeroKeepsDefault) {
  const auto result = ParseTrajectories("episode,t,state,action\n0,0,1,1\n");
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->gamma, FiniteDataset().gamma);
  EXPECT_EQ(result->num_states, 0);
  EXPECT_EQ(result->num_actions, 0);
}

TEST(ReadFiniteTrajectoriesTest, ColumnsInAnotherOrder) {
  const auto result = ParseTrajectories(
      "done,action,reward,state,t,episode\n"
      "0,1,0.25,3,0,0\n"
      "1,0,0.75,2,1,0\n");
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_EQ(result->episodes.size(), 1u);
  const Episode& e = result->episodes[0];
  ASSERT_EQ(e.steps.size(), 2u);
  EXPECT_TRUE(e.terminated);
  EXPECT_EQ(e.steps[0].state, 3);
  EXPECT_EQ(e.steps[0].action, 1);
  EXPECT_EQ(e.steps[0].reward, 0.25);
  EXPECT_EQ(e.steps[1].state, 2);
  EXPECT_EQ(e.steps[1].action, 0);
  EXPECT_EQ(e.steps[1].reward, 0.75);
}

TEST(ReadFiniteTrajectoriesTest, MissingOptionalColumns) {
  const auto result = ParseTrajectories(
      "episode,t,state,action\n"
      "0,0,1,2\n"
      "0,1,3,0\n"
      "1,0,5,1\n");
  ASSERT_NO_FATAL_FAILURE(ExpectTerminated(result, {false, false}));
  EXPECT_FALSE(result->HasRewards());
  EXPECT_TRUE(std::isnan(result->episodes[0].steps[0].reward));
  EXPECT_EQ(result->episodes[1].steps[0].state, 5);
}

TEST(ReadFiniteTrajectoriesTest, OnlyDoneOptionalColumn) {
  const auto result = ParseTrajectories("episode,t,state,action,done\n0,0,1,2,1\n");
  ASSERT_NO_FATAL_FAILURE(ExpectTerminated(result, {true}));
  EXPECT_FALSE(result->HasRewards());
}

TEST(ReadFiniteTrajectoriesTest, CrlfCommentsBlankLinesAndWhitespace) {
  const auto result = ParseTrajectories(
      "\xEF\xBB\xBF# exported by a tool\r\n"
      "\r\n"
      "episode, t ,state,action,reward,done  \r\n"
      "0,0,1,1,0.5,0\r\n"
      "   \r\n"
      "# a comment between rows\r\n"
      " 0 , 1 , 2 , 0 , 1e-3 , 1 \t\r\n"
      "\r\n");
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_EQ(result->episodes.size(), 1u);
  ASSERT_EQ(result->episodes[0].steps.size(), 2u);
  EXPECT_TRUE(result->episodes[0].terminated);
  EXPECT_EQ(result->episodes[0].steps[1].state, 2);
  EXPECT_EQ(result->episodes[0].steps[1].reward, 1e-3);
}

TEST(ReadFiniteTrajectoriesTest, LineNumbersCountCommentsAndBlankLines) {
  ExpectInvalid(ParseTrajectories("# c\n\nepisode,t,state,action\r\n\r\n0,0,x,1\r\n"),
                {"demo.csv:5:3 (state)", "\"x\" is not an integer"});
}

TEST(ReadFiniteTrajectoriesTest, UnknownColumn) {
  ExpectInvalid(ParseTrajectories("episode,t,state,action,value\n0,0,0,0,1\n"),
                {"demo.csv:1:5 (value)", "unknown column \"value\""});
}

TEST(ReadFiniteTrajectoriesTest, MissingHeaderHinted) {
  ExpectInvalid(ParseTrajectories("0,0,1,1\n0,1,2,0\n"),
                {"demo.csv:1:1 (0)", "unknown column", "header"});
}

TEST(ReadFiniteTrajectoriesTest, DuplicateColumn) {
  ExpectInvalid(ParseTrajectories("episode,t,state,action,state\n0,0,0,0,0\n"),
                {"demo.csv:1:5 (state)", "duplicate column \"state\"", "column 3"});
}

TEST(ReadFiniteTrajectoriesTest, MissingRequiredColumn) {
  ExpectInvalid(ParseTrajectories("episode,t,state,reward\n0,0,0,1\n"),
                {"demo.csv:1:1", "missing the required column \"action\""});
}

TEST(ReadFiniteTrajectoriesTest, EmptyColumnName) {
  ExpectInvalid(ParseTrajectories("episode,t,state,action,\n0,0,0,0,\n"),
                {"demo.csv:1:5", "empty column name"});
}

TEST(ReadFiniteTrajectoriesTest, WrongFieldCount) {
  ExpectInvalid(ParseTrajectories("episode,t,state,action,done\n0,0,1\n"),
                {"demo.csv:2:4 (action)", "missing field", "3 fields", "header has 5"});
  ExpectInvalid(ParseTrajectories("episode,t,state,action\n0,0,1,1\n0,1,1,1,1\n"),
                {"demo.csv:3:5", "extra field"});
}

TEST(ReadFiniteTrajectoriesTest, NonIntegerState) {
  ExpectInvalid(ParseTrajectories("episode,t,state,action\n0,0,3.5,1\n"),
                {"demo.csv:2:3 (state)", "\"3.5\" is not an integer"});
}

TEST(ReadFiniteTrajectoriesTest, NonIntegerFields) {
  ExpectInvalid(ParseTrajectories("episode,t,state,action\nA,0,1,1\n"),
                {"demo.csv:2:1 (episode)", "\"A\" is not an integer"});
  ExpectInvalid(ParseTrajectories("episode,t,state,action\n0,1e0,1,1\n"),
                {"demo.csv:2:2 (t)", "not an integer"});
  ExpectInvalid(ParseTrajectories("episode,t,state,action\n0,0,1,\n"),
                {"demo.csv:2:4 (action)", "\"\" is not an integer"});
  ExpectInvalid(ParseTrajectories("episode,t,state,action\n0,0,1,2x\n"),
                {"demo.csv:2:4 (action)", "\"2x\" is not an integer"});
  ExpectInvalid(ParseTrajectories("episode,t,state,action\n0,0,3000000000,1\n"),
                {"demo.csv:2:3 (state)", "out of range"});
}

TEST(ReadFiniteTrajectoriesTest, NegativeId) {
  ExpectInvalid(ParseTrajectories("action,state,t,episode\n-1,0,0,0\n"),
                {"demo.csv:2:1 (action)", "-1 is negative"});
}

TEST(ReadFiniteTrajectoriesTest, RewardNanRejected) {
  ExpectInvalid(ParseTrajectories("episode,t,state,action,reward\n0,0,1,1,nan\n"),
                {"demo.csv:2:5 (reward)", "\"nan\"", "finite"});
  ExpectInvalid(ParseTrajectories("episode,t,state,action,reward\n0,0,1,1,-inf\n"),
                {"demo.csv:2:5 (reward)", "finite"});
  ExpectInvalid(ParseTrajectories("episode,t,state,action,reward\n0,0,1,1,abc\n"),
                {"demo.csv:2:5 (reward)", "\"abc\" is not a number"});
  ExpectInvalid(ParseTrajectories("episode,t,state,action,reward\n0,0,1,1,\n"),
                {"demo.csv:2:5 (reward)", "is not a number"});
  ExpectInvalid(ParseTrajectories("episode,t,state,action,reward\n0,0,1,1,1e999\n"),
                {"demo.csv:2:5 (reward)", "out of the range"});
}

TEST(ReadFiniteTrajectoriesTest, DoneMustBeZeroOrOne) {
  ExpectInvalid(ParseTrajectories("episode,t,state,action,done\n0,0,1,1,2\n"),
                {"demo.csv:2:5 (done)", "\"2\" is not 0 or 1"});
  ExpectInvalid(ParseTrajectories("episode,t,state,action,done\n0,0,1,1,true\n"),
                {"demo.csv:2:5 (done)", "\"true\" is not 0 or 1"});
}

TEST(ReadFiniteTrajectoriesTest, DoneOnNonFinalRowRejected) {
  ExpectInvalid(ParseTrajectories("episode,t,state,action,done\n"
                                  "0,0,1,1,0\n"
                                  "0,1,2,1,1\n"
                                  "0,2,3,1,0\n"),
                {"demo.csv:3:5 (done)", "not the last of episode 0", "line 4"});
}

TEST(ReadFiniteTrajectoriesTest, DoneOnLastRowOfEachEpisode) {
  const auto result = ParseTrajectories("episode,t,state,action,done\n"
                                        "0,0,1,1,1\n"
                                        "1,0,2,1,1\n"
                                        "2,0,2,1,0\n");
  ExpectTerminated(result, {true, true, false});
}

TEST(ReadFiniteTrajectoriesTest, NonContiguousEpisodeRejected) {
  ExpectInvalid(ParseTrajectories("episode,t,state,action\n"
                                  "0,0,1,1\n"
                                  "0,1,1,1\n"
                                  "1,0,1,1\n"
                                  "0,0,1,1\n"),
                {"demo.csv:5:1 (episode)", "episode 0 reappears after episode 1", "line 3"});
}

TEST(ReadFiniteTrajectoriesTest, TimeGapRejected) {
  ExpectInvalid(ParseTrajectories("episode,t,state,action\n"
                                  "0,0,1,1\n"
                                  "0,1,1,1\n"
                                  "0,3,1,1\n"),
                {"demo.csv:4:2 (t)", "expected t = 2", "got 3"});
}

TEST(ReadFiniteTrajectoriesTest, EpisodeMustStartAtTimeZero) {
  ExpectInvalid(ParseTrajectories("t,episode,state,action\n"
                                  "0,0,1,1\n"
                                  "1,5,1,1\n"),
                {"demo.csv:3:1 (t)", "expected t = 0", "episode 5", "got 1"});
}

TEST(ReadFiniteTrajectoriesTest, StateOutOfRangeWhenNumStatesGiven) {
  const std::string text = "episode,t,state,action\n0,0,1,1\n0,1,5,1\n";
  const auto result = ParseTrajectories(text, {.num_states = 5, .num_actions = 2});
  ExpectInvalid(result, {"state", "demo.csv:3:3 (state)", "out of range [0, 5)"});
  // Without num_states the same data is fine.
  EXPECT_TRUE(ParseTrajectories(text).ok());
}

TEST(ReadFiniteTrajectoriesTest, ActionOutOfRangeWhenNumActionsGiven) {
  ExpectInvalid(ParseTrajectories("episode,t,state,action\n0,0,1,2\n", {.num_actions = 2}),
                {"demo.csv:2:4 (action)", "out of range [0, 2)"});
}

TEST(ReadFiniteTrajectoriesTest, ValidateDatasetErrorsArePrefixedWithSource) {
  ExpectInvalid(ParseTrajectories("episode,t,state,action\n0,0,1,1\n", {.gamma = 1.5}),
                {"demo.csv: ", "gamma"});
  ExpectInvalid(ParseTrajectories("episode,t,state,action\n0,0,1,1\n", {.num_states = -3}),
                {"demo.csv: ", "num_states"});
}

TEST(ReadFiniteTrajectoriesTest, PathErrorsUsePathAsSource) {
  const std::string path = ProcessTempFile("bad_traj.csv");
  {
    std::ofstream out(path, std::ios::binary);
    out << "episode,t,state,action\n0,0,x,1\n";
  }
  ExpectInvalid(ReadFiniteTrajectories(path), {(path + ":2:3 (state)").c_str()});
  std::filesystem::remove(path);
}

// ---------------------------------------------------------------------------
// Trajectories: writing and round trips.

TEST(WriteFiniteTrajectoriesTest, ExactTextWithRewards) {
  FiniteDataset dataset;
  dataset.episodes.push_back({{{1, 0, 0.5}, {2, 1, -0.25}}, true});
  dataset.episodes.push_back({{{3, 1, 0.1}}, false});
  std::ostringstream out;
  ASSERT_TRUE(WriteFiniteTrajectories(dataset, out).ok());
  EXPECT_EQ(out.str(),
            "episode,t,state,action,reward,done\n"
            "0,0,1,0,0.5,0\n"
            "0,1,2,1,-0.25,1\n"
            "1,0,3,1,0.1,0\n");
}

TEST(WriteFiniteTrajectoriesTest, NoRewardColumnWithoutRewards) {
  FiniteDataset dataset;
  Step step;
  step.state = 4;
  step.action = 2;
  dataset.episodes.push_back({{step}, true});
  std::ostringstream out;
  ASSERT_TRUE(WriteFiniteTrajectories(dataset, out).ok());
  EXPECT_EQ(out.str(), "episode,t,state,action,done\n0,0,4,2,1\n");
}

TEST(WriteFiniteTrajectoriesTest, EmptyEpisodeRejected) {
  FiniteDataset dataset;
  dataset.episodes.push_back({{{0, 0, 1.0}}, false});
  dataset.episodes.emplace_back();
  std::ostringstream out;
  const absl::Status status = WriteFiniteTrajectories(dataset, out);
  EXPECT_THAT(status, StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(std::string(status.message()), HasSubstr("episodes[1]"));
}

TEST(WriteFiniteTrajectoriesTest, RoundTripWithRewardsBitIdentical) {
  const FiniteDataset dataset = SampleDataset(/*with_rewards=*/true);
  std::ostringstream out;
  ASSERT_TRUE(WriteFiniteTrajectories(dataset, out).ok());
  std::istringstream in(out.str());
  const auto result = ReadFiniteTrajectories(in, "roundtrip.csv");
  ASSERT_TRUE(result.ok()) << result.status() << "\n" << out.str();
  EXPECT_TRUE(result->HasRewards());
  ExpectSameEpisodes(dataset, *result);
}

TEST(WriteFiniteTrajectoriesTest, RoundTripWithoutRewards) {
  const FiniteDataset dataset = SampleDataset(/*with_rewards=*/false);
  std::ostringstream out;
  ASSERT_TRUE(WriteFiniteTrajectories(dataset, out).ok());
  EXPECT_THAT(out.str(), ::testing::StartsWith("episode,t,state,action,done\n"));
  std::istringstream in(out.str());
  const auto result = ReadFiniteTrajectories(in, "roundtrip.csv");
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_FALSE(result->HasRewards());
  ExpectSameEpisodes(dataset, *result);
}

TEST(WriteFiniteTrajectoriesTest, RoundTripThroughFile) {
  const FiniteDataset dataset = SampleDataset(/*with_rewards=*/true);
  const std::string path = ProcessTempFile("traj_roundtrip.csv");
  ASSERT_TRUE(WriteFiniteTrajectories(dataset, path).ok());
  const auto result =
      ReadFiniteTrajectories(path, {.num_states = 11, .num_actions = 4, .gamma = 0.95});
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->num_states, 11);
  EXPECT_EQ(result->num_actions, 4);
  EXPECT_EQ(result->gamma, 0.95);
  ExpectSameEpisodes(dataset, *result);
  std::filesystem::remove(path);
}

TEST(WriteFiniteTrajectoriesTest, UnwritablePath) {
  const std::string path = ProcessTempFile("no_such_dir/sub/traj.csv");
  EXPECT_THAT(WriteFiniteTrajectories(SampleDataset(true), path),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr(path)));
}

// ---------------------------------------------------------------------------
// State features.

TEST(ReadStateFeaturesTest, StatesInAnyOrder) {
  const auto result = ParseFeatures(
      "state,x,y\r\n"
      "2,0.5,1.5\r\n"
      "# comment\r\n"
      "0,1,2\r\n"
      "1,-3,4e-2\r\n");
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_EQ(result->rows(), 3);
  ASSERT_EQ(result->cols(), 2);
  EXPECT_EQ((*result)(0, 0), 1.0);
  EXPECT_EQ((*result)(0, 1), 2.0);
  EXPECT_EQ((*result)(1, 0), -3.0);
  EXPECT_EQ((*result)(1, 1), 4e-2);
  EXPECT_EQ((*result)(2, 0), 0.5);
  EXPECT_EQ((*result)(2, 1), 1.5);
}

TEST(ReadStateFeaturesTest, ExpectedNumStatesMatches) {
  const auto result = ParseFeatures("state,f0\n1,1\n0,2\n", 2);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->rows(), 2);
}

TEST(ReadStateFeaturesTest, MissingStateNamed) {
  ExpectInvalid(ParseFeatures("state,f0\n0,1\n3,1\n1,1\n"),
                {"features.csv: ", "state 2 has no row"});
}

TEST(ReadStateFeaturesTest, FewerStatesThanExpected) {
  ExpectInvalid(ParseFeatures("state,f0\n0,1\n1,1\n", 4),
                {"features.csv: ", "state 2 has no row", "num_states = 4"});
}

TEST(ReadStateFeaturesTest, StateBeyondExpected) {
  ExpectInvalid(ParseFeatures("state,f0\n0,1\n1,1\n2,1\n", 2),
                {"features.csv:4:1 (state)", "out of range [0, 2)"});
}

TEST(ReadStateFeaturesTest, HugeStateIdReportsMissing) {
  ExpectInvalid(ParseFeatures("state,f0\n0,1\n2000000000,1\n"),
                {"features.csv: ", "state 1 has no row"});
}

TEST(ReadStateFeaturesTest, DuplicateStateRejected) {
  ExpectInvalid(ParseFeatures("state,f0\n0,1\n1,1\n\n0,2\n"),
                {"features.csv:5:1 (state)", "duplicate state 0", "line 2"});
}

TEST(ReadStateFeaturesTest, BadHeader) {
  ExpectInvalid(ParseFeatures("id,f0\n0,1\n"),
                {"features.csv:1:1 (id)", "must be \"state\""});
  ExpectInvalid(ParseFeatures("state\n0\n"), {"features.csv:1:2", "no feature columns"});
  ExpectInvalid(ParseFeatures("0,1.5\n1,2.5\n"), {"features.csv:1:1", "header"});
}

TEST(ReadStateFeaturesTest, BadValues) {
  ExpectInvalid(ParseFeatures("state,speed,angle\n0,1,abc\n"),
                {"features.csv:2:3 (angle)", "\"abc\" is not a number"});
  ExpectInvalid(ParseFeatures("state,speed,angle\n0,nan,1\n"),
                {"features.csv:2:2 (speed)", "finite"});
  ExpectInvalid(ParseFeatures("state,speed,angle\n0.5,1,1\n"),
                {"features.csv:2:1 (state)", "\"0.5\" is not an integer"});
  ExpectInvalid(ParseFeatures("state,speed,angle\n-1,1,1\n"),
                {"features.csv:2:1 (state)", "negative"});
  ExpectInvalid(ParseFeatures("state,speed,angle\n0,1\n"),
                {"features.csv:2:3 (angle)", "missing field"});
  ExpectInvalid(ParseFeatures("state,speed,angle\n0,1,2,3\n"),
                {"features.csv:2:4", "extra field"});
}

Matrix SampleMatrix() {
  Matrix m(4, 3);
  m << 0.1, -1.0 / 3.0, 1e-310,                                             //
      6.02214076e23, -0.0, std::numeric_limits<double>::denorm_min(),      //
      std::numeric_limits<double>::max(), -std::numeric_limits<double>::min(), 2.0 / 7.0,  //
      1.0, 0.0, 123456789.123456789;
  return m;
}

TEST(WriteStateFeaturesTest, ExactText) {
  Matrix m(2, 2);
  m << 1, 0.5, -2, 0.1;
  std::ostringstream out;
  ASSERT_TRUE(WriteStateFeatures(m, out).ok());
  EXPECT_EQ(out.str(), "state,f0,f1\n0,1,0.5\n1,-2,0.1\n");
}

TEST(WriteStateFeaturesTest, RoundTripBitIdentical) {
  const Matrix m = SampleMatrix();
  std::ostringstream out;
  ASSERT_TRUE(WriteStateFeatures(m, out).ok());
  std::istringstream in(out.str());
  const auto result = ReadStateFeatures(in, "rt.csv", 4);
  ASSERT_TRUE(result.ok()) << result.status();
  ExpectSameBits(m, *result);
}

TEST(WriteStateFeaturesTest, RoundTripThroughFile) {
  const Matrix m = SampleMatrix();
  const std::string path = ProcessTempFile("features_roundtrip.csv");
  ASSERT_TRUE(WriteStateFeatures(m, path).ok());
  const auto result = ReadStateFeatures(path);
  ASSERT_TRUE(result.ok()) << result.status();
  ExpectSameBits(m, *result);
  std::filesystem::remove(path);
}

TEST(WriteStateFeaturesTest, RejectsNonFiniteAndEmpty) {
  Matrix m = SampleMatrix();
  m(1, 2) = std::nan("");
  std::ostringstream out;
  EXPECT_THAT(WriteStateFeatures(m, out), StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(WriteStateFeatures(Matrix(3, 0), out), StatusIs(absl::StatusCode::kInvalidArgument));
}

// ---------------------------------------------------------------------------
// Reward table.

TEST(WriteRewardTableTest, ExactText) {
  Matrix r(2, 3);
  r << 0, 1, -1.5, 0.25, 2, 3;
  std::ostringstream out;
  ASSERT_TRUE(WriteRewardTable(r, out).ok());
  EXPECT_EQ(out.str(), "state,a0,a1,a2\n0,0,1,-1.5\n1,0.25,2,3\n");
}

TEST(WriteRewardTableTest, RoundTripViaReadStateFeatures) {
  const Matrix r = SampleMatrix();
  const std::string path = ProcessTempFile("reward_roundtrip.csv");
  ASSERT_TRUE(WriteRewardTable(r, path).ok());
  EXPECT_THAT(ReadAll(path), ::testing::StartsWith("state,a0,a1,a2\n"));
  const auto result = ReadStateFeatures(path, 4);
  ASSERT_TRUE(result.ok()) << result.status();
  ExpectSameBits(r, *result);
  std::filesystem::remove(path);
}

TEST(WriteRewardTableTest, NonFiniteWritten) {
  Matrix r(1, 2);
  r << std::nan(""), -std::numeric_limits<double>::infinity();
  std::ostringstream out;
  ASSERT_TRUE(WriteRewardTable(r, out).ok());
  EXPECT_EQ(out.str(), "state,a0,a1\n0,nan,-inf\n");
}

// ---------------------------------------------------------------------------
// Evaluated (state, action) pairs.

TEST(WriteEvaluatedPairsTest, ExactTextInShortestRoundTripForm) {
  StateActionPairs pairs;
  pairs.states = {0, 7, 3};
  pairs.actions = {2, 0, 5};
  Vector rewards(3);
  rewards << 0.1, -std::numeric_limits<double>::infinity(), std::nan("");
  std::ostringstream out;
  ASSERT_TRUE(WriteEvaluatedPairs(pairs, rewards, out).ok());
  EXPECT_EQ(out.str(), "state,action,reward\n0,2,0.1\n7,0,-inf\n3,5,nan\n");
}

TEST(WriteEvaluatedPairsTest, ReadsBackAsTheQueryPairs) {
  StateActionPairs pairs;
  pairs.states = {4, 1};
  pairs.actions = {0, 3};
  const Vector rewards = Vector::LinSpaced(2, -1.0 / 3.0, 2.0 / 7.0);
  const std::string path = ProcessTempFile("evaluated_pairs.csv");
  ASSERT_TRUE(WriteEvaluatedPairs(pairs, rewards, path).ok());
  // The reward column is the one ReadStateActionPairs refuses; the rest
  // reads back as the pairs that were queried.
  ExpectInvalid(ReadStateActionPairs(path), {"reward"});
  std::ifstream in(path);
  std::string header, first, second;
  std::getline(in, header);
  std::getline(in, first);
  std::getline(in, second);
  EXPECT_EQ(header, "state,action,reward");
  EXPECT_EQ(first, "4,0,-0.3333333333333333");
  EXPECT_EQ(second, "1,3,0.2857142857142857");
  std::filesystem::remove(path);
}

TEST(WriteEvaluatedPairsTest, LengthsThatDisagreeAreInvalid) {
  StateActionPairs pairs;
  pairs.states = {0, 1};
  pairs.actions = {0};
  std::ostringstream out;
  ExpectInvalid(WriteEvaluatedPairs(pairs, Vector::Zero(2), out),
                "rewards: 2 states, 1 actions and 2 rewards");
  pairs.actions = {0, 1};
  ExpectInvalid(WriteEvaluatedPairs(pairs, Vector::Zero(3), out),
                "rewards: 2 states, 2 actions and 3 rewards");
  EXPECT_EQ(out.str(), "");
}

// ---------------------------------------------------------------------------
// Theta.

TEST(ReadThetaTest, OneValuePerLine) {
  const auto result = ParseTheta("# theta\n1.5\n\n-2\r\n3e-1  \n");
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_EQ(result->size(), 3);
  EXPECT_EQ((*result)[0], 1.5);
  EXPECT_EQ((*result)[1], -2.0);
  EXPECT_EQ((*result)[2], 0.3);
}

TEST(ReadThetaTest, MatrixFlattenedRowMajor) {
  const auto result = ParseTheta("1,2,3\r\n4, 5 ,6\r\n");
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_EQ(result->size(), 6);
  for (int i = 0; i < 6; ++i) EXPECT_EQ((*result)[i], i + 1.0);
}

TEST(ReadThetaTest, RaggedRowsRejected) {
  ExpectInvalid(ParseTheta("1,2,3\n# c\n4,5\n"),
                {"theta.csv:3:3", "2 values", "line 1 has 3"});
  ExpectInvalid(ParseTheta("1\n2,3\n"), {"theta.csv:2:2", "2 values"});
}

TEST(ReadThetaTest, NonNumbersRejected) {
  ExpectInvalid(ParseTheta("1,2\n3,x\n"), {"theta.csv:2:2", "\"x\" is not a number"});
  ExpectInvalid(ParseTheta("0.5\nnan\n"), {"theta.csv:2:1", "finite"});
  ExpectInvalid(ParseTheta("1,,2\n"), {"theta.csv:1:2", "\"\" is not a number"});
}

TEST(ReadThetaTest, HeaderNotAllowed) {
  ExpectInvalid(ParseTheta("theta\n1\n2\n"), {"theta.csv:1:1", "no header"});
}

TEST(ReadThetaTest, DirectoryIsNotFound) {
  const auto result = ReadTheta(::testing::TempDir());
  ASSERT_FALSE(result.ok());
  EXPECT_THAT(result.status(), StatusIs(absl::StatusCode::kNotFound));
}

TEST(WriteThetaTest, ExactText) {
  Vector theta(3);
  theta << 0.1, -2, 1e-300;
  std::ostringstream out;
  ASSERT_TRUE(WriteTheta(theta, out).ok());
  EXPECT_EQ(out.str(), "0.1\n-2\n1e-300\n");
}

TEST(WriteThetaTest, RoundTripBitIdentical) {
  Vector theta(9);
  theta << 0.1, -1.0 / 3.0, 1e-310, 6.02214076e23, -0.0,
      std::numeric_limits<double>::denorm_min(), std::numeric_limits<double>::max(),
      -std::numeric_limits<double>::min(), 0.30000000000000004;
  const std::string path = ProcessTempFile("theta_roundtrip.csv");
  ASSERT_TRUE(WriteTheta(theta, path).ok());
  const auto result = ReadTheta(path);
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_EQ(result->size(), theta.size());
  for (Eigen::Index i = 0; i < theta.size(); ++i) {
    EXPECT_TRUE(SameBits(theta[i], (*result)[i])) << i << ": " << (*result)[i];
  }
  std::filesystem::remove(path);
}

TEST(WriteThetaTest, RejectsNonFiniteAndEmpty) {
  std::ostringstream out;
  Vector theta(2);
  theta << 1.0, std::numeric_limits<double>::infinity();
  EXPECT_THAT(WriteTheta(theta, out), StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(WriteTheta(Vector(), out), StatusIs(absl::StatusCode::kInvalidArgument));
}

}  // namespace
}  // namespace crirl::formats
