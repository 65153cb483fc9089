// server/server: the one assembly of main.cc and the test harnesses.
#include "server/server.h"

#include <chrono>
#include <string>

#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/jobs/sqlite_job_store.h"
#include "tests/integration/raw_call.h"
#include "tests/support/temp_dir.h"

namespace crirl::server {
namespace {

using ::testing::HasSubstr;

struct Store {
  testutil::TempDir dir{"crirl_server_test"};
  std::unique_ptr<jobs::SqliteJobStore> sqlite;
  Store() {
    auto s = jobs::SqliteJobStore::Open(dir.File("crirl.db"));
    EXPECT_TRUE(s.ok()) << s.status();
    if (s.ok()) sqlite = *std::move(s);
  }
};

ServerOptions Loopback() {
  ServerOptions o;
  o.listen = "127.0.0.1:0";
  o.jobs.workers = 1;
  return o;
}

grpc::Status Call(int port, const std::string& method) {
  auto channel = grpc::CreateChannel("127.0.0.1:" + std::to_string(port),
                                     grpc::InsecureChannelCredentials());
  grpc::GenericStub stub(channel);
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(20));
  return testing_support::RawUnaryCall(stub, &context, method, "");
}

TEST(Server, ServesTheServiceAndTheHealthService) {
  Store store;
  auto server = Server::BuildAndStart(store.sqlite.get(), Loopback());
  ASSERT_TRUE(server.ok()) << server.status();
  EXPECT_GT((*server)->port(), 0);
  EXPECT_EQ((*server)->address(), "127.0.0.1:" + std::to_string((*server)->port()));
  EXPECT_TRUE(Call((*server)->port(), "/grpc.health.v1.Health/Check").ok());
  EXPECT_TRUE(Call((*server)->port(), "/crirl.v1.CrIrl/ListJobs").ok());
  EXPECT_TRUE((*server)->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(5)));
  // Idempotent.
  EXPECT_TRUE((*server)->Shutdown(std::chrono::system_clock::now()));
}

TEST(Server, ABrokenRequestIsInvalidArgumentFromTheInterceptor) {
  Store store;
  auto server = Server::BuildAndStart(store.sqlite.get(), Loopback());
  ASSERT_TRUE(server.ok()) << server.status();
  auto channel = grpc::CreateChannel("127.0.0.1:" + std::to_string((*server)->port()),
                                     grpc::InsecureChannelCredentials());
  grpc::GenericStub stub(channel);
  grpc::ClientContext context;
  // Field 1 (job_id) as a length-delimited string of 50 bytes, cut short.
  const grpc::Status st = testing_support::RawUnaryCall(stub, &context, "/crirl.v1.CrIrl/GetJob",
                                                        std::string("\x0a\x32" "abc", 5));
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << st.error_message();
}

TEST(Server, OneServerPerPort) {
  Store a, b;
  auto first = Server::BuildAndStart(a.sqlite.get(), Loopback());
  ASSERT_TRUE(first.ok()) << first.status();
  ServerOptions same = Loopback();
  same.listen = (*first)->address();
  auto second = Server::BuildAndStart(b.sqlite.get(), same);
  EXPECT_EQ(second.status().code(), absl::StatusCode::kUnavailable);
  EXPECT_THAT(std::string(second.status().message()),
              HasSubstr("cannot listen on " + same.listen + " (is another server using the port?)"));
}

TEST(TlsCredentials, AnUnreadableFileNamesItsFlag) {
  auto c = TlsCredentials("/nonexistent/cert.pem", "/nonexistent/key.pem", "");
  EXPECT_EQ(c.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(std::string(c.status().message()), HasSubstr("--tls-cert: cannot read"));
}

TEST(BoundAddress, ReplacesThePort) {
  EXPECT_EQ(BoundAddress("0.0.0.0:0", 43123), "0.0.0.0:43123");
  EXPECT_EQ(BoundAddress("[::]:0", 7), "[::]:7");
}

}  // namespace
}  // namespace crirl::server
