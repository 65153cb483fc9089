// Every reader against the CSV reader on the same data, bit for bit, on
// files written by h5py / numpy the way Minari, D4RL and imitation write
// them (make_fixtures.py, run once per test binary), plus round trips
// through our writers and the errors on broken files.
#include "core/formats/dataset_reader.h"

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "tests/support/same_bits.h"

namespace crirl::formats {
namespace {

using ::crirl::testutil::ExpectSameEpisodes;
using ::crirl::testutil::SameBits;
using ::testing::HasSubstr;

std::string Python() {
  return std::filesystem::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3";
}

class DatasetReaderTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string((std::filesystem::temp_directory_path() /
                            ("crirl_formats_" + std::to_string(::getpid())))
                               .string());
    const std::string cmd = Python() + " " + CRIRL_SOURCE_DIR "/tests/core/formats/make_fixtures.py " + *dir_ +
                            " > /dev/null";
    fixtures_ok_ = std::system(cmd.c_str()) == 0;
  }
  static void TearDownTestSuite() {
    std::filesystem::remove_all(*dir_);
    delete dir_;
  }
  void SetUp() override { ASSERT_TRUE(fixtures_ok_) << "make_fixtures.py failed (python3-h5py, python3-numpy)"; }
  static std::string P(const std::string& name) { return *dir_ + "/" + name; }

  static std::string* dir_;
  static bool fixtures_ok_;
};
std::string* DatasetReaderTest::dir_ = nullptr;
bool DatasetReaderTest::fixtures_ok_ = false;

void ExpectSameFinite(const FiniteDataset& a, const FiniteDataset& b) {
  EXPECT_EQ(a.num_states, b.num_states);
  EXPECT_EQ(a.num_actions, b.num_actions);
  EXPECT_TRUE(SameBits(a.gamma, b.gamma));
  ExpectSameEpisodes(a, b);
}

void ExpectSameContinuous(const ContinuousDataset& a, const ContinuousDataset& b) {
  EXPECT_TRUE(SameBits(a.gamma, b.gamma));
  ExpectSameEpisodes(a, b);
}

DatasetReadOptions Sized() {
  DatasetReadOptions o;
  o.num_states = 10;
  o.num_actions = 3;
  return o;
}

FiniteDataset ReadFinite(const std::string& path, const DatasetReadOptions& options = Sized(),
                         DatasetFormat format = DatasetFormat::kAuto) {
  absl::StatusOr<TrajectoryData> d = ReadDataset(path, format, options);
  EXPECT_TRUE(d.ok()) << d.status();
  if (!d.ok() || !IsFinite(*d)) {
    ADD_FAILURE() << path << " did not read as finite data";
    return {};
  }
  return std::get<FiniteDataset>(*d);
}

ContinuousDataset ReadContinuous(const std::string& path, const DatasetReadOptions& options = {}) {
  absl::StatusOr<TrajectoryData> d = ReadDataset(path, DatasetFormat::kAuto, options);
  EXPECT_TRUE(d.ok()) << d.status();
  if (!d.ok() || IsFinite(*d)) {
    ADD_FAILURE() << path << " did not read as continuous data";
    return {};
  }
  return std::get<ContinuousDataset>(*d);
}

TEST_F(DatasetReaderTest, FiniteFormatsMatchTheCsvBitForBit) {
  const FiniteDataset csv = ReadFinite(P("finite.csv"));
  ASSERT_EQ(csv.episodes.size(), 4u);
  EXPECT_TRUE(csv.episodes[1].terminated);
  EXPECT_FALSE(csv.episodes[0].terminated);
  for (const char* name : {"finite_minari.h5", "finite_d4rl.hdf5", "finite.npz", "finite_steps.jsonl",
                           "finite_episodes.jsonl", "finite.tsv"}) {
    SCOPED_TRACE(name);
    ExpectSameFinite(ReadFinite(P(name)), csv);
  }
}

