// client/cli/remote_flags: the connection flags of every remote command.
#include "client/cli/remote_flags.h"

#include <cstdlib>
#include <string>

#include <CLI/CLI.hpp>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace crirl::cli {
namespace {

using ::testing::HasSubstr;

TEST(RemoteFlags, ParseIntoClientOptions) {
  unsetenv("CRIRL_TOKEN");
  CLI::App app;
  RemoteFlags f;
  AddRemoteFlags(&app, &f);
  app.parse("--server h:1 --timeout 2.5 --token t --tls-ca ca.pem --tls-cert c.pem --tls-key k.pem",
            false);
  f.wait = 4;
  const client::ClientOptions o = ToClientOptions(f);
  EXPECT_EQ(f.server, "h:1");
  EXPECT_EQ(o.timeout.count(), 2500);
  EXPECT_EQ(o.watch_timeout.count(), 4000);
  EXPECT_EQ(o.token, "t");
  EXPECT_EQ(o.tls_ca_file, "ca.pem");
  EXPECT_EQ(o.tls_cert_file, "c.pem");
  EXPECT_EQ(o.tls_key_file, "k.pem");
  EXPECT_FALSE(o.tls);
}

TEST(RemoteFlags, TokenFromTheEnvironmentWhenNoneGiven) {
  setenv("CRIRL_TOKEN", "from-env", 1);
  RemoteFlags f;
  EXPECT_EQ(ToClientOptions(f).token, "from-env");
  f.token = "flag";
  EXPECT_EQ(ToClientOptions(f).token, "flag");
  unsetenv("CRIRL_TOKEN");
}

TEST(RemoteFlags, DefaultsAndKebabCaseHelp) {
  CLI::App app;
  RemoteFlags f;
  AddRemoteFlags(&app, &f);
  EXPECT_EQ(f.server, "localhost:50051");
  EXPECT_EQ(f.timeout, 30.0);
  const std::string help = app.help();
  EXPECT_THAT(help, HasSubstr("--auth-tokens-file"));
  EXPECT_THAT(help, ::testing::Not(::testing::ContainsRegex("--[a-z0-9]+_")));
}

// gRPC's UNAVAILABLE texts of failed TLS handshakes (the last one is what
// gRPC 1.51 reports when a mutual-TLS server gets no client certificate,
// tests/integration/tls_cli_test.sh) and the fix each names.
TEST(ExplainTls, AFailedHandshakeIsUnauthenticatedWithTheFlagThatFixesIt) {
  struct Case {
    const char* grpc_message;
    const char* fix;
  };
  const Case cases[] = {
      {"failed to connect to all addresses; last error: UNKNOWN: ipv4:127.0.0.1:1: Ssl "
       "handshake failed: SSL_ERROR_SSL: error:1000007d:SSL routines:OPENSSL_internal:"
       "CERTIFICATE_VERIFY_FAILED",
       "pass --tls-ca with the PEM of the CA that signed it"},
      {"Ssl handshake failed: SSL_ERROR_SSL: tlsv13 alert certificate required",
       "pass --tls-cert and --tls-key"},
      {"failed to connect to all addresses; last error: UNAVAILABLE: ipv4:127.0.0.1:37069: "
       "Socket closed",
       "pass --tls-cert and --tls-key"},
  };
  RemoteFlags f;
  f.tls_ca = "wrong.pem";
  for (const Case& c : cases) {
    const absl::Status st = ExplainTls(absl::UnavailableError(c.grpc_message), f);
    EXPECT_EQ(st.code(), absl::StatusCode::kUnauthenticated) << c.grpc_message;
    EXPECT_THAT(std::string(st.message()), HasSubstr(c.fix));
    EXPECT_THAT(std::string(st.message()), HasSubstr(c.grpc_message));
  }
  EXPECT_THAT(std::string(ExplainTls(absl::UnavailableError(cases[0].grpc_message), f).message()),
              HasSubstr("--tls-ca wrong.pem"));
  // Without TLS the same words are the server being away.
  const absl::Status plain = absl::UnavailableError(cases[2].grpc_message);
  EXPECT_EQ(ExplainTls(plain, RemoteFlags{}), plain);
}

TEST(ExplainTls, OtherStatusesAndPlainConnectionsUnchanged) {
  RemoteFlags plain;
  const absl::Status down = absl::UnavailableError("failed to connect to all addresses");
  EXPECT_EQ(ExplainTls(down, plain), down);
  RemoteFlags tls;
  tls.tls = true;
  EXPECT_EQ(ExplainTls(down, tls), down);
  const absl::Status invalid = absl::InvalidArgumentError("ssl in a message");
  EXPECT_EQ(ExplainTls(invalid, tls), invalid);
}

}  // namespace
}  // namespace crirl::cli
