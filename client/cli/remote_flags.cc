#include "client/cli/remote_flags.h"

#include <chrono>
#include <cmath>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "client/cli/exit_codes.h"

namespace crirl::cli {

void AddRemoteFlags(CLI::App* app, RemoteFlags* f, const std::string& server_help) {
  app->add_option("--server", f->server, server_help)->capture_default_str();
  app->add_option("--timeout", f->timeout, "seconds per call (0 = no deadline)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app->add_option("--token", f->token,
                  "bearer token for a server with --auth-tokens-file (default: $CRIRL_TOKEN)");
  app->add_flag("--tls", f->tls, "connect with TLS, trusting the system's CAs");
  app->add_option("--tls-ca", f->tls_ca, "connect with TLS, trusting the CAs in this PEM file");
  app->add_option("--tls-cert", f->tls_cert, "client certificate (PEM) for mutual TLS");
  app->add_option("--tls-key", f->tls_key, "client private key (PEM) for mutual TLS");
}

client::ClientOptions ToClientOptions(const RemoteFlags& f) {
  client::ClientOptions o;
  o.timeout = std::chrono::milliseconds(std::llround(f.timeout * 1000));
  o.watch_timeout = std::chrono::milliseconds(std::llround(f.wait * 1000));
  o.token = f.token;
  o.FromEnvironment();
  o.tls = f.tls;
  o.tls_ca_file = f.tls_ca;
  o.tls_cert_file = f.tls_cert;
  o.tls_key_file = f.tls_key;
  return o;
}

absl::StatusOr<std::unique_ptr<client::Client>> Connect(const RemoteFlags& f) {
  return client::Client::Connect(f.server, ToClientOptions(f));
}

absl::Status ExplainTls(const absl::Status& st, const RemoteFlags& f) {
  if (st.code() != absl::StatusCode::kUnavailable) return st;
  const std::string text = absl::AsciiStrToLower(st.message());
  const bool tls = f.tls || !f.tls_ca.empty() || !f.tls_cert.empty();
  // A server that requires a client certificate closes the connection
  // during the handshake when none comes: the client only sees the
  // connection attempt fail with "Socket closed".
  const bool closed_at_connect = absl::StrContains(text, "failed to connect to all addresses") &&
                                 absl::StrContains(text, "socket closed");
  if (!tls || !(absl::StrContains(text, "ssl") || absl::StrContains(text, "handshake") ||
                absl::StrContains(text, "certificate") || closed_at_connect)) {
    return st;
  }
  const bool untrusted = absl::StrContains(text, "certificate_verify_failed") ||
                         absl::StrContains(text, "verify failed") ||
                         absl::StrContains(text, "unknown ca");
  std::string fix;
  if (untrusted) {
    fix = f.tls_ca.empty()
              ? "the server's certificate is not signed by a CA this system trusts: pass "
                "--tls-ca with the PEM of the CA that signed it"
              : absl::StrCat("the server's certificate is not signed by a CA in --tls-ca ",
                             f.tls_ca, ": pass --tls-ca with the PEM of the CA that signed it");
  } else if (f.tls_cert.empty()) {
    fix = "the TLS handshake failed; if the server asks for a client certificate "
          "(--tls-client-ca), pass --tls-cert and --tls-key";
  } else {
    fix = "the TLS handshake failed: check that --tls-cert / --tls-key are signed by the "
          "server's --tls-client-ca and that --tls-ca trusts the server";
  }
  return absl::UnauthenticatedError(absl::StrCat(fix, " (", st.message(), ")"));
}

int FailRemote(const absl::Status& st, const RemoteFlags& f, const std::string& program) {
  return cli::FailRemote(ExplainTls(st, f), f.server, program);
}

}  // namespace crirl::cli
