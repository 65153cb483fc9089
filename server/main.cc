// crirl_server: the CR-IRL gRPC service over a job store: an embedded
// SQLite file (one replica) or PostgreSQL (any number of replicas sharing
// one database, `--store postgresql://...`). Flags are read once in main
// into ServerOptions; Run() owns the lifecycle: open store -> start job
// manager -> metrics (--metrics-listen) -> serve (crirl.v1.CrIrl,
// grpc.health.v1, reflection) -> on SIGTERM/SIGINT: report NOT_SERVING,
// stop accepting and finish in-flight calls within the grace period, stop
// the job manager (running jobs are stored back as QUEUED and resume on the
// next start or on another replica), close the store.
//
// One server per port: SO_REUSEPORT is off, so a second server on a taken
// port fails to bind and exits 1 (instead of sharing the port and splitting
// the clients between two stores).
//
// Prints "listening on HOST:PORT" on stdout once serving (with the real port
// when --listen asks for port 0), so scripts can find the server. Logs go to
// stderr. Exit codes: 0 clean shutdown, 1 startup failure, 2 bad flags.
#include <pthread.h>
#include <signal.h>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <algorithm>
#include <cstring>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "absl/flags/commandlineflag.h"
#include "absl/flags/flag.h"
#include "absl/flags/reflection.h"
#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/match.h"
#include "absl/time/time.h"
#include "server/jobs/job_manager.h"
#include "server/jobs/pg_job_store.h"
#include "server/jobs/sqlite_job_store.h"
#include "server/metrics/prometheus_metrics.h"
#include "server/service/crirl_service.h"

ABSL_FLAG(std::string, listen, "0.0.0.0:50051", "address to serve on, HOST:PORT (port 0 = any)");
ABSL_FLAG(std::string, store, "crirl.db",
          "job store: a path or sqlite:PATH (embedded SQLite, one replica), or a PostgreSQL URI "
          "postgresql://USER@HOST[:PORT]/DB (shared by any number of replicas)");
ABSL_FLAG(int32_t, pg_connections, 0,
          "PostgreSQL store: connections in the pool (0 = workers + 6)");
ABSL_FLAG(double, lease_seconds, 10,
          "how long a claimed job stays leased without a heartbeat; a replica that dies "
          "loses its jobs to the others after this long");
ABSL_FLAG(std::string, metrics_listen, "",
          "HOST:PORT serving Prometheus metrics on /metrics (empty = off)");
ABSL_FLAG(int32_t, workers, 2, "worker threads running jobs");
ABSL_FLAG(int32_t, max_queued_jobs, 1000, "queued jobs beyond which SubmitJob is refused");
ABSL_FLAG(int64_t, max_dataset_mb, 256, "largest dataset an upload may store, MiB");
ABSL_FLAG(int64_t, max_message_mb, 16, "largest message the server accepts, MiB");
ABSL_FLAG(int32_t, shutdown_grace_seconds, 5,
          "on SIGTERM/SIGINT, how long in-flight calls may take before they are cancelled");

#ifndef CRIRL_VERSION
#define CRIRL_VERSION "unknown"
#endif

