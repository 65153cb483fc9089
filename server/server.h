// The one assembly of a crirl server (TF Serving's model_servers/server.h
// shape: Options -> BuildAndStart -> Wait / Shutdown), used by
// server/main.cc and by every test harness (tests/support/test_server.h,
// tests/integration/service_harness.h), so tests run the production wiring:
//
//   job store (borrowed) -> JobManager -> CrIrlServiceImpl -> grpc::Server
//   with the grpc.health.v1 service, reflection, SO_REUSEPORT off (one
//   server per port), the parse-failure interceptor and the service's
//   builder options (message limits).
//
// With options.http.listen, the web view's HTTP listener starts after gRPC
// (http/http_server.h) and stops first.
//
// Shutdown runs the production order within one deadline: the HTTP
// listener stops, health reports NOT_SERVING, the manager stops claiming jobs and asks running ones to
// stop, the service refuses new work, gRPC stops accepting and finishes
// in-flight calls, then the manager stops (running jobs are stored back as
// QUEUED). No flags, signals or logging here: server/main.cc owns those.
#ifndef CRIRL_SERVER_SERVER_H_
#define CRIRL_SERVER_SERVER_H_

#include <chrono>
#include <memory>
#include <string>

#include <grpcpp/grpcpp.h>
#include <grpcpp/security/server_credentials.h>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "server/jobs/job_manager.h"
#include "server/http/http_server.h"
#include "server/jobs/job_store.h"
#include "server/service/crirl_service.h"

namespace crirl::server {

struct ServerOptions {
  // HOST:PORT; port 0 picks a free port (port() says which).
  std::string listen = "127.0.0.1:50051";
  // Null = plaintext (TlsCredentials makes TLS ones).
  std::shared_ptr<grpc::ServerCredentials> credentials;
  jobs::JobManagerOptions jobs;
  service::ServiceOptions service;  // .auth borrowed, may be null
  // The web view (--http-listen): off when http.listen is empty. Its API
  // calls go through the gRPC server's in-process channel.
  http::HttpOptions http;
};

// TLS credentials from PEM files: the server's certificate chain and key,
// and with `client_ca_file` mutual TLS (client certificates required and
// verified against it). NotFound naming the flag (--tls-cert, --tls-key,
// --tls-client-ca) for a file that cannot be read.
absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> TlsCredentials(
    const std::string& cert_file, const std::string& key_file, const std::string& client_ca_file);

// "HOST:PORT" of `listen` with the port actually bound.
std::string BoundAddress(const std::string& listen, int port);

class Server {
 public:
  // Starts the job manager on `store` (borrowed; must outlive the server),
  // the service and the gRPC server. The error says which layer failed
  // ("cannot start the job manager: ...", "cannot listen on ...").
  static absl::StatusOr<std::unique_ptr<Server>> BuildAndStart(jobs::JobStore* store,
                                                               ServerOptions options);
  // Unless Shutdown already ran: calls end within 2 s, then waits for the
  // running jobs to stop (the tests' teardown).
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  int port() const { return port_; }
  // The HTTP listener's port; 0 without one.
  int http_port() const { return http_ ? http_->port() : 0; }
  // BoundAddress(options.listen, port()).
  std::string address() const;
  jobs::JobManager& manager() { return *manager_; }

  // The order of the file comment: calls end by `deadline`, running jobs by
  // `jobs_deadline` (default: the same). False when a running job did not
  // stop in time: it was re-queued, and the caller must end the process
  // without destroying this server or the store (JobManager::Shutdown).
  // Idempotent.
  bool Shutdown(std::chrono::system_clock::time_point deadline);
  bool Shutdown(std::chrono::system_clock::time_point deadline, absl::Time jobs_deadline);

 private:
  Server() = default;

  ServerOptions options_;
  std::unique_ptr<jobs::JobManager> manager_;
  std::unique_ptr<service::CrIrlServiceImpl> service_;
  std::unique_ptr<grpc::Server> grpc_;
  std::unique_ptr<http::HttpServer> http_;
  int port_ = 0;
  bool shut_down_ = false;
  bool jobs_stopped_ = true;
};

}  // namespace crirl::server

#endif  // CRIRL_SERVER_SERVER_H_