TEST_F(DatasetReaderTest, MinariDiscreteSpacesGiveTheSizes) {
  const FiniteDataset d = ReadFinite(P("finite_minari.h5"), DatasetReadOptions{});
  EXPECT_EQ(d.num_states, 10);
  EXPECT_EQ(d.num_actions, 3);
  DatasetReadOptions wrong = Sized();
  wrong.num_states = 12;
  absl::StatusOr<TrajectoryData> r = ReadDataset(P("finite_minari.h5"), DatasetFormat::kAuto, wrong);
  ASSERT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(r.status().message(), HasSubstr("declares 10 states, --num-states says 12"));
}

TEST_F(DatasetReaderTest, ContinuousFormatsMatchTheCsvBitForBit) {
  const ContinuousDataset csv = ReadContinuous(P("continuous.csv"));
  ASSERT_EQ(csv.episodes.size(), 3u);
  EXPECT_EQ(csv.state_dim, 2);
  for (const char* name : {"continuous_minari.h5", "continuous_d4rl.h5", "continuous.npz", "continuous.jsonl"}) {
    SCOPED_TRACE(name);
    ExpectSameContinuous(ReadContinuous(P(name)), csv);
  }
}

TEST_F(DatasetReaderTest, ColumnMappingReadsGymStyleCsvAndJsonl) {
  const FiniteDataset csv = ReadFinite(P("finite.csv"));
  DatasetReadOptions o = Sized();
  for (const char* spec : {"episode=episode_id", "t=step", "state=observation", "done=terminated", "-=truncated"}) {
    absl::StatusOr<std::pair<std::string, std::string>> m = ParseColumnMapping(spec);
    ASSERT_TRUE(m.ok()) << m.status();
    o.columns.push_back(*m);
  }
  ExpectSameFinite(ReadFinite(P("finite_gym.csv"), o), csv);

  DatasetReadOptions j = Sized();
  j.columns = {{"states", "obs"}, {"actions", "acts"}, {"rewards", "rews"}};
  ExpectSameFinite(ReadFinite(P("finite_obs.jsonl"), j), csv);

  DatasetReadOptions c;
  c.columns = {{"state", "obs"}, {"action", "act"}};
  ExpectSameContinuous(ReadContinuous(P("continuous_obs.csv"), c), ReadContinuous(P("continuous.csv")));
}