namespace {

// The flags defined in this file (absl also registers its own, e.g.
// --flagfile, which the server does not offer), by their kebab-case name.
std::vector<absl::CommandLineFlag*> ServerFlags() {
  std::vector<absl::CommandLineFlag*> flags;
  for (const auto& [name, flag] : absl::GetAllFlags()) {
    if (flag->Filename().find("server/main.cc") != std::string::npos) flags.push_back(flag);
  }
  std::sort(flags.begin(), flags.end(),
            [](const absl::CommandLineFlag* a, const absl::CommandLineFlag* b) { return a->Name() < b->Name(); });
  return flags;
}

std::string Kebab(absl::string_view name) {
  std::string s(name);
  std::replace(s.begin(), s.end(), '_', '-');
  return s;
}

void PrintHelp() {
  std::printf("crirl_server %s: the CR-IRL gRPC service.\nUsage: crirl_server [flags]\n\nFlags:\n", CRIRL_VERSION);
  for (const absl::CommandLineFlag* f : ServerFlags()) {
    std::printf("  --%-26s %s (default: %s)\n", Kebab(f->Name()).c_str(), f->Help().c_str(),
                f->DefaultValue().c_str());
  }
  std::printf("  --%-26s %s\n  --%-26s %s\n", "help", "print this list and exit", "version",
              "print the version and exit");
  std::printf("\nFlags are --name=value or --name value; the old snake_case spellings "
              "(--max_dataset_mb) are accepted for one release.\nExit codes: 0 clean shutdown, "
              "1 startup failure, 2 bad flags.\n");
}

// Parses argv into the flags: kebab-case names (snake_case accepted as an
// alias), --help, --version. Returns the exit code when main should stop
// (0 after --help / --version, 2 on an unknown flag or a bad value).
std::optional<int> ParseServerFlags(int argc, char** argv) {
  const std::vector<absl::CommandLineFlag*> flags = ServerFlags();
  auto find = [&](std::string name) -> absl::CommandLineFlag* {
    std::replace(name.begin(), name.end(), '-', '_');
    for (absl::CommandLineFlag* f : flags) {
      if (f->Name() == name) return f;
    }
    return nullptr;
  };
  for (int i = 1; i < argc; ++i) {
    std::string arg = argv[i];
    if (arg == "--help" || arg == "-h" || arg == "-help" || arg == "--helpfull") {
      PrintHelp();
      return 0;
    }
    if (arg == "--version") {
      std::printf("crirl_server %s\n", CRIRL_VERSION);
      return 0;
    }
    if (arg.rfind("--", 0) != 0 || arg.size() == 2) {
      std::fprintf(stderr, "crirl_server: unexpected argument \"%s\" (flags are --name=value; see --help)\n",
                   arg.c_str());
      return 2;
    }
    std::string name = arg.substr(2), value;
    bool has_value = false;
    if (const size_t eq = name.find('='); eq != std::string::npos) {
      value = name.substr(eq + 1);
      name = name.substr(0, eq);
      has_value = true;
    }
    absl::CommandLineFlag* flag = find(name);
    if (flag == nullptr && !has_value && name.rfind("no", 0) == 0) {
      // --nofoo for a boolean flag.
      if (absl::CommandLineFlag* f = find(name.substr(2)); f != nullptr && f->IsOfType<bool>()) {
        flag = f;
        value = "false";
        has_value = true;
      }
    }
    if (flag == nullptr) {
      std::fprintf(stderr, "crirl_server: unknown flag --%s (see --help)\n", name.c_str());
      return 2;
    }
    if (!has_value) {
      if (flag->IsOfType<bool>()) {
        value = "true";
      } else if (i + 1 < argc) {
        value = argv[++i];
      } else {
        std::fprintf(stderr, "crirl_server: --%s needs a value\n", Kebab(flag->Name()).c_str());
        return 2;
      }
    }
    std::string error;
    if (!flag->ParseFrom(value, &error)) {
      std::fprintf(stderr, "crirl_server: --%s: \"%s\": %s\n", Kebab(flag->Name()).c_str(), value.c_str(),
                   error.c_str());
      return 2;
    }
  }
  return std::nullopt;
}

bool IsPostgresUri(const std::string& store) {
  return absl::StartsWith(store, "postgresql://") || absl::StartsWith(store, "postgres://");
}

// The store for logs: a PostgreSQL URI without its password.
std::string RedactedStore(const std::string& store) {
  if (!IsPostgresUri(store)) return store;
  const size_t scheme = store.find("://") + 3;
  const size_t at = store.find('@', scheme);
  if (at == std::string::npos) return store;
  const size_t colon = store.find(':', scheme);
  if (colon == std::string::npos || colon > at) return store;
  return store.substr(0, colon + 1) + "***" + store.substr(at);
}

struct ServerOptions {
  std::string listen = "0.0.0.0:50051";
  std::string store_path = "crirl.db";
  int32_t pg_connections = 0;
  std::string metrics_listen;
  crirl::jobs::JobManagerOptions jobs;
  crirl::service::ServiceOptions service;
  std::chrono::seconds shutdown_grace{5};

