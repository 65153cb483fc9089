// Malformed and random payloads on every RPC of crirl.v1.CrIrl against a
// real server (service_harness.h), with a fixed seed: no crash, no hang
// (every call answers before its deadline), no server-fault code (INTERNAL,
// UNKNOWN, UNAVAILABLE, DEADLINE_EXCEEDED), and no silent change (the
// seeded dataset and job are intact; every stored dataset or job was
// answered OK). CRIRL_FUZZ_PAYLOADS (default 1200) and CRIRL_FUZZ_SEED
// (default 14) make longer runs (deploy/fuzz.sh).
#include <chrono>
#include <cstdlib>
#include <initializer_list>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <google/protobuf/descriptor.h>
#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include "crirl/v1/crirl.pb.h"
#include "tests/integration/raw_call.h"
#include "tests/integration/service_harness.h"
#include "tests/support/dataset_headers.h"

namespace crirl {
namespace {

using testing_support::HarnessOptions;
using testing_support::kTokenA;
using testing_support::RawStreamCall;
using testing_support::RawUnaryCall;
using testing_support::ServiceHarness;

enum class Kind { kUnary, kServerStream, kClientStream };

struct Method {
  std::string name;  // "/crirl.v1.CrIrl/<rpc>"
  Kind kind;
  // A valid request of this method (mutated by the fuzzer); ids in it name
  // nothing that exists, so even an intact copy changes nothing.
  std::string valid;
};

// The valid request of each request type, by its full name.
std::map<std::string, std::string> ValidRequests() {
  v1::JobSpec spec;
  spec.set_dataset_id("sha256:" + std::string(64, '0'));
  spec.mutable_boltzmann()->set_eps(0.1);
  spec.set_criterion(v1::CRITERION_TR_OPT);
  v1::SubmitJobRequest submit;
  *submit.mutable_spec() = spec;
  submit.set_request_id("fuzz");
  const std::string job_id = "job-0000000000000000";
  v1::GetJobRequest get_job;
  get_job.set_job_id(job_id);
  v1::CancelJobRequest cancel_job;
  cancel_job.set_job_id(job_id);
  v1::DeleteJobRequest delete_job;
  delete_job.set_job_id(job_id);
  v1::ListJobsRequest list_jobs;
  list_jobs.set_page_size(3);
  list_jobs.set_state(v1::JOB_STATE_QUEUED);
  v1::WatchJobRequest watch;
  watch.set_job_id(job_id);
  v1::GetResultRequest result;
  result.set_job_id(job_id);
  result.set_rows_per_chunk(2);
  v1::EvaluateRewardRequest evaluate;
  evaluate.set_job_id(job_id);
  evaluate.add_states(1);
  evaluate.add_actions(0);
  v1::GetDatasetRequest get_dataset;
  get_dataset.set_dataset_id("sha256:00");
  v1::DeleteDatasetRequest delete_dataset;
  delete_dataset.set_dataset_id("sha256:00");
  v1::ListDatasetsRequest list_datasets;
  list_datasets.set_page_size(2);
  v1::UploadDatasetRequest header;
  *header.mutable_header() = testutil::FiniteHeader(4, 2);
  std::map<std::string, std::string> valid;
  for (const google::protobuf::Message* m : std::initializer_list<const google::protobuf::Message*>{
           &header, &get_dataset, &list_datasets, &delete_dataset, &submit, &get_job, &list_jobs,
           &cancel_job, &delete_job, &watch, &result, &evaluate}) {
    valid[m->GetDescriptor()->full_name()] = m->SerializeAsString();
  }
  return valid;
}

// Every method of crirl.v1.CrIrl, in the order of the proto, read from the
// service descriptor (a new RPC without a valid request fails the test).
std::vector<Method> Methods() {
  const std::map<std::string, std::string> valid = ValidRequests();
  const google::protobuf::ServiceDescriptor* service =
      v1::JobSpec::descriptor()->file()->FindServiceByName("CrIrl");
  EXPECT_NE(service, nullptr);
  std::vector<Method> methods;
  for (int i = 0; service != nullptr && i < service->method_count(); ++i) {
    const google::protobuf::MethodDescriptor* m = service->method(i);
    const auto request = valid.find(m->input_type()->full_name());
    EXPECT_NE(request, valid.end()) << "no valid request for " << m->full_name();
    const Kind kind = m->client_streaming()   ? Kind::kClientStream
                      : m->server_streaming() ? Kind::kServerStream
                                              : Kind::kUnary;
    methods.push_back({"/" + service->full_name() + "/" + m->name(), kind,
                       request == valid.end() ? "" : request->second});
  }
  return methods;
}

// Random bytes, a valid message with bytes flipped, truncated or extended,
// or a valid message with a huge/odd length prefix spliced in.
std::string Payload(std::mt19937_64& rng, const std::string& valid) {
  std::uniform_int_distribution<int> pick(0, 4);
  std::string out;
  switch (pick(rng)) {
    case 0: {  // random bytes
      const size_t n = rng() % 64;
      for (size_t i = 0; i < n; ++i) out.push_back(static_cast<char>(rng() & 0xff));
      break;
    }
    case 1: {  // flipped bytes
      out = valid;
      const int flips = 1 + static_cast<int>(rng() % 4);
      for (int i = 0; i < flips && !out.empty(); ++i) out[rng() % out.size()] ^= 1 << (rng() % 8);
      break;
    }
    case 2:  // truncated
      out = valid.substr(0, valid.empty() ? 0 : rng() % valid.size());
      break;
    case 3: {  // a field with a 2^31-ish length or a bad wire type
      out = valid;
      const char tails[][6] = {"\x12\xff\xff\xff\x7f", "\x0f\x01\x02\x03\x04",
                               "\x1a\x80\x80\x80\x80", "\x62\x05\x0a\x03\x41"};
      out += std::string(tails[rng() % 4], 5);
      break;
    }
    default:  // the valid message (exercises the happy path among the noise)
      out = valid;
  }
  return out;
}

// Runs one call; its status. The deadline turns a hang into
// DEADLINE_EXCEEDED, which the test rejects.
grpc::Status Call(grpc::GenericStub& stub, const Method& m, const std::vector<std::string>& in) {
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(20));
  context.AddMetadata("authorization", std::string("Bearer ") + kTokenA);
  if (m.kind == Kind::kUnary) return RawUnaryCall(stub, &context, m.name, in[0]);
  return RawStreamCall(stub, &context, m.name, in);
}

int EnvInt(const char* name, int fallback) {
  const char* v = std::getenv(name);
  return v == nullptr ? fallback : std::atoi(v);
}

TEST(Fuzz, MalformedAndRandomPayloadsOnEveryRpcChangeNothingSilently) {
  auto h = ServiceHarness::Start([](HarnessOptions& o) { o.jobs.workers = 1; });
  ASSERT_NE(h, nullptr);
  auto a = h->Connect(kTokenA);
  // The seeded state that must survive: a dataset and a finished job.
  auto up = a->UploadFinite(testing_support::SmallChain());
  ASSERT_TRUE(up.ok()) << up.status();
  auto job = a->Submit(testing_support::SmallSpec(up->dataset.dataset_id()));
  ASSERT_TRUE(job.ok()) << job.status();
  ASSERT_TRUE(a->Watch(job->job_id(), [](const v1::JobEvent&) { return true; }).ok());
  auto before = a->GetResult(job->job_id());
  ASSERT_TRUE(before.ok()) << before.status();

  const int payloads = EnvInt("CRIRL_FUZZ_PAYLOADS", 1200);
  std::mt19937_64 rng(static_cast<uint64_t>(EnvInt("CRIRL_FUZZ_SEED", 14)));
  const std::vector<Method> methods = Methods();
  grpc::GenericStub stub(h->Channel(false));
  std::map<grpc::StatusCode, int> codes;
  int created_datasets = 0, created_jobs = 0;
  for (int i = 0; i < payloads; ++i) {
    const Method& m = methods[static_cast<size_t>(i) % methods.size()];
    std::vector<std::string> in{Payload(rng, m.valid)};
    if (m.kind == Kind::kClientStream) {
      const int extra = static_cast<int>(rng() % 4);
      v1::UploadDatasetRequest chunk;
      for (int t = 0; t < 3; ++t) {
        v1::FiniteStep* s = chunk.mutable_chunk()->add_finite_steps();
        s->set_episode(i);
        s->set_t(t);
        s->set_state(t);
        s->set_action(t % 2);
      }
      for (int k = 0; k < extra; ++k) in.push_back(Payload(rng, chunk.SerializeAsString()));
    }
    const grpc::Status st = Call(stub, m, in);
    ++codes[st.error_code()];
    const grpc::StatusCode c = st.error_code();
    ASSERT_TRUE(c != grpc::StatusCode::INTERNAL && c != grpc::StatusCode::UNKNOWN &&
                c != grpc::StatusCode::UNAVAILABLE && c != grpc::StatusCode::DEADLINE_EXCEEDED &&
                c != grpc::StatusCode::UNAUTHENTICATED)
        << "payload " << i << " on " << m.name << ": code " << c << " " << st.error_message();
    if (st.ok() && m.kind == Kind::kClientStream) ++created_datasets;
    if (st.ok() && m.name == "/crirl.v1.CrIrl/SubmitJob") ++created_jobs;
  }
  for (const auto& [code, n] : codes) std::printf("code %d: %d calls\n", int(code), n);

  // Nothing changed that was not answered OK.
  auto info = a->GetDataset(up->dataset.dataset_id());
  ASSERT_TRUE(info.ok()) << info.status();
  EXPECT_EQ(info->num_steps(), up->dataset.num_steps());
  auto after = a->GetResult(job->job_id());
  ASSERT_TRUE(after.ok()) << after.status();
  EXPECT_EQ(after->table, before->table);
  EXPECT_EQ(a->GetJob(job->job_id())->state(), v1::JOB_STATE_SUCCEEDED);
  auto datasets = h->store().ListDatasets(jobs::Scope::All(), "", "", 0);
  ASSERT_TRUE(datasets.ok());
  EXPECT_LE(static_cast<int>(datasets->size()), 1 + created_datasets);
  auto jobs = h->store().ListJobs(jobs::Scope::All(), v1::JOB_STATE_UNSPECIFIED, "", "", 0);
  ASSERT_TRUE(jobs.ok());
  EXPECT_EQ(static_cast<int>(jobs->size()), 1 + created_jobs);
  EXPECT_GT(codes[grpc::StatusCode::INVALID_ARGUMENT], payloads / 10)
      << "most malformed payloads must be refused as such";
}

}  // namespace
}  // namespace crirl
