// proto/convert/result_document: a job's stored result as the document
// `crirl result --out` saves is the in-process document of `crirl solve
// --out` (core/formats' writer) with the job id added (and, continuous,
// without "value_bandwidth").
#include "proto/convert/result_document.h"

#include <string>

#include <nlohmann/json.hpp>

#include "core/continuous/continuous_crirl.h"
#include "core/continuous/knn_reward.h"
#include "core/crirl.h"
#include "core/formats/result_json.h"
#include "core/formats/reward_model_json.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "proto/convert/stored_result.h"
#include "tests/support/status_matchers.h"

namespace crirl::convert {
namespace {

using ::crirl::testutil::StatusIs;

// The stored table rows as the matrix that follows the header.
Matrix TableOf(const v1::store::StoredResult& stored) {
  if (stored.table_size() == 0) return Matrix();
  Matrix table(stored.table_size(), stored.table(0).values_size());
  for (int s = 0; s < stored.table_size(); ++s) {
    for (int a = 0; a < stored.table(s).values_size(); ++a) table(s, a) = stored.table(s).values(a);
  }
  return table;
}

CrIrlResult FiniteResult() {
  CrIrlResult r;
  r.theta = (Vector(4) << 0.5, -1.0, 0.1 + 0.2, 2.0).finished();
  r.pair_state = {0, 1, 1};
  r.pair_action = {1, 0, 1};
  r.reward = (Vector(3) << 0.6, -0.8, 0.0).finished();
  r.table = (Matrix(2, 2) << -1.0, 0.6, -0.8, 0.0).finished();
  r.summary.num_pairs = 3;
  return r;
}

TEST(ResultDocumentJson, FiniteIsTheInProcessDocumentWithTheJobId) {
  const CrIrlResult r = FiniteResult();
  const v1::store::StoredResult stored = ToStoredResult("job-7", r);
  auto doc = ResultDocumentJson("job-7", stored.header(), TableOf(stored));
  ASSERT_TRUE(doc.ok()) << doc.status();
  nlohmann::json expected = formats::ResultToJson(r);
  EXPECT_FALSE(expected.contains("job_id"));
  expected["job_id"] = "job-7";
  EXPECT_EQ(doc->dump(), expected.dump());
  EXPECT_EQ((*doc)["job_id"], "job-7");
  EXPECT_EQ((*doc)["theta"][2].get<double>(), 0.1 + 0.2);
}

TEST(ResultDocumentJson, FiniteWithoutTheTableHasNoRewardTable) {
  CrIrlResult r = FiniteResult();
  const v1::store::StoredResult stored = ToStoredResult("job-7", r);
  auto doc = ResultDocumentJson("job-7", stored.header(), Matrix());
  ASSERT_TRUE(doc.ok()) << doc.status();
  r.table.reset();
  nlohmann::json expected = formats::ResultToJson(r);
  expected["job_id"] = "job-7";
  EXPECT_EQ(doc->dump(), expected.dump());
}

ContinuousCrIrlResult ContinuousResult() {
  ContinuousCrIrlResult r;
  r.theta = (Vector(1) << -0.75).finished();
  auto model = KnnRewardModel::Create((Matrix(2, 1) << 0.0, 1.0).finished(),
                                      (Matrix(2, 1) << -1.0, 1.0).finished(),
                                      (Vector(2) << 0.25, -0.5).finished());
  EXPECT_TRUE(model.ok()) << model.status();
  if (model.ok()) r.model = *std::move(model);
  r.summary.num_pairs = 2;
  return r;
}

TEST(ResultDocumentJson, ContinuousIsTheInProcessDocumentWithTheJobId) {
  const ContinuousCrIrlResult r = ContinuousResult();
  ASSERT_TRUE(r.model.has_value());
  const v1::store::StoredResult stored = ToStoredResult("job-8", r);
  auto doc = ResultDocumentJson("job-8", stored.header(), Matrix());
  ASSERT_TRUE(doc.ok()) << doc.status();
  nlohmann::json expected = formats::ContinuousResultToJson(r);
  expected["job_id"] = "job-8";
  // The one key the in-process document has alone: the stored result does
  // not keep the V estimate's bandwidth (docs/file-formats.md).
  ASSERT_TRUE(expected.contains("value_bandwidth"));
  EXPECT_FALSE(doc->contains("value_bandwidth"));
  expected.erase("value_bandwidth");
  EXPECT_EQ(doc->dump(), expected.dump());
}

TEST(ResultDocumentJson, AMalformedStoredModelIsAnError) {
  const v1::store::StoredResult stored = ToStoredResult("job-8", ContinuousResult());
  v1::ResultHeader header = stored.header();
  header.mutable_continuous_model()->add_values(1.0);  // one value more than support points
  EXPECT_THAT(ResultDocumentJson("job-8", header, Matrix()).status(),
              StatusIs(absl::StatusCode::kDataLoss));
}

}  // namespace
}  // namespace crirl::convert
