// server/service/crirl_service: the handlers of crirl.v1.CrIrl on their own
// (tests/support/in_process_service.h: a real SQLite store in a temp dir and
// a real job manager, over the in-process channel with the generated stub):
// an upload -> job -> result round trip, the field named by each
// validation error, NOT_FOUND, the limits that are RESOURCE_EXHAUSTED,
// paging, and BeginShutdown ending open watches.
#include "server/service/crirl_service.h"

#include <algorithm>
#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include <grpcpp/grpcpp.h>

#include "absl/time/time.h"
#include "core/continuous/continuous_crirl.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/in_process_service.h"
#include "tests/support/small_chain.h"

namespace crirl::service {
namespace {

using ::crirl::testutil::InProcessService;
using ::crirl::testutil::InProcessServiceOptions;
using ::testing::HasSubstr;
using ::testing::SizeIs;
using ::testing::StartsWith;

// A context whose call ends within 60 s whatever the service does.
std::unique_ptr<grpc::ClientContext> Context() {
  auto context = std::make_unique<grpc::ClientContext>();
  context->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
  return context;
}

std::string UploadedId(InProcessService& service) {
  v1::UploadDatasetResponse response;
  const grpc::Status st = service.UploadSmallChain(&response);
  EXPECT_TRUE(st.ok()) << st.error_message();
  return response.dataset().dataset_id();
}

v1::Job Submit(v1::CrIrl::Stub& stub, const v1::JobSpec& spec, grpc::Status* status) {
  v1::SubmitJobRequest request;
  *request.mutable_spec() = spec;
  v1::Job job;
  *status = stub.SubmitJob(Context().get(), request, &job);
  return job;
}

v1::Job Submitted(v1::CrIrl::Stub& stub, const std::string& dataset_id) {
  grpc::Status st;
  v1::Job job = Submit(stub, testutil::SmallSpec(dataset_id), &st);
  EXPECT_TRUE(st.ok()) << st.error_message();
  return job;
}

grpc::Status GetJob(v1::CrIrl::Stub& stub, const std::string& job_id) {
  v1::GetJobRequest request;
  request.set_job_id(job_id);
  v1::Job job;
  return stub.GetJob(Context().get(), request, &job);
}

grpc::Status ListJobs(v1::CrIrl::Stub& stub, const v1::ListJobsRequest& request,
                      v1::ListJobsResponse* response) {
  return stub.ListJobs(Context().get(), request, response);
}

// The events of one WatchJob call and its status.
struct Watched {
  std::vector<v1::JobEvent> events;
  grpc::Status status;
};
Watched Watch(v1::CrIrl::Stub& stub, const std::string& job_id, int64_t after_sequence = 0) {
  v1::WatchJobRequest request;
  request.set_job_id(job_id);
  request.set_after_sequence(after_sequence);
  auto context = Context();
  auto reader = stub.WatchJob(context.get(), request);
  Watched out;
  v1::JobEvent event;
  while (reader->Read(&event)) out.events.push_back(event);
  out.status = reader->Finish();
  return out;
}

void ExpectError(const grpc::Status& st, grpc::StatusCode code, const std::string& message) {
  EXPECT_EQ(st.error_code(), code) << st.error_message();
  EXPECT_EQ(st.error_message(), message);
}

// The service with options_ (set them before Start), and a stub of it.
class CrIrlServiceTest : public ::testing::Test {
 protected:
  void Start() {
    service_ = InProcessService::Start(options_);
    ASSERT_NE(service_, nullptr);
    stub_ = service_->Stub();
  }
  InProcessServiceOptions options_;
  std::unique_ptr<InProcessService> service_;
  std::unique_ptr<v1::CrIrl::Stub> stub_;
};

TEST_F(CrIrlServiceTest, UploadSubmitWatchAndResultRoundTrip) {
  ASSERT_NO_FATAL_FAILURE(Start());

  v1::UploadDatasetResponse first, again;
  ASSERT_TRUE(service_->UploadSmallChain(&first).ok());
  EXPECT_TRUE(first.created());
  EXPECT_THAT(first.dataset().dataset_id(), StartsWith("sha256:"));
  EXPECT_EQ(first.dataset().num_steps(), 96);
  EXPECT_EQ(first.dataset().num_episodes(), 12);
  ASSERT_TRUE(service_->UploadSmallChain(&again).ok());
  EXPECT_FALSE(again.created()) << "the same content is stored once";
  EXPECT_EQ(again.dataset().dataset_id(), first.dataset().dataset_id());

  v1::GetDatasetRequest get;
  get.set_dataset_id(first.dataset().dataset_id());
  v1::DatasetInfo info;
  ASSERT_TRUE(stub_->GetDataset(Context().get(), get, &info).ok());
  EXPECT_EQ(info.num_steps(), 96);
  EXPECT_EQ(info.create_time().seconds(), first.dataset().create_time().seconds());

  const v1::Job job = Submitted(*stub_, first.dataset().dataset_id());
  EXPECT_THAT(job.job_id(), StartsWith("job-"));
  EXPECT_EQ(job.spec().dataset_id(), first.dataset().dataset_id());
  const Watched watched = Watch(*stub_, job.job_id());
  ASSERT_TRUE(watched.status.ok()) << watched.status.error_message();
  ASSERT_FALSE(watched.events.empty());
  EXPECT_EQ(watched.events.front().sequence(), 1);
  EXPECT_EQ(watched.events.back().state(), v1::JOB_STATE_SUCCEEDED);
  // after_sequence resumes after the events already seen: nothing is repeated.
  const Watched rest = Watch(*stub_, job.job_id(), watched.events.back().sequence());
  ASSERT_TRUE(rest.status.ok()) << rest.status.error_message();
  EXPECT_THAT(rest.events, SizeIs(0));

  // The result: a header naming the job, then the 6 x 2 reward table in
  // chunks of rows_per_chunk rows.
  v1::GetResultRequest result_request;
  result_request.set_job_id(job.job_id());
  result_request.set_rows_per_chunk(4);
  auto context = Context();
  auto reader = stub_->GetResult(context.get(), result_request);
  std::vector<v1::ResultChunk> chunks;
  v1::ResultChunk chunk;
  while (reader->Read(&chunk)) chunks.push_back(chunk);
  ASSERT_TRUE(reader->Finish().ok());
  ASSERT_THAT(chunks, SizeIs(3));
  EXPECT_EQ(chunks[0].header().job_id(), job.job_id());
  EXPECT_EQ(chunks[0].header().num_states(), 6);
  EXPECT_EQ(chunks[0].header().num_actions(), 2);
  EXPECT_EQ(chunks[1].table_rows().first_state(), 0);
  EXPECT_THAT(chunks[1].table_rows().rows(), SizeIs(4));
  EXPECT_EQ(chunks[2].table_rows().first_state(), 4);
  EXPECT_THAT(chunks[2].table_rows().rows(), SizeIs(2));
  EXPECT_THAT(chunks[2].table_rows().rows(0).values(), SizeIs(2));

  // EvaluateReward answers from the same table: one reward per pair asked.
  v1::EvaluateRewardRequest evaluate;
  evaluate.set_job_id(job.job_id());
  evaluate.add_states(5);
  evaluate.add_actions(1);
  v1::EvaluateRewardResponse rewards;
  ASSERT_TRUE(stub_->EvaluateReward(Context().get(), evaluate, &rewards).ok());
  ASSERT_THAT(rewards.rewards(), SizeIs(1));
  EXPECT_EQ(rewards.rewards(0), chunks[2].table_rows().rows(1).values(1));
}

TEST_F(CrIrlServiceTest, ValidationErrorsNameTheField) {
  ASSERT_NO_FATAL_FAILURE(Start());
  const auto kInvalid = grpc::StatusCode::INVALID_ARGUMENT;

  ExpectError(GetJob(*stub_, ""), kInvalid, "job_id: required");
  ExpectError(GetJob(*stub_, std::string(300, 'j')), kInvalid, "job_id: 300 bytes, at most 256");
  v1::DeleteDatasetRequest delete_dataset;
  v1::DeleteDatasetResponse deleted;
  ExpectError(stub_->DeleteDataset(Context().get(), delete_dataset, &deleted), kInvalid,
              "dataset_id: required");

  v1::ListJobsRequest list;
  v1::ListJobsResponse listed;
  list.set_page_size(-1);
  ExpectError(ListJobs(*stub_, list, &listed), kInvalid,
              "page_size: -1 is negative (0 means the default, 50)");
  list.set_page_size(0);
  list.set_state(static_cast<v1::JobState>(99));
  ExpectError(ListJobs(*stub_, list, &listed), kInvalid, "state: 99 is not a JobState");
  list.set_state(v1::JOB_STATE_UNSPECIFIED);
  list.set_page_token("junk");
  const grpc::Status junk = ListJobs(*stub_, list, &listed);
  EXPECT_EQ(junk.error_code(), kInvalid);
  EXPECT_THAT(junk.error_message(), StartsWith("page_token: not a token returned by jobs listing"));

  grpc::Status st;
  Submit(*stub_, v1::JobSpec(), &st);
  ExpectError(st, kInvalid, "spec.dataset_id: is required");

  const Watched watched = Watch(*stub_, "job-1", -3);
  ExpectError(watched.status, kInvalid, "after_sequence: -3 is negative");

  // An upload whose first message is a chunk.
  v1::UploadDatasetResponse response;
  auto context = Context();
  auto writer = stub_->UploadDataset(context.get(), &response);
  v1::UploadDatasetRequest chunk_first;
  chunk_first.mutable_chunk()->add_finite_steps()->set_state(1);
  writer->Write(chunk_first);
  writer->WritesDone();
  ExpectError(writer->Finish(), kInvalid, "header: the first message must carry the header");
}

TEST_F(CrIrlServiceTest, UnknownIdsAreNotFound) {
  ASSERT_NO_FATAL_FAILURE(Start());
  const auto kNotFound = grpc::StatusCode::NOT_FOUND;

  ExpectError(GetJob(*stub_, "job-0123456789abcdef"), kNotFound,
              "job 'job-0123456789abcdef' not found");
  v1::CancelJobRequest cancel;
  cancel.set_job_id("job-0123456789abcdef");
  v1::Job job;
  EXPECT_EQ(stub_->CancelJob(Context().get(), cancel, &job).error_code(), kNotFound);
  EXPECT_EQ(Watch(*stub_, "job-0123456789abcdef").status.error_code(), kNotFound);

  v1::GetDatasetRequest get;
  get.set_dataset_id("sha256:" + std::string(64, '0'));
  v1::DatasetInfo info;
  EXPECT_EQ(stub_->GetDataset(Context().get(), get, &info).error_code(), kNotFound);
  grpc::Status st;
  Submit(*stub_, testutil::SmallSpec(get.dataset_id()), &st);
  ExpectError(st, kNotFound, "spec.dataset_id: dataset '" + get.dataset_id() + "' not found");
}

TEST_F(CrIrlServiceTest, LimitsAreResourceExhaustedNamingTheLimit) {
  options_.service.max_dataset_bytes = 512;  // the header fits, the steps do not
  options_.service.max_watch_streams_per_tenant = 1;
  ASSERT_NO_FATAL_FAILURE(Start());
  const auto kExhausted = grpc::StatusCode::RESOURCE_EXHAUSTED;

  v1::UploadDatasetResponse response;
  const grpc::Status upload = service_->UploadSmallChain(&response);
  EXPECT_EQ(upload.error_code(), kExhausted) << upload.error_message();
  EXPECT_THAT(upload.error_message(),
              StartsWith("dataset exceeds the server's limit of 512 bytes ("));
  EXPECT_THAT(upload.error_message(), HasSubstr("raise the server's --max-dataset-mb"));

  // The dense sample limit of the core's continuous solver.
  v1::JobSpec spec = testutil::SmallSpec("sha256:" + std::string(64, '0'));
  const int32_t limit = ContinuousCrIrlOptions().max_samples;
  spec.set_max_samples(limit + 1);
  grpc::Status st;
  Submit(*stub_, spec, &st);
  ExpectError(st, kExhausted,
              "spec.max_samples: " + std::to_string(limit + 1) + " is above this server's limit " +
                  std::to_string(limit) + " (the dense solver is O(n^3))");
}

TEST_F(CrIrlServiceTest, OpenWatchStreamsAreCappedAndShutdownEndsThemUnavailable) {
  options_.service.max_watch_streams_per_tenant = 1;
  options_.jobs.workers = 1;
  ASSERT_NO_FATAL_FAILURE(Start());
  const std::string dataset_id = UploadedId(*service_);
  service_->gate().Close();  // the job's worker stops at the gate: it stays RUNNING
  const v1::Job job = Submitted(*stub_, dataset_id);
  ASSERT_TRUE(service_->gate().AwaitBlocked(1, absl::Seconds(30)));

  // One stream open: the tenant's second is refused.
  v1::WatchJobRequest request;
  request.set_job_id(job.job_id());
  auto context = Context();
  auto open = stub_->WatchJob(context.get(), request);
  v1::JobEvent event;
  ASSERT_TRUE(open->Read(&event));  // the stream is open once its first event arrived
  const Watched second = Watch(*stub_, job.job_id());
  EXPECT_EQ(second.status.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_THAT(second.status.error_message(), HasSubstr("--max-watch-streams-per-tenant"));

  // The result of a job that has not finished is not there yet.
  v1::EvaluateRewardRequest evaluate;
  evaluate.set_job_id(job.job_id());
  v1::EvaluateRewardResponse rewards;
  const grpc::Status early = stub_->EvaluateReward(Context().get(), evaluate, &rewards);
  EXPECT_EQ(early.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_THAT(early.error_message(),
              HasSubstr("; its result exists once it has SUCCEEDED (watch it until it finishes)"));

  // BeginShutdown ends the open stream UNAVAILABLE, saying where to resume.
  int64_t last = event.sequence();
  service_->service().BeginShutdown();
  while (open->Read(&event)) last = event.sequence();
  const grpc::Status ended = open->Finish();
  EXPECT_EQ(ended.error_code(), grpc::StatusCode::UNAVAILABLE) << ended.error_message();
  EXPECT_THAT(ended.error_message(),
              HasSubstr("watch again with after_sequence = " + std::to_string(last) + ")"));
}

TEST_F(CrIrlServiceTest, ListJobsPagesWithinTheClampedPageSize) {
  options_.service.default_page_size = 1;
  options_.service.max_page_size = 2;
  ASSERT_NO_FATAL_FAILURE(Start());
  const std::string dataset_id = UploadedId(*service_);
  std::vector<std::string> submitted;
  for (int i = 0; i < 3; ++i) submitted.push_back(Submitted(*stub_, dataset_id).job_id());

  v1::ListJobsRequest request;
  v1::ListJobsResponse page;
  ASSERT_TRUE(ListJobs(*stub_, request, &page).ok());  // page_size 0: the default
  EXPECT_THAT(page.jobs(), SizeIs(1));
  request.set_page_size(100);  // clamped to max_page_size
  std::vector<std::string> listed;
  std::vector<int> page_sizes;
  std::string jobs_token;
  do {
    page.Clear();
    ASSERT_TRUE(ListJobs(*stub_, request, &page).ok());
    page_sizes.push_back(page.jobs_size());
    for (const v1::Job& job : page.jobs()) listed.push_back(job.job_id());
    request.set_page_token(page.next_page_token());
    if (jobs_token.empty()) jobs_token = page.next_page_token();
  } while (!page.next_page_token().empty());
  EXPECT_EQ(page_sizes, (std::vector<int>{2, 1}));
  std::sort(submitted.begin(), submitted.end());
  std::sort(listed.begin(), listed.end());
  EXPECT_EQ(listed, submitted);

  // A token of the job listing is not one of the dataset listing.
  v1::ListDatasetsRequest datasets_request;
  v1::ListDatasetsResponse datasets;
  ASSERT_TRUE(stub_->ListDatasets(Context().get(), datasets_request, &datasets).ok());
  EXPECT_THAT(datasets.datasets(), SizeIs(1));
  EXPECT_TRUE(datasets.next_page_token().empty());
  datasets_request.set_page_token(jobs_token);
  const grpc::Status replayed = stub_->ListDatasets(Context().get(), datasets_request, &datasets);
  EXPECT_EQ(replayed.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(replayed.error_message(),
              StartsWith("page_token: not a token returned by datasets listing"));
}

TEST(ServiceOptions, ValidateNamesTheOption) {
  EXPECT_TRUE(ServiceOptions().Validate().ok());
  ServiceOptions o;
  o.max_dataset_bytes = 0;
  EXPECT_EQ(o.Validate().message(), "max_dataset_bytes: 0 must be > 0");
  o = ServiceOptions();
  o.max_message_bytes = int64_t{1} << 31;
  EXPECT_EQ(o.Validate().message(), "max_message_bytes: 2147483648 must be in [1, 2^31)");
  o = ServiceOptions();
  o.max_uploads_per_tenant = -1;
  EXPECT_THAT(std::string(o.Validate().message()),
              StartsWith("max_watch_streams_per_tenant / max_uploads_per_tenant: 64 / -1"));
  o = ServiceOptions();
  o.default_page_size = 2000;
  EXPECT_EQ(o.Validate().message(), "default_page_size: 2000 must be in [1, max_page_size = 1000]");
  EXPECT_EQ(o.Validate().code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace crirl::service
