// server/http/json_api: the web view's /api/v1 routes answer from the gRPC
// calls of the same name (here over the in-process channel of the real
// service, tests/support/in_process_service.h): protobuf's JSON mapping of
// the answer, query parameters as request fields, and a gRPC error as its
// HTTP status with {"code", "message"}.
#include "server/http/json_api.h"

#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/in_process_service.h"
#include "tests/support/small_chain.h"

namespace crirl::http {
namespace {

using ::crirl::testutil::InProcessService;
using ::testing::HasSubstr;
using ::testing::StartsWith;

HttpRequest Get(const std::string& path,
                std::vector<std::pair<std::string, std::string>> query = {}) {
  HttpRequest req;
  req.method = "GET";
  req.path = path;
  req.query = std::move(query);
  return req;
}

// The answer's JSON body (null, and a test failure, when it is not JSON).
nlohmann::json Body(const HttpResponse& r) {
  EXPECT_EQ(r.content_type, "application/json; charset=utf-8");
  nlohmann::json j = nlohmann::json::parse(r.body, nullptr, /*allow_exceptions=*/false);
  EXPECT_FALSE(j.is_discarded()) << r.body;
  return j.is_discarded() ? nlohmann::json() : j;
}

void ExpectError(const HttpResponse& r, int status, const std::string& code,
                 const std::string& message) {
  EXPECT_EQ(r.status, status) << r.body;
  const nlohmann::json j = Body(r);
  EXPECT_EQ(j.value("code", ""), code);
  EXPECT_EQ(j.value("message", ""), message);
}

class JsonApiTest : public ::testing::Test {
 protected:
  void SetUp() override {
    service_ = InProcessService::Start();
    ASSERT_NE(service_, nullptr);
    api_ = std::make_unique<JsonApi>(service_->Channel(), "127.0.0.1:50051");
  }
  std::unique_ptr<InProcessService> service_;
  std::unique_ptr<JsonApi> api_;
};

TEST_F(JsonApiTest, DatasetRoutesAreTheJsonMappingOfTheGrpcAnswers) {
  v1::UploadDatasetResponse uploaded;
  ASSERT_TRUE(service_->UploadSmallChain(&uploaded).ok());
  const std::string id = uploaded.dataset().dataset_id();

  const HttpResponse list = api_->Handle(Get("/api/v1/datasets"));
  ASSERT_EQ(list.status, 200) << list.body;
  EXPECT_EQ(list.cache, "no-store");
  const nlohmann::json datasets = Body(list)["datasets"];
  ASSERT_EQ(datasets.size(), 1u) << list.body;
  EXPECT_EQ(datasets[0]["datasetId"], id);
  EXPECT_EQ(datasets[0]["numSteps"], "96") << "int64 is a JSON string in the proto mapping";

  const HttpResponse one = api_->Handle(Get("/api/v1/datasets/" + id));
  ASSERT_EQ(one.status, 200) << one.body;
  EXPECT_EQ(Body(one)["numEpisodes"], "12");
}

TEST_F(JsonApiTest, AJobIsListedByStateWatchedByLongPollAndReproducedAsACommand) {
  v1::UploadDatasetResponse uploaded;
  ASSERT_TRUE(service_->UploadSmallChain(&uploaded).ok());
  v1::SubmitJobRequest submit;
  *submit.mutable_spec() = testutil::SmallSpec(uploaded.dataset().dataset_id());
  v1::Job job;
  grpc::ClientContext context;
  ASSERT_TRUE(service_->Stub()->SubmitJob(&context, submit, &job).ok());

  // Long polls (up to 5 s each) until the stream ends with the job.
  nlohmann::json events = nlohmann::json::array();
  for (int poll = 0; poll < 120; ++poll) {
    const HttpResponse r = api_->Handle(
        Get("/api/v1/jobs/" + job.job_id() + "/events",
            {{"wait_ms", "5000"}, {"after_sequence", std::to_string(events.size())}}));
    ASSERT_EQ(r.status, 200) << r.body;
    const nlohmann::json body = Body(r);
    for (const nlohmann::json& e : body["events"]) events.push_back(e);
    if (body["finished"].get<bool>()) break;
  }
  ASSERT_FALSE(events.empty());
  EXPECT_EQ(events.back()["state"], "JOB_STATE_SUCCEEDED");

  // state=succeeded is JOB_STATE_SUCCEEDED.
  const HttpResponse done = api_->Handle(Get("/api/v1/jobs", {{"state", "succeeded"}}));
  ASSERT_EQ(done.status, 200) << done.body;
  ASSERT_EQ(Body(done)["jobs"].size(), 1u);
  EXPECT_EQ(Body(done)["jobs"][0]["jobId"], job.job_id());
  const HttpResponse queued = api_->Handle(Get("/api/v1/jobs", {{"state", "QUEUED"}}));
  ASSERT_EQ(queued.status, 200) << queued.body;
  EXPECT_EQ(Body(queued)["jobs"], nlohmann::json::array());

  const HttpResponse command = api_->Handle(Get("/api/v1/jobs/" + job.job_id() + "/command"));
  ASSERT_EQ(command.status, 200) << command.body;
  const std::string line = Body(command).value("command", "");
  EXPECT_THAT(line, StartsWith("crirl submit"));
  EXPECT_THAT(line, HasSubstr("--server 127.0.0.1:50051"));
  EXPECT_THAT(line, HasSubstr(uploaded.dataset().dataset_id()));
}

TEST_F(JsonApiTest, GrpcErrorsBecomeTheirHttpStatusWithCodeAndMessage) {
  ExpectError(api_->Handle(Get("/api/v1/jobs/job-0123456789abcdef")), 404, "NOT_FOUND",
              "job 'job-0123456789abcdef' not found");
  ExpectError(api_->Handle(Get("/api/v1/jobs", {{"page_size", "-1"}})), 400, "INVALID_ARGUMENT",
              "page_size: -1 is negative (0 means the default, 50)");
  ExpectError(api_->Handle(Get("/api/v1/jobs/job-1/result")), 404, "NOT_FOUND",
              "job 'job-1' not found");
}

TEST_F(JsonApiTest, BadQueriesRoutesAndMethodsAreRefusedBeforeAnyCall) {
  ExpectError(api_->Handle(Get("/api/v1/jobs", {{"page_size", "1"}, {"page_size", "2"}})), 400,
              "INVALID_ARGUMENT", "query: page_size is given twice");
  const HttpResponse unknown = api_->Handle(Get("/api/v1/jobs", {{"colour", "blue"}}));
  EXPECT_EQ(unknown.status, 400);
  EXPECT_THAT(Body(unknown).value("message", ""), StartsWith("query: "));
  ExpectError(api_->Handle(Get("/api/v1/jobs/job-1/events", {{"wait_ms", "9000"}})), 400,
              "INVALID_ARGUMENT", "wait_ms: \"9000\" is not an integer in [0, 5000]");
  ExpectError(api_->Handle(Get("/api/v1/widgets")), 404, "NOT_FOUND",
              "no API route /api/v1/widgets");

  HttpRequest post = Get("/api/v1/jobs");
  post.method = "POST";
  const HttpResponse refused = api_->Handle(post);
  EXPECT_EQ(refused.status, 405);
  EXPECT_EQ(Body(refused).value("message", ""), "the HTTP API is read-only (GET)");
  EXPECT_THAT(refused.headers, ::testing::Contains(std::pair<std::string, std::string>(
                                   "Allow", "GET")));
}

}  // namespace
}  // namespace crirl::http
