// crirl experiment's run cache (client/cli/run_cache.h): an entry stored
// reads back bit for bit, --resume alone reuses it, and a file that is not
// the entry of its key (a collision, junk, a foreign document) is ignored.
#include "client/cli/run_cache.h"

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>

#include <gtest/gtest.h>

#include "absl/strings/str_format.h"
#include "tests/support/same_bits.h"
#include "tests/support/status_matchers.h"
#include "tests/support/temp_dir.h"

namespace crirl::cli {
namespace {

using ::crirl::testutil::SameBits;
using ::crirl::testutil::StatusIs;
using ::testing::HasSubstr;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Values that a decimal writer could lose: 0.1 + 0.2, a subnormal, the
// largest double, NaN (written null) and a run that did not reach the speed
// fraction (iteration null).
eval::EvaluationResult SampleResult() {
  eval::EvaluationResult r;
  r.iterations = {0, 10, 20};
  r.seeds = {7, uint64_t{1} << 63};
  eval::MetricCurves m;
  m.name = "return";
  m.runs = {Vector::Constant(3, 0.1 + 0.2), (Vector(3) << 4.9e-324, kNaN, -1.0).finished()};
  m.summary.num_runs = 2;
  m.summary.mean = (Vector(3) << 1.0 / 3.0, 2.0, std::numeric_limits<double>::max()).finished();
  m.summary.half_width = Vector::Constant(3, 0.25);
  m.summary.lower = Vector::Constant(3, -0.5);
  m.summary.upper = (Vector(3) << 1.5, kNaN, 3.0).finished();
  r.metrics.push_back(m);
  r.reference = {{"expert", -7.25}, {"random", kNaN}};
  r.speed = {{std::optional<int32_t>(10), 0.95, 1.0 / 7.0}, {std::nullopt, 0.3, 0.4}};
  return r;
}

void ExpectSameVector(const Vector& a, const Vector& b, const std::string& what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  for (Eigen::Index i = 0; i < a.size(); ++i) {
    EXPECT_TRUE(SameBits(a(i), b(i))) << what << "(" << i << "): " << a(i) << " vs " << b(i);
  }
}

void ExpectSameResult(const eval::EvaluationResult& a, const eval::EvaluationResult& b) {
  EXPECT_EQ(a.iterations, b.iterations);
  EXPECT_EQ(a.seeds, b.seeds);
  ASSERT_EQ(a.metrics.size(), b.metrics.size());
  for (size_t i = 0; i < a.metrics.size(); ++i) {
    const eval::MetricCurves &x = a.metrics[i], &y = b.metrics[i];
    EXPECT_EQ(x.name, y.name);
    ASSERT_EQ(x.runs.size(), y.runs.size());
    for (size_t k = 0; k < x.runs.size(); ++k) ExpectSameVector(x.runs[k], y.runs[k], "runs");
    EXPECT_EQ(x.summary.num_runs, y.summary.num_runs);
    ExpectSameVector(x.summary.mean, y.summary.mean, "mean");
    ExpectSameVector(x.summary.half_width, y.summary.half_width, "half_width");
    ExpectSameVector(x.summary.lower, y.summary.lower, "lower");
    ExpectSameVector(x.summary.upper, y.summary.upper, "upper");
  }
  ASSERT_EQ(a.reference.size(), b.reference.size());
  for (size_t i = 0; i < a.reference.size(); ++i) {
    EXPECT_EQ(a.reference[i].first, b.reference[i].first);
    EXPECT_TRUE(SameBits(a.reference[i].second, b.reference[i].second)) << a.reference[i].first;
  }
  ASSERT_EQ(a.speed.size(), b.speed.size());
  for (size_t i = 0; i < a.speed.size(); ++i) {
    EXPECT_EQ(a.speed[i].iteration, b.speed[i].iteration) << "speed " << i;
    EXPECT_TRUE(SameBits(a.speed[i].final_normalised, b.speed[i].final_normalised));
    EXPECT_TRUE(SameBits(a.speed[i].best_normalised, b.speed[i].best_normalised));
  }
}

// The documented file of `key`: <dir>/<FNV-1a 64 of key, 16 hex>.json.
std::string EntryPath(const std::string& dir, const std::string& key) {
  uint64_t h = 14695981039346656037ull;
  for (unsigned char c : key) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return absl::StrFormat("%s/%016x.json", dir, h);
}

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

TEST(RunCache, StoredEntryReadsBackBitForBitUnderItsHashedName) {
  testutil::TempDir tmp("run_cache");
  const std::string dir = tmp.File("runs");  // created by the first Store
  const eval::EvaluationResult stored = SampleResult();
  {
    DirectoryRunCache cache(dir, /*reuse=*/false);
    ASSERT_TRUE(cache.Store("taxi/reinforce/seed=7", stored).ok());
    EXPECT_EQ(cache.stored(), 1);
  }
  EXPECT_TRUE(std::filesystem::exists(EntryPath(dir, "taxi/reinforce/seed=7")));
  EXPECT_FALSE(std::filesystem::exists(EntryPath(dir, "taxi/reinforce/seed=7") + ".tmp"));

  DirectoryRunCache resumed(dir, /*reuse=*/true);
  std::optional<eval::EvaluationResult> loaded = resumed.Load("taxi/reinforce/seed=7");
  ASSERT_TRUE(loaded.has_value());
  ExpectSameResult(stored, *loaded);
  EXPECT_EQ(resumed.reused(), 1);
  EXPECT_EQ(resumed.stored(), 0);
}

TEST(RunCache, WithoutResumeNothingIsLoadedButEverythingIsStored) {
  testutil::TempDir tmp("run_cache");
  DirectoryRunCache cache(tmp.File("runs"), /*reuse=*/false);
  ASSERT_TRUE(cache.Store("k", SampleResult()).ok());
  EXPECT_FALSE(cache.Load("k").has_value());
  EXPECT_EQ(cache.reused(), 0);
  EXPECT_EQ(cache.stored(), 1);
}

TEST(RunCache, MissingCollidingAndBrokenEntriesAreRecomputed) {
  testutil::TempDir tmp("run_cache");
  const std::string dir = tmp.path().string();
  DirectoryRunCache cache(dir, /*reuse=*/true);
  EXPECT_FALSE(cache.Load("never stored").has_value());

  // A hash collision: the file of "a" holds the entry of another key.
  const nlohmann::json result = EvaluationResultToJson(SampleResult());
  WriteText(EntryPath(dir, "a"), nlohmann::json{{"key", "b"}, {"result", result}}.dump());
  EXPECT_FALSE(cache.Load("a").has_value());
  // The right key, but no JSON (an entry cut short by a crash of an older writer).
  WriteText(EntryPath(dir, "c"), "{\"key\": \"c\", \"result\": {\"iterat");
  EXPECT_FALSE(cache.Load("c").has_value());
  // The right key, a result that is not an EvaluationResult.
  WriteText(EntryPath(dir, "d"), nlohmann::json{{"key", "d"}, {"result", {{"x", 1}}}}.dump());
  EXPECT_FALSE(cache.Load("d").has_value());
  EXPECT_EQ(cache.reused(), 0);

  // The same files with their own key and result are reused.
  WriteText(EntryPath(dir, "a"), nlohmann::json{{"key", "a"}, {"result", result}}.dump());
  ASSERT_TRUE(cache.Load("a").has_value());
  EXPECT_EQ(cache.reused(), 1);
}

TEST(RunCache, StoreUnderAFileIsNotFoundNamingTheDirectory) {
  testutil::TempDir tmp("run_cache");
  WriteText(tmp.File("plain"), "not a directory");
  DirectoryRunCache cache(tmp.File("plain") + "/runs", /*reuse=*/true);
  EXPECT_THAT(cache.Store("k", SampleResult()),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("cannot create " + tmp.File("plain"))));
  EXPECT_EQ(cache.stored(), 0);
}

TEST(RunCache, ResultJsonErrorsNameTheField) {
  const nlohmann::json good = EvaluationResultToJson(SampleResult());
  ASSERT_TRUE(EvaluationResultFromJson(good).ok());

  nlohmann::json j = good;
  j.erase("iterations");
  EXPECT_THAT(EvaluationResultFromJson(j).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "iterations: missing"));
  j = good;
  j["metrics"][0].erase("half_width");
  EXPECT_THAT(EvaluationResultFromJson(j).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "metrics[0].half_width: missing"));
  j = good;
  j["metrics"][0]["runs"][1][2] = "x";
  EXPECT_THAT(EvaluationResultFromJson(j).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "metrics[0].runs[1][2]: not a number"));
  j = good;
  j["metrics"][0]["lower"] = 3;
  EXPECT_THAT(EvaluationResultFromJson(j).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "metrics[0].lower: not an array"));
  // A wrong type where nlohmann's typed get throws.
  j = good;
  j["seeds"] = "seven";
  EXPECT_THAT(EvaluationResultFromJson(j).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("run cache entry: ")));
}

}  // namespace
}  // namespace crirl::cli
