#include "tests/support/test_server.h"

#include <utility>

#include "gtest/gtest.h"

namespace crirl::testutil {

std::unique_ptr<TestServer> TestServer::Start(const std::string& db_path,
                                              const jobs::JobManagerOptions& job_options,
                                              const service::ServiceOptions& service_options) {
  crirl::server::ServerOptions options;
  options.jobs = job_options;
  options.service = service_options;
  return Start(db_path, std::move(options));
}

std::unique_ptr<TestServer> TestServer::Start(const std::string& db_path,
                                              crirl::server::ServerOptions options) {
  auto server = std::unique_ptr<TestServer>(new TestServer);
  auto store = jobs::SqliteJobStore::Open(db_path);
  EXPECT_TRUE(store.ok()) << store.status();
  if (!store.ok()) return nullptr;
  server->sqlite_ = std::move(*store);
  server->gate_ = std::make_unique<GatedJobStore>(server->sqlite_.get());
  options.listen = "127.0.0.1:0";
  auto started = crirl::server::Server::BuildAndStart(server->gate_.get(), std::move(options));
  EXPECT_TRUE(started.ok()) << started.status();
  if (!started.ok()) return nullptr;
  server->server_ = *std::move(started);
  server->port_ = server->server_->port();
  return server;
}

void TestServer::Stop() {
  if (gate_) gate_->Open();
  // Calls end within 2 s, then the running jobs are waited for.
  server_.reset();
  gate_.reset();
  sqlite_.reset();
}

std::unique_ptr<client::Client> TestServer::Connect(std::chrono::milliseconds timeout) {
  client::ClientOptions options;
  options.timeout = timeout;
  options.watch_timeout = std::chrono::seconds(120);
  auto c = client::Client::Connect(target(), options);
  EXPECT_TRUE(c.ok()) << c.status();
  return c.ok() ? std::move(*c) : nullptr;
}

}  // namespace crirl::testutil
