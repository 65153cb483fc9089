// The service as a team would expose it: bearer tokens and tenants, TLS,
// upload integrity, unparseable requests, memory bounds at SubmitJob, one
// server per store. Real gRPC on 127.0.0.1:0 (service_harness.h).
#include <atomic>
#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "absl/time/clock.h"

#include "client/lib/client.h"
#include "crirl/v1/crirl.grpc.pb.h"
#include "crirl/v1/crirl.pb.h"
#include "server/jobs/sqlite_job_store.h"
#include "tests/integration/raw_call.h"
#include "tests/integration/service_harness.h"
#include "tests/support/dataset_headers.h"

namespace crirl {
namespace {

using ::testing::HasSubstr;
using testing_support::HarnessOptions;
using testing_support::kTokenA;
using testing_support::kTokenAdmin;
using testing_support::kTokenB;
using testing_support::RawStreamCall;
using testing_support::RawUnaryCall;
using testing_support::ServiceHarness;
using testing_support::SmallChain;
using testing_support::SmallSpec;

// A 10 s deadline and, unless `token` is empty, its bearer token.
void Authorize(grpc::ClientContext* context, const std::string& token) {
  context->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  if (!token.empty()) context->AddMetadata("authorization", std::string("Bearer ") + token);
}

// One unary call with raw request bytes.
grpc::Status RawUnary(grpc::Channel* channel, const std::string& method, const std::string& bytes,
                      const std::string& token = kTokenA) {
  grpc::GenericStub stub(channel->shared_from_this());
  grpc::ClientContext context;
  Authorize(&context, token);
  return RawUnaryCall(stub, &context, method, bytes);
}

// An UploadDataset stream of raw messages.
grpc::Status RawUpload(grpc::Channel* channel, const std::vector<std::string>& messages,
                       const std::string& token = kTokenA) {
  grpc::GenericStub stub(channel->shared_from_this());
  grpc::ClientContext context;
  Authorize(&context, token);
  return RawStreamCall(stub, &context, "/crirl.v1.CrIrl/UploadDataset", messages);
}

std::string Serialized(const google::protobuf::Message& m) { return m.SerializeAsString(); }

v1::UploadDatasetRequest SmallHeader() {
  v1::UploadDatasetRequest r;
  *r.mutable_header() = testutil::FiniteHeader(6, 2);
  return r;
}

v1::UploadDatasetRequest SmallChunk(int episodes) {
  v1::UploadDatasetRequest r;
  for (int e = 0; e < episodes; ++e) {
    for (int t = 0; t < 4; ++t) {
      v1::FiniteStep* s = r.mutable_chunk()->add_finite_steps();
      s->set_episode(e);
      s->set_t(t);
      s->set_state(t);
      s->set_action(1);
    }
  }
  return r;
}

int64_t NumDatasets(jobs::SqliteJobStore& store) {
  auto all = store.ListDatasets(jobs::Scope::All(), "", "", 0);
  EXPECT_TRUE(all.ok()) << all.status();
  return all.ok() ? static_cast<int64_t>(all->size()) : -1;
}

TEST(SecureServer, CallsWithoutAValidTokenAreUnauthenticatedAndHealthStaysOpen) {
  auto h = ServiceHarness::Start(HarnessOptions{});
  ASSERT_NE(h, nullptr);
  auto none = h->Connect("");
  auto wrong = h->Connect("token-of-nobody-at-all-0000");
  EXPECT_EQ(none->ListDatasets().status().code(), absl::StatusCode::kUnauthenticated);
  EXPECT_THAT(std::string(none->ListDatasets().status().message()), HasSubstr("bearer token"));
  EXPECT_EQ(wrong->ListJobs().status().code(), absl::StatusCode::kUnauthenticated);
  EXPECT_EQ(wrong->UploadFinite(SmallChain()).status().code(),
            absl::StatusCode::kUnauthenticated);
  EXPECT_EQ(NumDatasets(h->store()), 0);
  // grpc.health.v1.Health/Check with an empty request (all services).
  auto channel = h->Channel(false);
  EXPECT_TRUE(RawUnary(channel.get(), "/grpc.health.v1.Health/Check", "", "").ok());
}

TEST(SecureServer, ATenantCannotSeeListEvaluateOrDeleteAnotherTenantsResources) {
  auto h = ServiceHarness::Start(HarnessOptions{});
  ASSERT_NE(h, nullptr);
  auto a = h->Connect(kTokenA);
  auto b = h->Connect(kTokenB);
  auto admin = h->Connect(kTokenAdmin);
  auto up = a->UploadFinite(SmallChain());
  ASSERT_TRUE(up.ok()) << up.status();
  const std::string dataset = up->dataset.dataset_id();
  EXPECT_EQ(up->dataset.tenant(), "a");
  auto job = a->Submit(SmallSpec(dataset), "request-1");
  ASSERT_TRUE(job.ok()) << job.status();
  EXPECT_EQ(job->tenant(), "a");
  ASSERT_TRUE(a->Watch(job->job_id(), [](const v1::JobEvent&) { return true; }).ok());
  ASSERT_EQ(a->GetJob(job->job_id())->state(), v1::JOB_STATE_SUCCEEDED);

  const auto nf = absl::StatusCode::kNotFound;
  EXPECT_EQ(b->GetDataset(dataset).status().code(), nf);
  EXPECT_EQ(b->ListDatasets()->datasets_size(), 0);
  EXPECT_EQ(b->GetJob(job->job_id()).status().code(), nf);
  EXPECT_EQ(b->ListJobs()->jobs_size(), 0);
  EXPECT_EQ(b->GetResult(job->job_id()).status().code(), nf);
  EXPECT_EQ(b->EvaluateFinite(job->job_id(), {0}, {1}).status().code(), nf);
  EXPECT_EQ(b->Cancel(job->job_id()).status().code(), nf);
  EXPECT_EQ(b->Delete(job->job_id()).code(), nf);
  EXPECT_EQ(b->DeleteDataset(dataset).code(), nf);
  EXPECT_EQ(b->Submit(SmallSpec(dataset)).status().code(), nf);
  // Request ids are per tenant: B's "request-1" is a new job, not A's.
  auto b_up = b->UploadFinite(SmallChain());
  ASSERT_TRUE(b_up.ok()) << b_up.status();
  EXPECT_TRUE(b_up->created) << "B's copy of the same content is B's own row";
  EXPECT_EQ(b_up->dataset.dataset_id(), dataset);
  auto b_job = b->Submit(SmallSpec(dataset), "request-1");
  ASSERT_TRUE(b_job.ok()) << b_job.status();
  EXPECT_NE(b_job->job_id(), job->job_id());
  EXPECT_EQ(b_job->tenant(), "b");

  // A still has everything; the admin sees both tenants.
  EXPECT_TRUE(a->GetDataset(dataset).ok());
  EXPECT_EQ(a->ListJobs()->jobs_size(), 1);
  EXPECT_EQ(admin->ListDatasets()->datasets_size(), 2);
  EXPECT_EQ(admin->ListJobs()->jobs_size(), 2);
  EXPECT_TRUE(admin->GetResult(job->job_id()).ok());
}

TEST(SecureServer, TlsRoundTripWithTheClientLibrary) {
  auto h = ServiceHarness::Start([](HarnessOptions& o) { o.tls = true; });
  ASSERT_NE(h, nullptr);
  auto tls = h->Connect(kTokenA, /*tls=*/true);
  auto up = tls->UploadFinite(SmallChain());
  ASSERT_TRUE(up.ok()) << up.status();
  EXPECT_EQ(tls->ListDatasets()->datasets_size(), 1);
  // A plaintext client cannot talk to the TLS port.
  client::ClientOptions plain;
  plain.timeout = std::chrono::seconds(5);
  plain.token = kTokenA;
  auto c = client::Client::Connect(h->target(), plain);
  ASSERT_TRUE(c.ok());
  EXPECT_EQ((*c)->ListDatasets().status().code(), absl::StatusCode::kUnavailable);
}

TEST(SecureServer, AnUnparseableMessageInTheUploadStoresNothing) {
  auto h = ServiceHarness::Start(HarnessOptions{});
  ASSERT_NE(h, nullptr);
  auto channel = h->Channel(false);
  // Field 2 (chunk) announced with 50 bytes but 3 sent: not a message.
  const std::string garbage = "\x12\x32\x0a\x02\x08";
  grpc::Status st =
      RawUpload(channel.get(), {Serialized(SmallHeader()), Serialized(SmallChunk(3)), garbage,
                                Serialized(SmallChunk(1))});
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << st.error_message();
  EXPECT_THAT(st.error_message(), HasSubstr("message 2"));
  EXPECT_EQ(NumDatasets(h->store()), 0);
  // The same stream without the bad message is stored.
  st = RawUpload(channel.get(), {Serialized(SmallHeader()), Serialized(SmallChunk(3))});
  EXPECT_TRUE(st.ok()) << st.error_message();
  EXPECT_EQ(NumDatasets(h->store()), 1);
}

TEST(SecureServer, AnnouncedStepCountOrShaThatDoNotMatchAreDataLoss) {
  auto h = ServiceHarness::Start(HarnessOptions{});
  ASSERT_NE(h, nullptr);
  auto channel = h->Channel(false);
  v1::UploadDatasetRequest header = SmallHeader();
  header.mutable_header()->set_expected_num_steps(13);  // 3 episodes x 4 steps = 12
  grpc::Status st = RawUpload(channel.get(), {Serialized(header), Serialized(SmallChunk(3))});
  EXPECT_EQ(st.error_code(), grpc::StatusCode::DATA_LOSS) << st.error_message();
  EXPECT_THAT(st.error_message(), HasSubstr("12"));
  header = SmallHeader();
  header.mutable_header()->set_expected_sha256(std::string(64, 'a'));
  st = RawUpload(channel.get(), {Serialized(header), Serialized(SmallChunk(3))});
  EXPECT_EQ(st.error_code(), grpc::StatusCode::DATA_LOSS) << st.error_message();
  EXPECT_EQ(NumDatasets(h->store()), 0);
  // The client library announces both, and they match.
  auto a = h->Connect(kTokenA);
  client::UploadOptions verify;
  verify.verify = true;
  auto up = a->UploadFinite(SmallChain(), verify);
  ASSERT_TRUE(up.ok()) << up.status();
  client::UploadOptions plain;
  plain.verify = false;
  auto again = a->UploadFinite(SmallChain(), plain);
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_EQ(again->dataset.dataset_id(), up->dataset.dataset_id())
      << "the integrity fields are not part of the content";
  EXPECT_FALSE(again->created);
}

TEST(SecureServer, UnparseableUnaryRequestsAreInvalidArgument) {
  auto h = ServiceHarness::Start(HarnessOptions{});
  ASSERT_NE(h, nullptr);
  auto channel = h->Channel(false);
  for (const char* method : {"/crirl.v1.CrIrl/GetJob", "/crirl.v1.CrIrl/SubmitJob",
                             "/crirl.v1.CrIrl/WatchJob", "/crirl.v1.CrIrl/EvaluateReward"}) {
    const grpc::Status st = RawUnary(channel.get(), method, "\xff\xff\xff\xff");
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << method;
    EXPECT_THAT(st.error_message(), HasSubstr("cannot parse")) << method;
  }
}

TEST(SecureServer, JobsBeyondTheMemoryLimitAreRefusedAtSubmitNamingTheField) {
  auto h = ServiceHarness::Start(HarnessOptions{});
  ASSERT_NE(h, nullptr);
  auto a = h->Connect(kTokenA);
  // One step on 50000 states: tabular features are 50000 x 50000 doubles.
  FiniteDataset one_step;
  one_step.num_states = 50000;
  one_step.num_actions = 4;
  one_step.episodes.push_back(Episode{{{7, 1}}, false});
  auto up = a->UploadFinite(one_step);
  ASSERT_TRUE(up.ok()) << up.status();
  const absl::Status st = a->Submit(SmallSpec(up->dataset.dataset_id())).status();
  EXPECT_EQ(st.code(), absl::StatusCode::kResourceExhausted) << st;
  EXPECT_THAT(std::string(st.message()), HasSubstr("header.finite.num_states"));
  EXPECT_THAT(std::string(st.message()), HasSubstr("GiB"));
  EXPECT_EQ(a->ListJobs()->jobs_size(), 0);
}

// A WatchJob stream of `token` on `job_id` with a `seconds` deadline, run to
// its end: its status. `opened` (may be null) counts the stream once its
// first event arrived, i.e. once the server holds it open.
grpc::Status WatchRaw(grpc::Channel* channel, const std::string& token, const std::string& job_id,
                      int seconds, std::atomic<int>* opened = nullptr) {
  auto stub = v1::CrIrl::NewStub(channel->shared_from_this());
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(seconds));
  context.AddMetadata("authorization", std::string("Bearer ") + token);
  v1::WatchJobRequest request;
  request.set_job_id(job_id);
  auto reader = stub->WatchJob(&context, request);
  v1::JobEvent event;
  bool first = true;
  while (reader->Read(&event)) {
    if (first && opened != nullptr) ++*opened;
    first = false;
  }
  return reader->Finish();
}

// Tenant a's job held RUNNING at the gate; its id.
std::string HeldJob(ServiceHarness& h, client::Client& a) {
  auto up = a.UploadFinite(SmallChain());
  EXPECT_TRUE(up.ok()) << up.status();
  h.gate().Close();
  auto job = a.Submit(SmallSpec(up.ok() ? up->dataset.dataset_id() : ""));
  EXPECT_TRUE(job.ok()) << job.status();
  EXPECT_TRUE(h.gate().AwaitBlocked(1, absl::Seconds(120)));
  return job.ok() ? job->job_id() : "";
}

TEST(SecureServer, ATokenRemovedByAReloadEndsItsOpenWatchStreamUnauthenticated) {
  auto h = ServiceHarness::Start(HarnessOptions{});
  ASSERT_NE(h, nullptr);
  auto a = h->Connect(kTokenA);
  const std::string job_id = HeldJob(*h, *a);
  auto channel = h->Channel(false);
  grpc::Status watched;
  std::thread watcher([&] { watched = WatchRaw(channel.get(), kTokenA, job_id, 120); });
  // The stream is open (the job cannot finish behind the gate) when the
  // reload drops a's token.
  absl::SleepFor(absl::Milliseconds(300));
  ASSERT_TRUE(h->ReloadTokens(std::string(kTokenB) + " b\n" + kTokenAdmin + " ops admin\n").ok());
  watcher.join();
  EXPECT_EQ(watched.error_code(), grpc::StatusCode::UNAUTHENTICATED) << watched.error_message();
  EXPECT_THAT(watched.error_message(), HasSubstr("the token was revoked"));
  EXPECT_EQ(a->ListJobs().status().code(), absl::StatusCode::kUnauthenticated);
  EXPECT_TRUE(h->Connect(kTokenAdmin)->GetJob(job_id).ok()) << "other tokens keep working";
  h->gate().Open();
}

TEST(SecureServer, ATokenRemovedByAReloadEndsItsUploadUnauthenticatedAndStoresNothing) {
  auto h = ServiceHarness::Start(HarnessOptions{});
  ASSERT_NE(h, nullptr);
  auto channel = h->Channel(false);
  auto stub = v1::CrIrl::NewStub(channel);
  grpc::ClientContext context;
  Authorize(&context, kTokenA);
  v1::UploadDatasetResponse response;
  auto writer = stub->UploadDataset(&context, &response);
  ASSERT_TRUE(writer->Write(SmallHeader()));
  ASSERT_TRUE(writer->Write(SmallChunk(2)));
  // The upload is under way when the reload drops a's token; its next
  // message ends it.
  ASSERT_TRUE(h->ReloadTokens(std::string(kTokenB) + " b\n" + kTokenAdmin + " ops admin\n").ok());
  (void)writer->Write(SmallChunk(2));
  writer->WritesDone();
  const grpc::Status st = writer->Finish();
  EXPECT_EQ(st.error_code(), grpc::StatusCode::UNAUTHENTICATED) << st.error_message();
  // Revoked mid-stream, or (when the handler had not started yet) refused at
  // its first check: either way the stream ends and nothing is stored.
  EXPECT_THAT(st.error_message(), ::testing::AnyOf(HasSubstr("the token was revoked"),
                                                   HasSubstr("unknown token")));
  EXPECT_EQ(NumDatasets(h->store()), 0);
}

TEST(SecureServer, OpenWatchStreamsAreCappedPerTenant) {
  auto h = ServiceHarness::Start(
      [](HarnessOptions& o) { o.service.max_watch_streams_per_tenant = 2; });
  ASSERT_NE(h, nullptr);
  auto a = h->Connect(kTokenA);
  const std::string job_id = HeldJob(*h, *a);
  auto channel = h->Channel(false);
  std::vector<std::thread> open;
  std::vector<grpc::Status> ends(2);
  std::atomic<int> opened{0};
  for (int i = 0; i < 2; ++i) {
    open.emplace_back(
        [&, i] { ends[i] = WatchRaw(channel.get(), kTokenA, job_id, 60, &opened); });
  }
  for (int i = 0; i < 12000 && opened.load() < 2; ++i) absl::SleepFor(absl::Milliseconds(5));
  ASSERT_EQ(opened.load(), 2);
  const grpc::Status third = WatchRaw(channel.get(), kTokenA, job_id, 30);
  EXPECT_EQ(third.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << third.error_message();
  EXPECT_THAT(third.error_message(), HasSubstr("--max-watch-streams-per-tenant = 2"));
  // The cap is per tenant: the admin's stream opens (and times out).
  EXPECT_EQ(WatchRaw(channel.get(), kTokenAdmin, job_id, 1).error_code(),
            grpc::StatusCode::DEADLINE_EXCEEDED);
  h->gate().Open();  // the job finishes; the two streams end OK
  for (std::thread& t : open) t.join();
  for (const grpc::Status& st : ends) EXPECT_TRUE(st.ok()) << st.error_message();
}

TEST(SecureServer, ASecondServerOnTheSameStoreIsRefusedNamingTheHolder) {
  testing_support::TempDir dir("crirl_lock");
  const std::string path = dir.File("crirl.db");
  auto first = jobs::SqliteJobStore::Open(path);
  ASSERT_TRUE(first.ok()) << first.status();
  auto second = jobs::SqliteJobStore::Open(path);
  EXPECT_EQ(second.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(std::string(second.status().message()),
              HasSubstr("pid " + std::to_string(getpid())));
  first->reset();
  auto third = jobs::SqliteJobStore::Open(path);
  EXPECT_TRUE(third.ok()) << "the lock is released with the store: " << third.status();
}

}  // namespace
}  // namespace crirl