  absl::Status Validate() const {
    if (listen.empty() || listen.find(':') == std::string::npos) {
      return absl::InvalidArgumentError("--listen: \"" + listen + "\" is not HOST:PORT");
    }
    if (store_path.empty() || store_path == "sqlite:") {
      return absl::InvalidArgumentError("--store: required");
    }
    if (!metrics_listen.empty() && metrics_listen.find(':') == std::string::npos) {
      return absl::InvalidArgumentError("--metrics-listen: \"" + metrics_listen +
                                        "\" is not HOST:PORT");
    }
    if (pg_connections < 0) return absl::InvalidArgumentError("--pg-connections: must be >= 0");
    if (shutdown_grace.count() < 0) {
      return absl::InvalidArgumentError("--shutdown-grace-seconds: must be >= 0");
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

absl::StatusOr<std::unique_ptr<crirl::jobs::JobStore>> OpenStore(const ServerOptions& options) {
  if (IsPostgresUri(options.store_path)) {
    crirl::jobs::PgJobStoreOptions pg;
    pg.dsn = options.store_path;
    pg.max_connections =
        options.pg_connections > 0 ? options.pg_connections : options.jobs.workers + 6;
    auto store = crirl::jobs::PgJobStore::Open(pg);
    if (!store.ok()) return store.status();
    return std::unique_ptr<crirl::jobs::JobStore>(std::move(*store));
  }
  std::string path = options.store_path;
  if (absl::StartsWith(path, "sqlite:")) path = path.substr(7);
  auto store = crirl::jobs::SqliteJobStore::Open(path);
  if (!store.ok()) return store.status();
  return std::unique_ptr<crirl::jobs::JobStore>(std::move(*store));
}

int Run(ServerOptions options) {
  const std::string store_name = RedactedStore(options.store_path);
  auto store = OpenStore(options);
  if (!store.ok()) {
    spdlog::error("cannot open store {}: {}", store_name, store.status().ToString());
    return 1;
  }
  std::unique_ptr<crirl::metrics::PrometheusMetrics> metrics;
  if (!options.metrics_listen.empty()) {
    auto started = crirl::metrics::PrometheusMetrics::Start(options.metrics_listen,
                                                            options.jobs.workers);
    if (!started.ok()) {
      spdlog::error("{}", std::string(started.status().message()));
      return 1;
    }
    metrics = *std::move(started);
    options.jobs.metrics = metrics.get();
    options.service.metrics = metrics.get();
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
  // gRPC enables SO_REUSEPORT by default, which lets a second server bind
  // the same port and take half of the connections.
  builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);
  builder.AddListeningPort(options.listen, grpc::InsecureServerCredentials(), &port);
  crirl::service::ConfigureServerBuilder(options.service, &builder);
  builder.RegisterService(&service);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (server == nullptr || port == 0) {
    spdlog::error("cannot listen on {} (is another server using the port?)", options.listen);
    (*manager)->Shutdown();
    return 1;
  }
  const std::string address = BoundAddress(options.listen, port);
  spdlog::info("serving crirl.v1.CrIrl on {} (store {}, {} workers, max {} queued jobs)", address,
               store_name, options.jobs.workers, options.jobs.max_queued_jobs);
  if (metrics != nullptr) {
    spdlog::info("serving Prometheus metrics on {}/metrics",
                 BoundAddress(options.metrics_listen, metrics->port()));
    std::printf("metrics on %s\n", BoundAddress(options.metrics_listen, metrics->port()).c_str());
  }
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
  metrics.reset();
  spdlog::info("stopped");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  // Before any thread exists, so all of them inherit the mask.
  const sigset_t signals = ShutdownSignals();
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  if (std::optional<int> code = ParseServerFlags(argc, argv)) return *code;
  spdlog::set_default_logger(spdlog::stderr_color_mt("crirl_server"));

  ServerOptions options;
  options.listen = absl::GetFlag(FLAGS_listen);
  options.store_path = absl::GetFlag(FLAGS_store);
  options.pg_connections = absl::GetFlag(FLAGS_pg_connections);
  options.metrics_listen = absl::GetFlag(FLAGS_metrics_listen);
  const double lease_seconds = absl::GetFlag(FLAGS_lease_seconds);
  if (!(lease_seconds >= 0.03 && lease_seconds <= 3600)) {
    std::fprintf(stderr, "crirl_server: --lease-seconds: %g must be in [0.03, 3600]\n",
                 lease_seconds);
    return 2;
  }
  options.jobs.lease_ttl = absl::Seconds(lease_seconds);
  options.jobs.workers = absl::GetFlag(FLAGS_workers);
  options.jobs.max_queued_jobs = absl::GetFlag(FLAGS_max_queued_jobs);
  const int64_t dataset_mb = absl::GetFlag(FLAGS_max_dataset_mb);
  const int64_t message_mb = absl::GetFlag(FLAGS_max_message_mb);
  if (dataset_mb <= 0 || dataset_mb > (int64_t{1} << 30)) {
    std::fprintf(stderr, "crirl_server: --max-dataset-mb: %lld must be in [1, 2^30]\n",
                 static_cast<long long>(dataset_mb));
    return 2;
  }
  if (message_mb <= 0 || message_mb >= 2048) {
    std::fprintf(stderr, "crirl_server: --max-message-mb: %lld must be in [1, 2047]\n",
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
