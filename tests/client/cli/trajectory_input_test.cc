// client/cli/trajectory_input: the --format, --column and --kind flags of
// every command that reads trajectories, and what they read.
#include "client/cli/trajectory_input.h"

#include <fstream>
#include <string>
#include <variant>
#include <vector>

#include <CLI/CLI.hpp>

#include "absl/status/status.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/status_matchers.h"
#include "tests/support/temp_dir.h"

namespace crirl::cli {
namespace {

using ::crirl::testutil::ExpectInvalid;
using ::crirl::testutil::TempDir;
using ::testing::ElementsAre;

std::string WriteFile(const TempDir& dir, const std::string& name, const std::string& text) {
  const std::string path = dir.File(name);
  std::ofstream(path) << text;
  return path;
}

// The flags as a command line would set them.
TrajectoryInputArgs Parsed(std::vector<std::string> argv) {
  CLI::App app;
  TrajectoryInputArgs args;
  AddTrajectoryInput(&app, &args);
  argv.insert(argv.begin(), "test");
  std::vector<const char*> raw;
  for (const std::string& a : argv) raw.push_back(a.c_str());
  app.parse(static_cast<int>(raw.size()), raw.data());
  return args;
}

TEST(TrajectoryInput, FlagsDefaultToAutoAndCollectEveryColumn) {
  const TrajectoryInputArgs none = Parsed({});
  EXPECT_EQ(none.format, "auto");
  EXPECT_EQ(none.kind, "auto");
  EXPECT_TRUE(none.columns.empty());
  const TrajectoryInputArgs some =
      Parsed({"--format", "csv", "--column", "state=s", "--column", "-=junk", "--kind", "finite"});
  EXPECT_EQ(some.format, "csv");
  EXPECT_EQ(some.kind, "finite");
  EXPECT_THAT(some.columns, ElementsAre("state=s", "-=junk"));
}

TEST(TrajectoryInput, AKindOutsideTheChoicesIsAParseError) {
  EXPECT_THROW(Parsed({"--kind", "tabular"}), CLI::ValidationError);
}

TEST(TrajectoryInput, ColumnsAreReadUnderTheirMappedNamesAndDroppedOnesIgnored) {
  TempDir dir;
  const std::string path =
      WriteFile(dir, "renamed.csv", "ep,t,s,a,junk\n0,0,1,0,x\n0,1,2,1,y\n3,0,0,1,z\n");
  TrajectoryInputArgs args;
  args.columns = {"episode=ep", "state=s", "action=a", "-=junk"};
  absl::StatusOr<formats::TrajectoryData> data = ReadTrajectoryInput(path, args, 3, 2, 0.9);
  ASSERT_TRUE(data.ok()) << data.status();
  ASSERT_TRUE(formats::IsFinite(*data));
  const FiniteDataset& finite = std::get<FiniteDataset>(*data);
  EXPECT_EQ(finite.num_states, 3);
  EXPECT_EQ(finite.num_actions, 2);
  EXPECT_EQ(finite.gamma, 0.9);
  ASSERT_EQ(finite.episodes.size(), 2u);
  ASSERT_EQ(finite.episodes[0].steps.size(), 2u);
  EXPECT_EQ(finite.episodes[0].steps[1].state, 2);
  EXPECT_EQ(finite.episodes[0].steps[1].action, 1);
  EXPECT_EQ(finite.NumSteps(), 3);
}

TEST(TrajectoryInput, KindContinuousReadsStateVectorsAsContinuousData) {
  TempDir dir;
  const std::string path =
      WriteFile(dir, "cont.csv", "episode,t,state_0,action_0\n0,0,0.5,-1\n0,1,0.25,1\n");
  TrajectoryInputArgs args;
  args.kind = "continuous";
  absl::StatusOr<formats::TrajectoryData> data = ReadTrajectoryInput(path, args);
  ASSERT_TRUE(data.ok()) << data.status();
  EXPECT_FALSE(formats::IsFinite(*data));
}

TEST(TrajectoryInput, BadFormatAndBadColumnNameTheFlag) {
  TempDir dir;
  const std::string path = WriteFile(dir, "t.csv", "episode,t,state,action\n0,0,0,0\n");
  TrajectoryInputArgs bad_format;
  bad_format.format = "parquet";
  ExpectInvalid(ReadTrajectoryInput(path, bad_format), "--format: \"parquet\" is not one of");
  TrajectoryInputArgs bad_column;
  bad_column.columns = {"state"};
  ExpectInvalid(ReadTrajectoryInput(path, bad_column), "--column: \"state\" is not FIELD=NAME");
  TrajectoryInputArgs unknown_field;
  unknown_field.columns = {"obs=state"};
  ExpectInvalid(ReadTrajectoryInput(path, unknown_field), "--column: \"obs\" is not a crirl field");
}

TEST(TrajectoryInput, AStreamIsOpenedOnlyForCrirlsOwnContinuousCsv) {
  TempDir dir;
  const std::string continuous =
      WriteFile(dir, "cont.csv", "episode,t,state_0,action_0\n0,0,0.5,-1\n");
  const std::string finite = WriteFile(dir, "fin.csv", "episode,t,state,action\n0,0,0,0\n");
  EXPECT_NE(OpenTrajectoryStream(continuous, TrajectoryInputArgs()), nullptr);
  EXPECT_EQ(OpenTrajectoryStream(finite, TrajectoryInputArgs()), nullptr);
  TrajectoryInputArgs bad_format;
  bad_format.format = "parquet";
  EXPECT_EQ(OpenTrajectoryStream(continuous, bad_format), nullptr)
      << "errors are ReadTrajectoryInput's to report";
}

}  // namespace
}  // namespace crirl::cli
