// crirl eval's curves.csv reader: the metric's columns by name, on the CSV
// lexer's rules (comments, CRLF, trimmed fields), errors naming file, line,
// column and field.
#include "core/formats/curves_csv.h"

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "tests/support/status_matchers.h"

namespace crirl::formats {
namespace {

using ::crirl::testutil::StatusIs;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

std::string Write(const std::string& name, const std::string& text) {
  const std::string path = (std::filesystem::path(::testing::TempDir()) / name).string();
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

constexpr char kCurves[] =
    "iteration,return_mean,return_ci_low,return_ci_high,kl_mean,kl_ci_low,kl_ci_high\r\n"
    "# a comment\n"
    "0, -394.5,-400,-389,22.5,22,23\n"
    "\n"
    "10,-300,-310,-290,20,19.5,20.5\n";

TEST(CurvesCsv, ReadsTheMetricsColumnsByName) {
  const std::string path = Write("curves.csv", kCurves);
  absl::StatusOr<Curve> r = ReadEvalCurve(path, "return");
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_THAT(r->x, ElementsAre(0, 10));
  EXPECT_THAT(r->mean, ElementsAre(-394.5, -300));
  EXPECT_THAT(r->lower, ElementsAre(-400, -310));
  EXPECT_THAT(r->upper, ElementsAre(-389, -290));
  absl::StatusOr<Curve> kl = ReadEvalCurve(path, "kl");
  ASSERT_TRUE(kl.ok()) << kl.status();
  EXPECT_THAT(kl->mean, ElementsAre(22.5, 20));
  EXPECT_THAT(CurveMetrics({"iteration", "return_mean", "return_ci_low", "k_mean"}),
              ElementsAre("return", "k"));
}

TEST(CurvesCsv, NoIntervalColumnsGiveNoBand) {
  absl::StatusOr<Curve> r = ReadEvalCurve(Write("mean_only.csv", "iteration,k_mean\n0,1\n5,2\n"), "k");
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_THAT(r->mean, ElementsAre(1, 2));
  EXPECT_TRUE(r->lower.empty() && r->upper.empty());
}

// A file a reader refuses: its INVALID_ARGUMENT message is the file's path
// followed by `error` (line, column and field, then what is wrong).
struct BadFile {
  const char* name;
  std::string text;
  const char* error;
};

template <typename Read>
void ExpectEachRefusedNamingThePath(const std::vector<BadFile>& cases, Read read) {
  for (const BadFile& c : cases) {
    SCOPED_TRACE(c.name);
    const std::string path = Write(c.name, c.text);
    EXPECT_THAT(read(path),
                StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr(path + c.error)));
  }
}

TEST(CurvesCsv, ErrorsNameTheFileLineAndField) {
  const std::string path = Write("c.csv", kCurves);
  EXPECT_THAT(ReadEvalCurve(path, "success"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr(path + ":1:1: no column success_mean (metrics: return, kl)")));
  ExpectEachRefusedNamingThePath(
      {
          {"bad.csv", "iteration,return_mean\n0,1\n10,x\n",
           ":3:2 (return_mean): \"x\" is not a number"},
          {"nan.csv", "iteration,return_mean\n0,nan\n", ":2:2 (return_mean)"},
          {"short.csv", "iteration,return_mean,kl_mean\n0,1\n", ":2:3 (kl_mean): missing field"},
          {"header.csv", "step,return_mean\n0,1\n", ":1:1: an eval curves header starts"},
          {"empty.csv", "iteration,return_mean\n", ": no data rows (only a header)"},
      },
      [](const std::string& file) { return ReadEvalCurve(file, "return"); });
  EXPECT_THAT(ReadEvalCurve("/nonexistent/curves.csv", "return"), StatusIs(absl::StatusCode::kNotFound));
}

// An experiment figure as crirl experiment writes it: quoted labels (one
// with a comma), series in order of first appearance.
TEST(CurvesCsv, ReadsAnExperimentFiguresSeries) {
  const std::string path = Write("fig.csv",
                                 "series,x,mean,ci_low,ci_high\n"
                                 "\"k*\",0,-0.6,-0.6,-0.6\n"
                                 "\"k*\",300,-0.6,-0.6,-0.6\n"
                                 "\"CR-IRL (eco-r, best)\",0,-0.2,-0.25,-0.15\n"
                                 "\"CR-IRL (eco-r, best)\",10,-0.3,-0.35,-0.25\n"
                                 "bare,0,1,1,1\n");
  ASSERT_TRUE(*IsExperimentFigureCsv(path));
  EXPECT_FALSE(*IsExperimentFigureCsv(Write("eval.csv", kCurves)));
  absl::StatusOr<std::vector<NamedCurve>> f = ReadExperimentFigure(path);
  ASSERT_TRUE(f.ok()) << f.status();
  ASSERT_EQ(f->size(), 3u);
  EXPECT_EQ((*f)[0].name, "k*");
  EXPECT_THAT((*f)[0].curve.x, ElementsAre(0, 300));
  EXPECT_EQ((*f)[1].name, "CR-IRL (eco-r, best)");
  EXPECT_THAT((*f)[1].curve.mean, ElementsAre(-0.2, -0.3));
  EXPECT_THAT((*f)[1].curve.lower, ElementsAre(-0.25, -0.35));
  EXPECT_THAT((*f)[1].curve.upper, ElementsAre(-0.15, -0.25));
  EXPECT_EQ((*f)[2].name, "bare");
}

TEST(CurvesCsv, ExperimentFigureErrorsNameTheLineAndField) {
  const std::string head = "series,x,mean,ci_low,ci_high\n";
  ExpectEachRefusedNamingThePath(
      {
          {"q.csv", head + "\"open,0,1,1,1\n", ":2:1 (series): unterminated quote"},
          {"v.csv", head + "\"a, b\",0,1,x,1\n", ":2:4 (ci_low): \"x\" is not a number"},
          {"f.csv", head + "\"a\",0,1,1\n", ":2:5 (ci_high): missing field"},
          {"h.csv", "series,x,mean\n\"a\",0,1\n", ":1:1: an experiment figure header"},
      },
      [](const std::string& file) { return ReadExperimentFigure(file); });
}

}  // namespace
}  // namespace crirl::formats
