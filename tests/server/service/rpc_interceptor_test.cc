// server/service/rpc_interceptor: an unparseable request of a unary or
// server-streaming method is INVALID_ARGUMENT naming the method, with one
// log line, where gRPC alone answers INTERNAL; parseable requests and
// client-streaming uploads pass through untouched.
#include "server/service/rpc_interceptor.h"

#include <chrono>
#include <string>
#include <vector>

#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/integration/raw_call.h"
#include "tests/support/captured_log.h"
#include "tests/support/in_process_service.h"

namespace crirl::service {
namespace {

using ::crirl::testutil::CapturedLog;
using ::crirl::testutil::InProcessService;
using ::crirl::testutil::InProcessServiceOptions;
using ::testing::HasSubstr;
using ::testing::Not;
using ::testing::SizeIs;
using ::testing::StartsWith;

// Field 1 (job_id) announced as 50 bytes long, cut short after 3.
const std::string kCutShort("\x0a\x32" "abc", 5);

std::unique_ptr<InProcessService> Start(bool interceptor) {
  InProcessServiceOptions options;
  options.parse_failure_interceptor = interceptor;
  return InProcessService::Start(options);
}

grpc::Status Unary(InProcessService& s, const std::string& method, const std::string& bytes) {
  grpc::GenericStub stub(s.Channel());
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
  return testing_support::RawUnaryCall(stub, &context, "/crirl.v1.CrIrl/" + method, bytes);
}

grpc::Status Stream(InProcessService& s, const std::string& method,
                    const std::vector<std::string>& messages) {
  grpc::GenericStub stub(s.Channel());
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
  return testing_support::RawStreamCall(stub, &context, "/crirl.v1.CrIrl/" + method, messages);
}

TEST(ParseFailureInterceptor, WithoutItGrpcAnswersAnUnparseableRequestInternal) {
  auto s = Start(/*interceptor=*/false);
  ASSERT_NE(s, nullptr);
  const grpc::Status st = Unary(*s, "GetJob", kCutShort);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INTERNAL) << st.error_message();
  EXPECT_THAT(st.error_message(), Not(HasSubstr("GetJob")));
}

TEST(ParseFailureInterceptor, AnUnparseableUnaryRequestIsInvalidArgumentLoggedOnce) {
  auto s = Start(/*interceptor=*/true);
  ASSERT_NE(s, nullptr);
  CapturedLog log;
  const grpc::Status st = Unary(*s, "GetJob", kCutShort);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(st.error_message(),
            "request: not a valid GetJob request message (cannot parse the payload); "
            "nothing was done");
  const std::vector<std::string> lines = log.Lines("rpc=GetJob");
  ASSERT_THAT(lines, SizeIs(1));
  EXPECT_THAT(lines[0], HasSubstr("code=INVALID_ARGUMENT"));
  EXPECT_THAT(lines[0], HasSubstr("error=\"request: not a valid GetJob request message"));
}

TEST(ParseFailureInterceptor, AnUnparseableServerStreamingRequestIsInvalidArgument) {
  auto s = Start(/*interceptor=*/true);
  ASSERT_NE(s, nullptr);
  const grpc::Status st = Stream(*s, "WatchJob", {kCutShort});
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(st.error_message(), StartsWith("request: not a valid WatchJob request message"));
}

TEST(ParseFailureInterceptor, ParseableRequestsReachTheHandlerUnchanged) {
  auto s = Start(/*interceptor=*/true);
  ASSERT_NE(s, nullptr);
  CapturedLog log;
  // The empty message is a valid GetJobRequest: the handler names the field.
  grpc::Status st = Unary(*s, "GetJob", "");
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(st.error_message(), "job_id: required");
  // job_id "job-1": not found, in the handler's words.
  st = Unary(*s, "GetJob", std::string("\x0a\x05job-1", 7));
  EXPECT_EQ(st.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(st.error_message(), "job 'job-1' not found");
  EXPECT_TRUE(Unary(*s, "ListJobs", "").ok());
  // One line per call, written by the handler (none added by the interceptor).
  EXPECT_THAT(log.Lines("rpc=GetJob"), SizeIs(2));
  EXPECT_THAT(log.Lines("rpc=ListJobs"), SizeIs(1));
}

TEST(ParseFailureInterceptor, AnUploadParsesItsOwnMessages) {
  auto s = Start(/*interceptor=*/true);
  ASSERT_NE(s, nullptr);
  // Client streaming: the upload handler reads raw messages and explains
  // the broken one itself; the interceptor leaves its status alone.
  const grpc::Status st = Stream(*s, "UploadDataset", {kCutShort});
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << st.error_message();
  EXPECT_THAT(st.error_message(), Not(StartsWith("request: not a valid")));
}

}  // namespace
}  // namespace crirl::service
