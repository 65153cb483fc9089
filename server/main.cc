// crirl_server: the CR-IRL gRPC service over an embedded SQLite job store.
// Flags are read once in main into ServerOptions; Run() owns the lifecycle:
// open store -> start job manager -> serve (crirl.v1.CrIrl, grpc.health.v1,
// reflection) -> on SIGTERM/SIGINT: report NOT_SERVING, stop accepting and
// finish in-flight calls within the grace period, stop the job manager
// (running jobs are stored back as QUEUED and resume on the next start),
// close the store.
//
// Prints "listening on HOST:PORT" on stdout once serving (with the real port
// when --listen asks for port 0), so scripts can find the server. Logs go to
// stderr. Exit codes: 0 clean shutdown, 1 startup failure, 2 bad flags.
#include <pthread.h>
#include <signal.h>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "absl/flags/usage.h"
#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "server/jobs/job_manager.h"
#include "server/jobs/sqlite_job_store.h"
#include "server/service/crirl_service.h"

ABSL_FLAG(std::string, listen, "0.0.0.0:50051", "address to serve on, HOST:PORT (port 0 = any)");
ABSL_FLAG(std::string, store, "crirl.db", "path of the embedded SQLite job store");
ABSL_FLAG(int32_t, workers, 2, "worker threads running jobs");
ABSL_FLAG(int32_t, max_queued_jobs, 1000, "queued jobs beyond which SubmitJob is refused");
ABSL_FLAG(int64_t, max_dataset_mb, 256, "largest dataset an upload may store, MiB");
ABSL_FLAG(int64_t, max_message_mb, 16, "largest message the server accepts, MiB");
ABSL_FLAG(int32_t, shutdown_grace_seconds, 5,
          "on SIGTERM/SIGINT, how long in-flight calls may take before they are cancelled");

namespace {

struct ServerOptions {
  std::string listen = "0.0.0.0:50051";
  std::string store_path = "crirl.db";
  crirl::jobs::JobManagerOptions jobs;
  crirl::service::ServiceOptions service;
  std::chrono::seconds shutdown_grace{5};

  absl::Status Validate() const {
    if (listen.empty() || listen.find(':') == std::string::npos) {
      return absl::InvalidArgumentError("--listen: \"" + listen + "\" is not HOST:PORT");
    }
    if (store_path.empty()) return absl::InvalidArgumentError("--store: required");
    if (shutdown_grace.count() < 0) {
      return absl::InvalidArgumentError("--shutdown_grace_seconds: must be >= 0");
    }
    if (absl::Status st = jobs.Validate(); !st.ok()) return st;
    return service.Validate();
  }
};

// "0.0.0.0:0" with port 43123 -> "0.0.0.0:43123" (also "[::]:0").
std::string BoundAddress(const std::string& listen, int port) {
  return absl::StrCat(listen.substr(0, listen.rfind(':')), ":", port);
}

// SIGTERM / SIGINT are blocked in every thread (the mask is inherited by the
// threads gRPC and the job manager start later) and taken by sigwait in main.
sigset_t ShutdownSignals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGINT);
  return set;
}

int Run(const ServerOptions& options) {
  auto store = crirl::jobs::SqliteJobStore::Open(options.store_path);
  if (!store.ok()) {
    spdlog::error("cannot open store {}: {}", options.store_path, store.status().ToString());
    return 1;
  }
  auto manager = crirl::jobs::JobManager::Start(store->get(), options.jobs);
  if (!manager.ok()) {
    spdlog::error("cannot start the job manager: {}", manager.status().ToString());
    return 1;
  }
  crirl::service::CrIrlServiceImpl service(store->get(), manager->get(), options.service);

  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort(options.listen, grpc::InsecureServerCredentials(), &port);
  crirl::service::ConfigureServerBuilder(options.service, &builder);
  builder.RegisterService(&service);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (server == nullptr || port == 0) {
    spdlog::error("cannot listen on {}", options.listen);
    (*manager)->Shutdown();
    return 1;
  }
  const std::string address = BoundAddress(options.listen, port);
  spdlog::info("serving crirl.v1.CrIrl on {} (store {}, {} workers, max {} queued jobs)", address,
               options.store_path, options.jobs.workers, options.jobs.max_queued_jobs);
  std::printf("listening on %s\n", address.c_str());
  std::fflush(stdout);

  const sigset_t signals = ShutdownSignals();
  int signal_number = 0;
  sigwait(&signals, &signal_number);
  spdlog::info("received {}, shutting down (grace {} s)",
               signal_number == SIGTERM ? "SIGTERM" : "SIGINT", options.shutdown_grace.count());

  if (grpc::HealthCheckServiceInterface* health = server->GetHealthCheckService()) {
    health->Shutdown();
  }
  // Open WatchJob streams end now (UNAVAILABLE: watch again after the
  // restart); the server stops accepting calls at once and cancels those
  // still running at the deadline.
  service.BeginShutdown();
  server->Shutdown(std::chrono::system_clock::now() + options.shutdown_grace);
  server->Wait();
  (*manager)->Shutdown();
  manager->reset();
  store->reset();
  spdlog::info("stopped");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  // Before any thread exists, so all of them inherit the mask.
  const sigset_t signals = ShutdownSignals();
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  absl::SetProgramUsageMessage("crirl_server: CR-IRL gRPC service. Usage: crirl_server [flags]");
  absl::ParseCommandLine(argc, argv);
  spdlog::set_default_logger(spdlog::stderr_color_mt("crirl_server"));

  ServerOptions options;
  options.listen = absl::GetFlag(FLAGS_listen);
  options.store_path = absl::GetFlag(FLAGS_store);
  options.jobs.workers = absl::GetFlag(FLAGS_workers);
  options.jobs.max_queued_jobs = absl::GetFlag(FLAGS_max_queued_jobs);
  const int64_t dataset_mb = absl::GetFlag(FLAGS_max_dataset_mb);
  const int64_t message_mb = absl::GetFlag(FLAGS_max_message_mb);
  if (dataset_mb <= 0 || dataset_mb > (int64_t{1} << 30)) {
    std::fprintf(stderr, "crirl_server: --max_dataset_mb: %lld must be in [1, 2^30]\n",
                 static_cast<long long>(dataset_mb));
    return 2;
  }
  if (message_mb <= 0 || message_mb >= 2048) {
    std::fprintf(stderr, "crirl_server: --max_message_mb: %lld must be in [1, 2047]\n",
                 static_cast<long long>(message_mb));
    return 2;
  }
  options.service.max_dataset_bytes = dataset_mb << 20;
  options.service.max_message_bytes = message_mb << 20;
  options.shutdown_grace = std::chrono::seconds(absl::GetFlag(FLAGS_shutdown_grace_seconds));
  if (absl::Status st = options.Validate(); !st.ok()) {
    std::fprintf(stderr, "crirl_server: %s\n", std::string(st.message()).c_str());
    return 2;
  }
  return Run(options);
}
