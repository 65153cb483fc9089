// A real crirl service on 127.0.0.1:0 for integration tests: SqliteJobStore
// (in a file the test names) -> GatedJobStore -> the production assembly of
// server/server.h (JobManager -> CrIrlServiceImpl -> grpc::Server with the
// health service, SO_REUSEPORT off and the parse-failure interceptor, as
// server/main.cc runs it), with a client library connection factory.
#ifndef CRIRL_TESTS_SUPPORT_TEST_SERVER_H_
#define CRIRL_TESTS_SUPPORT_TEST_SERVER_H_

#include <chrono>
#include <memory>
#include <string>

#include <grpcpp/grpcpp.h>

#include "client/lib/client.h"
#include "server/jobs/job_manager.h"
#include "server/jobs/sqlite_job_store.h"
#include "server/server.h"
#include "server/service/crirl_service.h"
#include "tests/support/gated_job_store.h"

namespace crirl::testutil {

class TestServer {
 public:
  // Null (and a test failure) if any layer fails to start.
  static std::unique_ptr<TestServer> Start(const std::string& db_path,
                                           const jobs::JobManagerOptions& job_options = {},
                                           const service::ServiceOptions& service_options = {});
  // The same with every option of the assembly (TLS credentials, tokens
  // through service.auth, ...); it listens on 127.0.0.1:0 whatever
  // options.listen says.
  static std::unique_ptr<TestServer> Start(const std::string& db_path,
                                           crirl::server::ServerOptions options);
  ~TestServer() { Stop(); }

  // Idempotent; opens the gate first so no worker stays blocked.
  void Stop();

  // A client of this server (null and a test failure on error).
  std::unique_ptr<client::Client> Connect(
      std::chrono::milliseconds timeout = std::chrono::seconds(60));

  int port() const { return port_; }
  std::string target() const { return "127.0.0.1:" + std::to_string(port_); }
  GatedJobStore& gate() { return *gate_; }
  jobs::SqliteJobStore& store() { return *sqlite_; }

 private:
  TestServer() = default;
  std::unique_ptr<jobs::SqliteJobStore> sqlite_;
  std::unique_ptr<GatedJobStore> gate_;
  std::unique_ptr<server::Server> server_;
  int port_ = 0;
};

}  // namespace crirl::testutil

#endif  // CRIRL_TESTS_SUPPORT_TEST_SERVER_H_
