// client/cli/result_output: what the remote commands print and write.
#include "client/cli/result_output.h"

#include <fstream>
#include <sstream>
#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/temp_dir.h"

namespace crirl::cli {
namespace {

using ::testing::HasSubstr;

TEST(Progress, BarAndMib) {
  EXPECT_EQ(Bar(0.0), "[------------------------------]   0%");
  EXPECT_EQ(Bar(0.5), "[###############---------------]  50%");
  EXPECT_EQ(Bar(2.0), "[##############################] 100%");
  EXPECT_EQ(Mib(int64_t{3} << 19), "1.5");
}

TEST(ResultJson, FiniteResultCarriesTheJobIdVisitedRewardsAndTable) {
  client::JobResult r;
  r.header.mutable_diagnostics()->set_summary_json("{\"num_pairs\": 1}");
  r.header.add_theta(0.5);
  v1::VisitedReward* v = r.header.add_visited_rewards();
  v->set_state(2);
  v->set_action(1);
  v->set_reward(-0.25);
  r.table = Matrix::Constant(3, 2, 1.0);
  absl::StatusOr<nlohmann::json> doc = ResultJson("job-7", r);
  ASSERT_TRUE(doc.ok()) << doc.status();
  EXPECT_EQ((*doc)["job_id"], "job-7");
  EXPECT_EQ((*doc)["summary"]["num_pairs"], 1);
  EXPECT_EQ((*doc)["theta"][0], 0.5);
  const std::string text = doc->dump();
  EXPECT_THAT(text, HasSubstr("-0.25"));
  EXPECT_THAT(text, HasSubstr("reward_table"));
}

TEST(WriteTable, AContinuousResultHasNoTable) {
  EXPECT_EQ(WriteTable(Matrix(), "-").code(), absl::StatusCode::kFailedPrecondition);
  testutil::TempDir dir("crirl_result_output_test");
  ASSERT_TRUE(WriteTable(Matrix::Constant(2, 2, 0.5), dir.File("t.csv")).ok());
  std::ifstream in(dir.File("t.csv"));
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_THAT(text.str(), HasSubstr("0.5"));
  ASSERT_TRUE(WriteText(dir.File("x.txt"), "hello\n").ok());
  EXPECT_EQ(WriteText(dir.File("no/such/dir/x.txt"), "x").code(), absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace crirl::cli
