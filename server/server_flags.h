// crirl_server's flags: their one table (kebab-case names; the snake_case
// spellings of earlier releases accepted as aliases), the parser with
// --help / --version, and the flags -> ServerConfig step that main() runs
// once. The help text is `crirl_server --help`
// (tests/integration/server_flags_test.sh).
#ifndef CRIRL_SERVER_SERVER_FLAGS_H_
#define CRIRL_SERVER_SERVER_FLAGS_H_

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "server/jobs/job_manager.h"
#include "server/service/crirl_service.h"

namespace crirl::server {

// Everything the flags configure: the store, the listeners, TLS and tokens,
// and the job manager's and the service's options.
struct ServerConfig {
  std::string listen = "127.0.0.1:50051";
  std::string store_path = "crirl.db";
  int32_t pg_connections = 0;
  std::string metrics_listen;
  std::string metrics_token_file;
  std::string http_listen;  // "" = no web view
  std::string auth_tokens_file;
  std::string tls_cert, tls_key, tls_client_ca;
  jobs::JobManagerOptions jobs;
  service::ServiceOptions service;
  std::chrono::seconds shutdown_grace{5};

  std::string log_format = "text";

  // InvalidArgument naming the flag ("--listen: ...").
  absl::Status Validate() const;
};

// Parses argv into the flags: kebab-case names (snake_case accepted as an
// alias), --name=value or --name value, --noBOOL, --help, --version
// (printing `version`). Returns the exit code when main should stop (0
// after --help / --version, 2 on an unknown flag or a bad value, with the
// message on stderr); nullopt to go on.
std::optional<int> ParseServerFlags(int argc, char** argv, const char* version);

// The parsed flags as a ServerConfig, checked (InvalidArgument naming the
// flag: "--lease-seconds: 0.01 must be in [0.03, 3600]").
absl::StatusOr<ServerConfig> ServerConfigFromFlags();

}  // namespace crirl::server

#endif  // CRIRL_SERVER_SERVER_FLAGS_H_