TEST_F(DatasetReaderTest, ForeignCsvWithoutMappingNamesTheColumnAndTheFlag) {
  absl::StatusOr<TrajectoryData> r = ReadDataset(P("finite_gym.csv"));
  ASSERT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(r.status().message(), HasSubstr("finite_gym.csv:1"));
  absl::StatusOr<TrajectoryData> j = ReadDataset(P("finite_obs.jsonl"));
  ASSERT_EQ(j.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(j.status().message(), HasSubstr("finite_obs.jsonl:1: acts: unknown key"));
  EXPECT_THAT(j.status().message(), HasSubstr("--column"));
  DatasetReadOptions o;
  o.columns = {{"state", "nosuchcolumn"}};
  absl::StatusOr<TrajectoryData> m = ReadDataset(P("finite.csv"), DatasetFormat::kAuto, o);
  ASSERT_EQ(m.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(m.status().message(), HasSubstr("[nosuchcolumn]"));
  EXPECT_EQ(ParseColumnMapping("observation").status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ParseColumnMapping("colour=x").status().code(), absl::StatusCode::kInvalidArgument);
}

TEST_F(DatasetReaderTest, RoundTripThroughEveryWriterIsExact) {
  const FiniteDataset finite = ReadFinite(P("finite.csv"));
  const ContinuousDataset cont = ReadContinuous(P("continuous.csv"));
  for (const char* ext : {".h5", ".npz", ".jsonl", ".csv", ".tsv"}) {
    SCOPED_TRACE(ext);
    const std::string f = P(std::string("written_finite") + ext);
    ASSERT_TRUE(WriteDataset(finite, f).ok());
    ExpectSameFinite(ReadFinite(f), finite);
    const std::string c = P(std::string("written_continuous") + ext);
    ASSERT_TRUE(WriteDataset(cont, c).ok());
    ExpectSameContinuous(ReadContinuous(c), cont);
  }
  // Our HDF5 keeps the sizes and gamma: no options needed.
  FiniteDataset g = finite;
  g.gamma = 0.9;
  ASSERT_TRUE(WriteDataset(g, P("gamma.h5")).ok());
  const FiniteDataset back = ReadFinite(P("gamma.h5"), DatasetReadOptions{});
  EXPECT_EQ(back.gamma, 0.9);
  EXPECT_EQ(back.num_states, 10);
  EXPECT_EQ(back.num_actions, 3);
}

TEST_F(DatasetReaderTest, MinariDirectoryAndD4rlWritersRoundTripExactly) {
  const FiniteDataset finite = ReadFinite(P("finite.csv"));
  const ContinuousDataset cont = ReadContinuous(P("continuous.csv"));
  for (DatasetFormat format : {DatasetFormat::kMinari, DatasetFormat::kD4rl}) {
    SCOPED_TRACE(std::string(DatasetFormatName(format)));
    // A Minari dataset is a directory, D4RL's an .h5 file.
    const std::string ext = format == DatasetFormat::kD4rl ? ".h5" : "";
    const std::string f = P(std::string("written_finite_") + std::string(DatasetFormatName(format)) + ext);
    ASSERT_TRUE(WriteDataset(finite, f, format).ok());
    ExpectSameFinite(ReadFinite(f), finite);
    const std::string c = P(std::string("written_continuous_") + std::string(DatasetFormatName(format)) + ext);
    ASSERT_TRUE(WriteDataset(cont, c, format).ok());
    ExpectSameContinuous(ReadContinuous(c), cont);
  }
  // A directory is read as a Minari dataset, its data/ directory too.
  EXPECT_EQ(*FormatFromPath(P("written_finite_minari")), DatasetFormat::kMinari);
  ExpectSameFinite(ReadFinite(P("written_finite_minari/data")), finite);
}

TEST_F(DatasetReaderTest, ObsKeyAppliesToHdf5Only) {
  DatasetReadOptions o;
  o.observation_key = "observation";
  absl::StatusOr<TrajectoryData> r = ReadDataset(P("finite.csv"), DatasetFormat::kAuto, o);
  ASSERT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(r.status().message(), HasSubstr("--obs-key observation: csv files have no Dict observations"));
  r = ReadDataset(P("finite_minari.h5"), DatasetFormat::kAuto, o);
  ASSERT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(r.status().message(), HasSubstr("--obs-key observation applies to a Dict space, this is a Discrete space"));
}

TEST_F(DatasetReaderTest, WrittenFilesReadInPythonLikeTheOriginals) {
  const FiniteDataset finite = ReadFinite(P("finite.csv"));
  ASSERT_TRUE(WriteDataset(finite, P("py.h5")).ok());
  ASSERT_TRUE(WriteDataset(finite, P("py.npz")).ok());
  // h5py / numpy see Minari's and imitation's layouts.
  const std::string script =
      "import h5py, numpy as np, sys\n"
      "h = h5py.File(sys.argv[1])\n"
      "e = h['episode_1']\n"
      "assert e['observations'].shape == (4,), e['observations'].shape\n"
      "assert e['terminations'].dtype == bool and bool(e['terminations'][-1])\n"
      "assert h.attrs['total_steps'] == 16\n"
      "z = np.load(sys.argv[2])\n"
      "assert z['obs'].shape == (20,) and z['acts'].shape == (16,)\n"
      "assert list(z['indices']) == [5, 8, 15] and list(z['terminal']) == [False, True, False, False]\n"
      "assert z['rews'].dtype == np.float64\n";
  std::ofstream(P("check.py")) << script;
  EXPECT_EQ(std::system((Python() + " " + P("check.py") + " " + P("py.h5") + " " + P("py.npz")).c_str()), 0);
}

TEST_F(DatasetReaderTest, BrokenFilesGetClearErrors) {
  struct Case {
    const char* file;
    absl::StatusCode code;
    const char* message;
  };
  const Case cases[] = {
      {"truncated.h5", absl::StatusCode::kInvalidArgument, "truncated.h5: "},
      {"csv_named.h5", absl::StatusCode::kInvalidArgument, "csv_named.h5: not an HDF5 file"},
      {"csv_named.npz", absl::StatusCode::kInvalidArgument, "csv_named.npz: not a readable .npz (zip) archive"},
      {"truncated.npz", absl::StatusCode::kInvalidArgument, "truncated.npz: "},
      {"dict_obs.h5", absl::StatusCode::kInvalidArgument,
       "dict_obs.h5:episode_0/observations: a group with keys [position, velocity]"},
      {"string_actions.h5", absl::StatusCode::kInvalidArgument,
       "string_actions.h5:episode_0/actions: string data, expected numbers"},
      {"out_of_range.h5", absl::StatusCode::kInvalidArgument,
       "out_of_range.h5:episode_1/actions[1]: action 7 is out of range [0, 3)"},
      {"foreign.h5", absl::StatusCode::kInvalidArgument, "top-level keys: [images]"},
      {"object_obs.npz", absl::StatusCode::kInvalidArgument, "object_obs.npz:obs.npy: an object array"},
      {"bad.jsonl", absl::StatusCode::kInvalidArgument, "bad.jsonl:2: state: \"x\" is not a number"},
      {"missing.h5", absl::StatusCode::kNotFound, "missing.h5"},
      {"finite.h6", absl::StatusCode::kInvalidArgument, "pass --format"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.file);
    absl::StatusOr<TrajectoryData> r = ReadDataset(P(c.file));
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.status().code(), c.code) << r.status();
    EXPECT_THAT(r.status().message(), HasSubstr(c.message));
  }
  // --format overrides the extension: a CSV named .h5 reads as CSV.
  EXPECT_TRUE(ReadDataset(P("csv_named.h5"), DatasetFormat::kCsv).ok());
}

TEST_F(DatasetReaderTest, KindIsForcedOrRefused) {
  DatasetReadOptions o;
  o.kind = DataKind::kFinite;
  absl::StatusOr<TrajectoryData> r = ReadDataset(P("continuous_minari.h5"), DatasetFormat::kAuto, o);
  ASSERT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(r.status().message(), HasSubstr("real-valued"));
  o.kind = DataKind::kContinuous;
  const ContinuousDataset c = ReadContinuous(P("finite.npz"), o);
  EXPECT_EQ(c.state_dim, 1);
  EXPECT_EQ(c.action_dim, 1);
  EXPECT_EQ(c.NumSteps(), 16);
}

TEST(DatasetFormat, NamesAndExtensions) {
  EXPECT_EQ(*ParseDatasetFormat("HDF5"), DatasetFormat::kHdf5);
  EXPECT_EQ(*ParseDatasetFormat("minari"), DatasetFormat::kMinari);
  EXPECT_EQ(*ParseDatasetFormat("d4rl"), DatasetFormat::kD4rl);
  EXPECT_EQ(*ParseDatasetFormat("npz"), DatasetFormat::kNpz);
  EXPECT_EQ(ParseDatasetFormat("parquet").status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(*FormatFromPath("a/b.hdf5"), DatasetFormat::kHdf5);
  EXPECT_EQ(*FormatFromPath("x.NDJSON"), DatasetFormat::kJsonl);
  EXPECT_EQ(*FormatFromPath("x.tsv"), DatasetFormat::kTsv);
}

}  // namespace
}  // namespace crirl::formats
