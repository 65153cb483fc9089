#include "tests/support/test_server.h"

#include <utility>

#include "gtest/gtest.h"

namespace crirl::testutil {

std::unique_ptr<TestServer> TestServer::Start(const std::string& db_path,
                                              const jobs::JobManagerOptions& job_options,
                                              const service::ServiceOptions& service_options) {
  auto server = std::unique_ptr<TestServer>(new TestServer);
  auto store = jobs::SqliteJobStore::Open(db_path);
  EXPECT_TRUE(store.ok()) << store.status();
  if (!store.ok()) return nullptr;
  server->sqlite_ = std::move(*store);
  server->gate_ = std::make_unique<GatedJobStore>(server->sqlite_.get());
  auto manager = jobs::JobManager::Start(server->gate_.get(), job_options);
  EXPECT_TRUE(manager.ok()) << manager.status();
  if (!manager.ok()) return nullptr;
  server->manager_ = std::move(*manager);
  server->service_ = std::make_unique<service::CrIrlServiceImpl>(
      server->gate_.get(), server->manager_.get(), service_options);
  grpc::ServerBuilder builder;
  builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &server->port_);
  service::ConfigureServerBuilder(service_options, &builder);
  builder.RegisterService(server->service_.get());
  server->server_ = builder.BuildAndStart();
  EXPECT_NE(server->server_, nullptr);
  EXPECT_GT(server->port_, 0);
  if (server->server_ == nullptr || server->port_ == 0) return nullptr;
  return server;
}

void TestServer::Stop() {
  if (gate_) gate_->Open();
  if (server_) {
    server_->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(2));
    server_.reset();
  }
  if (manager_) {
    manager_->Shutdown();
    manager_.reset();
  }
  service_.reset();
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
