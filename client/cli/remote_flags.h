// The connection flags of every `crirl` command that talks to a server
// (remote.cc, data.cc, eval.cc, plot.cc), declared once:
//
//   --server HOST:PORT   crirl_server address (localhost:50051)
//   --timeout SECONDS    per call (30; 0 = no deadline)
//   --token T            bearer token for a server with --auth-tokens-file
//                        (default: $CRIRL_TOKEN)
//   --tls                TLS, trusting the system's CAs
//   --tls-ca PEM         TLS, trusting the CAs in this file
//   --tls-cert PEM, --tls-key PEM
//                        a client certificate for mutual TLS
//
// and the one way their errors are reported (FailRemote): the status code
// and message, plus what to do. A TLS handshake that failed (the server's
// certificate is not trusted, or the server wants a client certificate)
// is UNAVAILABLE from gRPC, but no retry helps: it is reported as
// UNAUTHENTICATED (exit 7, docs/file-formats.md) with the flag to pass.
#ifndef CRIRL_CLIENT_CLI_REMOTE_FLAGS_H_
#define CRIRL_CLIENT_CLI_REMOTE_FLAGS_H_

#include <memory>
#include <string>

#include <CLI/CLI.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "client/lib/client.h"

namespace crirl::cli {

struct RemoteFlags {
  std::string server = "localhost:50051";
  double timeout = 30.0;  // seconds per call, 0 = none
  std::string token;      // "" = CRIRL_TOKEN, else none
  std::string tls_ca, tls_cert, tls_key;
  bool tls = false;
  // watch / run: seconds to wait for a job (0 = until it ends); the command
  // that watches declares its own --wait.
  double wait = 0.0;
};

// Declares the flags above on `app`; `server_help` describes --server
// (e.g. "crirl_server address for --job").
void AddRemoteFlags(CLI::App* app, RemoteFlags* flags,
                    const std::string& server_help = "crirl_server address HOST:PORT");

// The client options of the flags (token from CRIRL_TOKEN when none given).
client::ClientOptions ToClientOptions(const RemoteFlags& flags);

absl::StatusOr<std::unique_ptr<client::Client>> Connect(const RemoteFlags& flags);

// A failed TLS handshake as UNAUTHENTICATED, with the flag that fixes it;
// any other status unchanged.
absl::Status ExplainTls(const absl::Status& status, const RemoteFlags& flags);

// An error answered by (or on the way to) the server: ExplainTls, then
// exit_codes.h's FailRemote.
int FailRemote(const absl::Status& status, const RemoteFlags& flags,
               const std::string& program = "crirl");

}  // namespace crirl::cli

#endif  // CRIRL_CLIENT_CLI_REMOTE_FLAGS_H_
