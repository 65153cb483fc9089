// The episode-by-episode reader of continuous CSV text
// (formats::ContinuousCsvEpisodes, what a streaming upload reads) against the
// dataset reader: the same episodes, values bit for bit, and the same error
// for every input, including thousands of random mutations of a good file;
// LongestEpisode; and formats::OpenContinuousCsvStream choosing to stream
// only the files ReadDataset would read as they are.
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include "core/formats/continuous_csv.h"
#include "core/formats/dataset_reader.h"
#include "gtest/gtest.h"

namespace crirl::formats {
namespace {

std::string Num(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

std::string Row(const double* values, int64_t count) {
  std::string out;
  for (int64_t i = 0; i < count; ++i) out += Num(values[i]) + ",";
  return out;
}

std::string Error(const absl::Status& st) {
  return "error " + std::to_string(static_cast<int>(st.code())) + " " + std::string(st.message());
}

// The dataset reader's result as text.
std::string ViaDataset(const std::string& text) {
  std::istringstream in(text);
  absl::StatusOr<ContinuousDataset> d = ReadContinuousTrajectories(in, "in.csv");
  if (!d.ok()) return Error(d.status());
  std::string out = std::to_string(d->state_dim) + "x" + std::to_string(d->action_dim) + "|";
  for (const ContinuousEpisode& e : d->episodes) {
    out += e.terminated ? "T" : "F";
    out += std::to_string(e.num_steps()) + ":";
    for (Eigen::Index t = 0; t < e.num_steps(); ++t) {
      for (Eigen::Index j = 0; j < e.states.cols(); ++j) out += Num(e.states(t, j)) + ",";
      for (Eigen::Index j = 0; j < e.actions.cols(); ++j) out += Num(e.actions(t, j)) + ",";
      if (e.rewards.size() > 0) out += Num(e.rewards(t)) + ",";
      out += ";";
    }
  }
  return out;
}

// The episode reader's result in the same form.
std::string ViaEpisodes(const std::string& text, int64_t* longest_announced = nullptr) {
  absl::StatusOr<std::unique_ptr<ContinuousCsvEpisodes>> reader =
      ContinuousCsvEpisodes::Open(text, "in.csv");
  if (!reader.ok()) return Error(reader.status());
  const int32_t state_dim = (*reader)->state_dim(), action_dim = (*reader)->action_dim();
  if (longest_announced != nullptr) *longest_announced = (*reader)->LongestEpisode();
  std::string out = std::to_string(state_dim) + "x" + std::to_string(action_dim) + "|";
  const absl::Status st = (*reader)->ReadEpisodes([&](const ContinuousEpisodeRows& rows) {
    out += rows.terminated ? "T" : "F";
    out += std::to_string(rows.num_steps) + ":";
    for (int64_t t = 0; t < rows.num_steps; ++t) {
      out += Row(rows.states + t * state_dim, state_dim);
      out += Row(rows.actions + t * action_dim, action_dim);
      if (rows.rewards != nullptr) out += Num(rows.rewards[t]) + ",";
      out += ";";
    }
    return absl::OkStatus();
  });
  if (!st.ok()) return Error(st);
  return out;
}

const char* const kGood =
    "\xEF\xBB\xBF# a comment\n"
    "episode, t ,state_1,state_0,action_0,reward,done\r\n"
    "7,0,0.5,-1e-3,2,1.5,0\n"
    "\n"
    "7,1,0.25,3,+4,-0,1\r\n"
    "# between\n"
    "-2,0,1,2,3,4,0\n"
    "-2,1,1,2,3,4,0\n"
    "-2,2,1e300,2,3,4,0\n"
    "9,0,  5 ,6,7,8,1";

TEST(ContinuousCsvEpisodes, GivesTheDatasetReadersEpisodesAndErrors) {
  const std::vector<std::string> inputs = {
      kGood,
      "",
      "# only a comment\n",
      "episode,t,state_0,action_0\n",
      "episode,t,state_0,action_0\n0,0,1,2\n",
      "episode,t,state_0,action_0\n0,0,1,2\n0,1,1\n",
      "episode,t,state_0,action_0\n0,0,1,2\n0,1,1,2,3\n",
      "episode,t,state_0,action_0\n0,0,x,2\n",
      "episode,t,state_0,action_0\n0,0,nan,2\n",
      "episode,t,state_0,action_0\n0,0,1e999,2\n",
      "episode,t,state_0,action_0\n0,1,1,2\n",
      "episode,t,state_0,action_0\n0,0,1,2\n1,0,1,2\n0,0,1,2\n",
      "episode,t,state_0,action_0,done\n0,0,1,2,1\n0,1,1,2,0\n",
      "episode,t,state_0,action_0,done\n0,0,1,2,2\n",
      "episode,t,state_0,state_2,action_0\n0,0,1,2,3\n",
      "episode,t,state_0,action_0,action_0\n",
      "episode,state_0,action_0\n0,1,2\n",
      "t,episode,state_0,action_0\n0,0,1,2\n1,0,1,2\n",
      "episode,t,state,action\n0,0,1,2\n",
      "0,0,1,2\n",
      "episode,t,state_0,action_0\n99999999999999999999,0,1,2\n",
      "episode,t,state_0,action_0\n0,4294967296,1,2\n",
  };
  for (const std::string& input : inputs) {
    EXPECT_EQ(ViaEpisodes(input), ViaDataset(input)) << input;
  }
}

TEST(ContinuousCsvEpisodes, RandomMutationsGiveTheSameResultOrError) {
  std::mt19937 rng(13);
  const std::string alphabet = "0123456789,.-+e\n\r# x";
  int errors = 0;
  for (int i = 0; i < 4000; ++i) {
    std::string text = kGood;
    const int edits = 1 + static_cast<int>(rng() % 3);
    for (int k = 0; k < edits; ++k) {
      const size_t at = rng() % (text.size() + 1);
      switch (rng() % 3) {
        case 0: text.insert(at, 1, alphabet[rng() % alphabet.size()]); break;
        case 1: if (at < text.size()) text.erase(at, 1); break;
        default: if (at < text.size()) text[at] = alphabet[rng() % alphabet.size()]; break;
      }
    }
    const std::string expected = ViaDataset(text);
    errors += expected.rfind("error", 0) == 0;
    ASSERT_EQ(ViaEpisodes(text), expected) << "input:\n" << text;
  }
  EXPECT_GT(errors, 1000) << "the mutations should also reach the error paths";
}

TEST(ContinuousCsvEpisodes, LongestEpisodeIsTheLongestRunOfAnEpisodeId) {
  int64_t longest = 0;
  ASSERT_EQ(ViaEpisodes(kGood, &longest).rfind("error", 0), std::string::npos);
  EXPECT_EQ(longest, 3);
  // The id in another column than the first, with spaces and a sign.
  const std::string moved = "t,state_0,action_0,episode\n0,1,2, +4\n1,1,2,4\n0,1,2,5\n";
  ASSERT_EQ(ViaEpisodes(moved, &longest), ViaDataset(moved));
  EXPECT_EQ(longest, 2);
}

TEST(ContinuousCsvEpisodes, ReadEpisodesStopsAtTheCallbacksErrorAndOnlyRunsOnce) {
  auto reader = ContinuousCsvEpisodes::Open(kGood, "in.csv");
  ASSERT_TRUE(reader.ok()) << reader.status();
  int calls = 0;
  const absl::Status st = (*reader)->ReadEpisodes([&](const ContinuousEpisodeRows&) {
    ++calls;
    return absl::CancelledError("enough");
  });
  EXPECT_EQ(st.code(), absl::StatusCode::kCancelled);
  EXPECT_EQ(calls, 1);
  EXPECT_EQ((*reader)->ReadEpisodes([](const ContinuousEpisodeRows&) { return absl::OkStatus(); })
                .code(),
            absl::StatusCode::kFailedPrecondition);
}

class OpenContinuousCsvStreamTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("crirl_csv_stream_test_" + std::to_string(getpid()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string Write(const std::string& name, const std::string& text) const {
    const std::string path = (dir_ / name).string();
    std::ofstream(path, std::ios::binary) << text;
    return path;
  }
  std::filesystem::path dir_;
};

TEST_F(OpenContinuousCsvStreamTest, StreamsOnlyWhatReadDatasetReadsAsItIs) {
  using formats::DatasetFormat;
  formats::DatasetReadOptions auto_options;
  const std::string good = Write("good.csv", kGood);
  auto stream = formats::OpenContinuousCsvStream(good, DatasetFormat::kAuto, auto_options);
  ASSERT_NE(stream, nullptr);
  EXPECT_EQ(stream->gamma(), ContinuousDataset().gamma);
  EXPECT_EQ(stream->size_bytes(), static_cast<int64_t>(std::string(kGood).size()));
  std::string streamed = "2x1|";
  ASSERT_TRUE(stream->episodes()
                  .ReadEpisodes([&](const ContinuousEpisodeRows& rows) {
                    streamed += std::to_string(rows.num_steps) + ";";
                    return absl::OkStatus();
                  })
                  .ok());
  EXPECT_EQ(streamed, "2x1|2;3;1;");
  EXPECT_EQ(stream->episodes().bytes_read(), stream->size_bytes());

  formats::DatasetReadOptions gamma = auto_options;
  gamma.gamma = 0.5;
  ASSERT_NE(formats::OpenContinuousCsvStream(good, DatasetFormat::kCsv, gamma), nullptr);
  EXPECT_EQ(formats::OpenContinuousCsvStream(good, DatasetFormat::kCsv, gamma)->gamma(), 0.5);
  // Not streamed: a bad gamma, a column mapping, a forced kind, TSV, an
  // unnamed index column, finite data, a header that does not parse, an
  // empty or missing file.
  gamma.gamma = 1.5;
  EXPECT_EQ(formats::OpenContinuousCsvStream(good, DatasetFormat::kCsv, gamma), nullptr);
  formats::DatasetReadOptions mapped = auto_options;
  mapped.columns = {{"reward", "reward"}};
  EXPECT_EQ(formats::OpenContinuousCsvStream(good, DatasetFormat::kCsv, mapped), nullptr);
  formats::DatasetReadOptions kind = auto_options;
  kind.kind = formats::DataKind::kContinuous;
  EXPECT_EQ(formats::OpenContinuousCsvStream(good, DatasetFormat::kCsv, kind), nullptr);
  EXPECT_EQ(formats::OpenContinuousCsvStream(good, DatasetFormat::kTsv, auto_options), nullptr);
  EXPECT_EQ(formats::OpenContinuousCsvStream(
                Write("index.csv", ",episode,t,state_0,action_0\n0,0,0,1,2\n"),
                DatasetFormat::kAuto, auto_options),
            nullptr);
  EXPECT_EQ(formats::OpenContinuousCsvStream(Write("finite.csv", "episode,t,state,action\n0,0,1,2\n"),
                                             DatasetFormat::kAuto, auto_options),
            nullptr);
  EXPECT_EQ(formats::OpenContinuousCsvStream(Write("bad.csv", "episode,t,state_0,action_0,x\n"),
                                             DatasetFormat::kAuto, auto_options),
            nullptr);
  EXPECT_EQ(formats::OpenContinuousCsvStream(Write("empty.csv", ""), DatasetFormat::kAuto,
                                             auto_options),
            nullptr);
  EXPECT_EQ(formats::OpenContinuousCsvStream((dir_ / "missing.csv").string(),
                                             DatasetFormat::kAuto, auto_options),
            nullptr);
}

}  // namespace
}  // namespace crirl::formats
