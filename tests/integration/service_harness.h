// A real crirl service on 127.0.0.1:0 with bearer tokens and optional TLS,
// assembled by server/server.h exactly as server/main.cc runs it (SQLite
// store -> job manager -> service -> gRPC server with the parse-failure
// interceptor, health service and SO_REUSEPORT off), for the security and
// fuzz tests: tests/support/test_server.h's TestServer with a tokens file
// and certificates. Temp files live in a per-test directory.
#ifndef CRIRL_TESTS_INTEGRATION_SERVICE_HARNESS_H_
#define CRIRL_TESTS_INTEGRATION_SERVICE_HARNESS_H_

#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <utility>
#include <sstream>
#include <string>
#include <vector>

#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <gtest/gtest.h>

#include "client/lib/client.h"
#include "core/finite/trajectory.h"
#include "server/jobs/sqlite_job_store.h"
#include "server/server.h"
#include "server/service/auth.h"
#include "tests/support/gated_job_store.h"
#include "tests/support/small_chain.h"
#include "tests/support/temp_dir.h"
#include "tests/support/test_server.h"

namespace crirl::testing_support {

inline std::string ReadAll(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream out;
  out << in.rdbuf();
  return out.str();
}

using testutil::TempDir;

// Tokens of the tests' tenants.
inline constexpr char kTokenA[] = "token-of-tenant-a-0123456789";
inline constexpr char kTokenB[] = "token-of-tenant-b-0123456789";
inline constexpr char kTokenAdmin[] = "token-of-the-operator-0123456789";

struct HarnessOptions {
  bool auth = true;   // tokens file with tenants a, b and an admin
  bool tls = false;   // self-signed certificate made with the openssl CLI
  jobs::JobManagerOptions jobs;
  service::ServiceOptions service;
};

class ServiceHarness {
 public:
  static std::unique_ptr<ServiceHarness> Start(const HarnessOptions& options) {
    std::unique_ptr<ServiceHarness> h(new ServiceHarness(options));
    if (!h->Init()) return nullptr;
    return h;
  }
  // The default options with `change` applied, e.g.
  // Start([](HarnessOptions& o) { o.tls = true; }).
  static std::unique_ptr<ServiceHarness> Start(
      const std::function<void(HarnessOptions&)>& change) {
    HarnessOptions options;
    change(options);
    return Start(options);
  }
  std::string target() const { return server_->target(); }
  std::string ca_file() const { return dir_.File("cert.pem"); }
  jobs::SqliteJobStore& store() { return server_->store(); }
  // In front of the store: while closed, a job a worker starts stays RUNNING.
  testutil::GatedJobStore& gate() { return server_->gate(); }
  // Rewrites the tokens file with `text` and reloads it, as SIGHUP does.
  absl::Status ReloadTokens(const std::string& text) {
    std::ofstream(dir_.File("tokens")) << text;
    return auth_->Reload();
  }
  std::shared_ptr<grpc::Channel> Channel(bool tls) const {
    std::shared_ptr<grpc::ChannelCredentials> creds = grpc::InsecureChannelCredentials();
    if (tls) {
      grpc::SslCredentialsOptions ssl;
      ssl.pem_root_certs = ReadAll(ca_file());
      creds = grpc::SslCredentials(ssl);
    }
    return grpc::CreateChannel(target(), creds);
  }

  std::unique_ptr<client::Client> Connect(const std::string& token, bool tls) const {
    client::ClientOptions o;
    o.timeout = std::chrono::seconds(60);
    o.watch_timeout = std::chrono::seconds(120);
    o.token = token;
    if (tls) o.tls_ca_file = ca_file();
    auto c = client::Client::Connect(target(), o);
    EXPECT_TRUE(c.ok()) << c.status();
    return c.ok() ? std::move(*c) : nullptr;
  }
  std::unique_ptr<client::Client> Connect(const std::string& token) const {
    return Connect(token, options_.tls);
  }

 private:
  explicit ServiceHarness(const HarnessOptions& options) : options_(options), dir_("crirl_harness") {}

  bool Init() {
    if (options_.auth) {
      std::ofstream tokens(dir_.File("tokens"));
      tokens << "# test tenants\n"
             << kTokenA << " a\n"
             << kTokenB << " b user\n"
             << kTokenAdmin << " ops admin\n";
      tokens.close();
      auto auth = service::TokenAuthenticator::FromFile(dir_.File("tokens"));
      EXPECT_TRUE(auth.ok()) << auth.status();
      if (!auth.ok()) return false;
      auth_ = std::move(*auth);
    }
    std::shared_ptr<grpc::ServerCredentials> creds = grpc::InsecureServerCredentials();
    if (options_.tls) {
      const std::string cmd =
          "openssl req -x509 -newkey rsa:2048 -nodes -days 1 -subj /CN=localhost "
          "-addext subjectAltName=IP:127.0.0.1,DNS:localhost -keyout '" +
          dir_.File("key.pem") + "' -out '" + dir_.File("cert.pem") +
          "' >/dev/null 2>&1";
      EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
      grpc::SslServerCredentialsOptions ssl;
      ssl.pem_key_cert_pairs.push_back(
          {ReadAll(dir_.File("key.pem")), ReadAll(dir_.File("cert.pem"))});
      creds = grpc::SslServerCredentials(ssl);
    }
    // The production assembly (server/server.h), as server/main.cc runs it.
    server::ServerOptions so;
    so.credentials = creds;
    so.jobs = options_.jobs;
    so.service = options_.service;
    so.service.auth = auth_.get();
    server_ = testutil::TestServer::Start(dir_.File("crirl.db"), std::move(so));
    return server_ != nullptr;
  }

  const HarnessOptions options_;
  TempDir dir_;
  std::unique_ptr<service::TokenAuthenticator> auth_;
  std::unique_ptr<testutil::TestServer> server_;  // stops before the authenticator goes
};

// The small chain data set and its job (tests/support/small_chain.h).
using testutil::SmallChain;
using testutil::SmallSpec;

}  // namespace crirl::testing_support

#endif  // CRIRL_TESTS_INTEGRATION_SERVICE_HARNESS_H_
