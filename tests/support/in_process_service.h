// The service class on its own, for the unit tests of server/service:
// SqliteJobStore (in a temp dir) -> GatedJobStore -> JobManager ->
// CrIrlServiceImpl in a grpc::Server with no port, reached over its
// in-process channel; the parse-failure interceptor only when asked. (The
// production assembly, with health, ports and the interceptor, is
// tests/support/test_server.h over server/server.h.)
#ifndef CRIRL_TESTS_SUPPORT_IN_PROCESS_SERVICE_H_
#define CRIRL_TESTS_SUPPORT_IN_PROCESS_SERVICE_H_

#include <chrono>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include "crirl/v1/crirl.grpc.pb.h"
#include "proto/convert/dataset.h"
#include "server/jobs/job_manager.h"
#include "server/jobs/sqlite_job_store.h"
#include "server/service/crirl_service.h"
#include "server/service/rpc_interceptor.h"
#include "tests/support/gated_job_store.h"
#include "tests/support/small_chain.h"
#include "tests/support/taxi_fixture.h"
#include "tests/support/temp_dir.h"

namespace crirl::testutil {

struct InProcessServiceOptions {
  jobs::JobManagerOptions jobs;
  service::ServiceOptions service;
  bool parse_failure_interceptor = false;
};

class InProcessService {
 public:
  // Null (and a test failure) if a layer fails to start.
  static std::unique_ptr<InProcessService> Start(const InProcessServiceOptions& options = {}) {
    std::unique_ptr<InProcessService> s(new InProcessService);
    auto store = jobs::SqliteJobStore::Open(s->dir_.File("crirl.db"));
    EXPECT_TRUE(store.ok()) << store.status();
    if (!store.ok()) return nullptr;
    s->sqlite_ = *std::move(store);
    s->gate_ = std::make_unique<GatedJobStore>(s->sqlite_.get());
    auto manager = jobs::JobManager::Start(s->gate_.get(), options.jobs);
    EXPECT_TRUE(manager.ok()) << manager.status();
    if (!manager.ok()) return nullptr;
    s->manager_ = *std::move(manager);
    s->service_ = std::make_unique<service::CrIrlServiceImpl>(s->gate_.get(), s->manager_.get(),
                                                              options.service);
    grpc::ServerBuilder builder;
    service::ConfigureServerBuilder(options.service, &builder);
    if (options.parse_failure_interceptor) {
      std::vector<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>> i;
      i.push_back(service::MakeParseFailureInterceptorFactory());
      builder.experimental().SetInterceptorCreators(std::move(i));
    }
    builder.RegisterService(s->service_.get());
    s->grpc_ = builder.BuildAndStart();
    EXPECT_NE(s->grpc_, nullptr);
    if (s->grpc_ == nullptr) return nullptr;
    return s;
  }

  // The production shutdown order (server/server.h), calls ending within 2 s.
  ~InProcessService() {
    if (gate_) gate_->Open();
    if (grpc_) {
      manager_->BeginShutdown();
      service_->BeginShutdown();
      grpc_->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(2));
      grpc_->Wait();
    }
    if (manager_) manager_->Shutdown();
  }

  // Uploads the small chain (small_chain.h) through the generated stub: the
  // header, then its 96 steps in one chunk. The call's status.
  grpc::Status UploadSmallChain(v1::UploadDatasetResponse* response) {
    grpc::ClientContext context;
    context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
    auto stub = Stub();
    auto writer = stub->UploadDataset(&context, response);
    v1::UploadDatasetRequest message;
    *message.mutable_header() = convert::ToFiniteHeader(SmallChain(), {});
    writer->Write(message);
    for (const v1::StepChunk& chunk : ToChunks(SmallChain(), false, Chunking::kOneChunk)) {
      *message.mutable_chunk() = chunk;
      if (!writer->Write(message)) break;
    }
    writer->WritesDone();
    return writer->Finish();
  }

  std::shared_ptr<grpc::Channel> Channel() {
    return grpc_->InProcessChannel(grpc::ChannelArguments());
  }
  std::unique_ptr<v1::CrIrl::Stub> Stub() { return v1::CrIrl::NewStub(Channel()); }
  service::CrIrlServiceImpl& service() { return *service_; }
  // In front of the store: while closed, a job a worker starts stays RUNNING.
  GatedJobStore& gate() { return *gate_; }
  jobs::SqliteJobStore& store() { return *sqlite_; }

 private:
  InProcessService() = default;

  TempDir dir_{"crirl_service"};
  std::unique_ptr<jobs::SqliteJobStore> sqlite_;
  std::unique_ptr<GatedJobStore> gate_;
  std::unique_ptr<jobs::JobManager> manager_;
  std::unique_ptr<service::CrIrlServiceImpl> service_;
  std::unique_ptr<grpc::Server> grpc_;
};

}  // namespace crirl::testutil

#endif  // CRIRL_TESTS_SUPPORT_IN_PROCESS_SERVICE_H_
