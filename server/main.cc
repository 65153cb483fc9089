// crirl_server: the CR-IRL gRPC service over a job store: an embedded
// SQLite file (one replica) or PostgreSQL (any number of replicas sharing
// one database, `--store postgresql://...`). Flags are read once in main
// into ServerOptions; Run() owns the lifecycle: open store -> start job
// manager -> metrics (--metrics-listen) -> serve (crirl.v1.CrIrl,
// grpc.health.v1, reflection; TLS and bearer tokens when configured) -> on
// SIGHUP: reload the tokens file -> on SIGTERM/SIGINT: report NOT_SERVING,
// ask running jobs to stop (they poll within their loops), stop accepting
// and finish in-flight calls, and wait for the jobs, all within the grace
// period (running jobs are stored back as QUEUED without using an attempt
// and resume on the next start or on another replica), close the store.
// The embedded SQLite store is held under an exclusive lock
// (<store>.lock): a second server on the same file exits 1.
//
// One server per port: SO_REUSEPORT is off, so a second server on a taken
// port fails to bind and exits 1 (instead of sharing the port and splitting
// the clients between two stores).
//
// Prints "listening on HOST:PORT" on stdout once serving (with the real port
// when --listen asks for port 0), so scripts can find the server. Logs go to
// stderr. Exit codes: 0 clean shutdown, 1 startup failure, 2 bad flags.
//
// Just over 500 lines: the flag table and the lifecycle above read top to
// bottom in one file, so that every flag's use is next to its definition.
#include <pthread.h>
#include <signal.h>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <grpcpp/security/server_credentials.h>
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
#include "server/service/auth.h"
#include "server/service/crirl_service.h"
#include "server/service/log_format.h"
#include "server/service/rpc_interceptor.h"

ABSL_FLAG(std::string, listen, "127.0.0.1:50051",
          "address to serve on, HOST:PORT (port 0 = any); 0.0.0.0:PORT to accept other hosts");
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
          "on SIGTERM/SIGINT, how long in-flight calls and running jobs may take to stop");
ABSL_FLAG(std::string, auth_tokens_file, "",
          "bearer tokens, one \"TOKEN TENANT [user|admin]\" a line (reloaded on SIGHUP); "
          "empty = no authentication, one tenant");
ABSL_FLAG(std::string, tls_cert, "", "PEM certificate chain of the server (with --tls_key)");
ABSL_FLAG(std::string, tls_key, "", "PEM private key of the server");
ABSL_FLAG(std::string, tls_client_ca, "",
          "PEM CA bundle: require and verify client certificates (mutual TLS)");
ABSL_FLAG(int32_t, max_attempts, 3,
          "starts of a job in all; a job the process dies under this often ends FAILED");
ABSL_FLAG(int64_t, max_job_memory_mb, 4096,
          "SubmitJob refuses jobs whose estimated memory exceeds this, MiB");
ABSL_FLAG(std::string, log_format, "text", "log lines on stderr: text or json");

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
  std::string listen = "127.0.0.1:50051";
  std::string store_path = "crirl.db";
  int32_t pg_connections = 0;
  std::string metrics_listen;
  std::string auth_tokens_file;
  std::string tls_cert, tls_key, tls_client_ca;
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
    if (tls_cert.empty() != tls_key.empty()) {
      return absl::InvalidArgumentError("--tls-cert and --tls-key: give both or neither");
    }
    if (!tls_client_ca.empty() && tls_cert.empty()) {
      return absl::InvalidArgumentError("--tls-client-ca: needs --tls-cert and --tls-key");
    }
    if (absl::Status st = jobs.Validate(); !st.ok()) return st;
    return service.Validate();
  }
};

// "0.0.0.0:0" with port 43123 -> "0.0.0.0:43123" (also "[::]:0").
std::string BoundAddress(const std::string& listen, int port) {
  return absl::StrCat(listen.substr(0, listen.rfind(':')), ":", port);
}

// SIGTERM / SIGINT / SIGHUP are blocked in every thread (the mask is
// inherited by the threads gRPC and the job manager start later) and taken
// by sigwait in Run.
sigset_t HandledSignals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGHUP);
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

absl::StatusOr<std::string> ReadFile(const std::string& flag, const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat(flag, ": cannot read '", path, "'"));
  std::ostringstream out;
  out << in.rdbuf();
  return out.str();
}

absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> Credentials(
    const ServerOptions& options) {
  if (options.tls_cert.empty()) return grpc::InsecureServerCredentials();
  grpc::SslServerCredentialsOptions ssl(
      options.tls_client_ca.empty() ? GRPC_SSL_DONT_REQUEST_CLIENT_CERTIFICATE
                                    : GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY);
  grpc::SslServerCredentialsOptions::PemKeyCertPair pair;
  auto cert = ReadFile("--tls-cert", options.tls_cert);
  if (!cert.ok()) return cert.status();
  auto key = ReadFile("--tls-key", options.tls_key);
  if (!key.ok()) return key.status();
  pair.cert_chain = *std::move(cert);
  pair.private_key = *std::move(key);
  ssl.pem_key_cert_pairs.push_back(std::move(pair));
  if (!options.tls_client_ca.empty()) {
    auto ca = ReadFile("--tls-client-ca", options.tls_client_ca);
    if (!ca.ok()) return ca.status();
    ssl.pem_root_certs = *std::move(ca);
  }
  return grpc::SslServerCredentials(ssl);
}

bool IsLoopback(const std::string& listen) {
  const std::string host = listen.substr(0, listen.rfind(':'));
  return host == "127.0.0.1" || host == "localhost" || host == "[::1]" ||
         host.rfind("127.", 0) == 0 || host.rfind("unix:", 0) == 0;
}

int Run(ServerOptions options) {
  std::unique_ptr<crirl::service::TokenAuthenticator> auth;
  if (!options.auth_tokens_file.empty()) {
    auto loaded = crirl::service::TokenAuthenticator::FromFile(options.auth_tokens_file);
    if (!loaded.ok()) {
      spdlog::error("cannot load tokens: {}", std::string(loaded.status().message()));
      return 1;
    }
    auth = *std::move(loaded);
  }
  auto credentials = Credentials(options);
  if (!credentials.ok()) {
    spdlog::error("cannot set up TLS: {}", std::string(credentials.status().message()));
    return 1;
  }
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
  options.service.auth = auth.get();
  crirl::service::CrIrlServiceImpl service(store->get(), manager->get(), options.service);

  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  int port = 0;
  // gRPC enables SO_REUSEPORT by default, which lets a second server bind
  // the same port and take half of the connections.
  builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);
  builder.AddListeningPort(options.listen, *credentials, &port);
  crirl::service::ConfigureServerBuilder(options.service, &builder);
  std::vector<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>> interceptors;
  interceptors.push_back(crirl::service::MakeParseFailureInterceptorFactory());
  builder.experimental().SetInterceptorCreators(std::move(interceptors));
  builder.RegisterService(&service);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (server == nullptr || port == 0) {
    spdlog::error("cannot listen on {} (is another server using the port?)", options.listen);
    (*manager)->Shutdown();
    return 1;
  }
  const std::string address = BoundAddress(options.listen, port);
  spdlog::info(
      "serving crirl.v1.CrIrl on {} ({}, {}; store {}, {} workers, max {} queued jobs, max {} "
      "attempts, max {} MiB per job)",
      address,
      options.tls_cert.empty() ? "plaintext"
                               : (options.tls_client_ca.empty() ? "TLS" : "mutual TLS"),
      auth ? absl::StrCat(auth->size(), " tokens") : std::string("no authentication"),
      store_name, options.jobs.workers, options.jobs.max_queued_jobs, options.jobs.max_attempts,
      options.jobs.max_job_memory_bytes >> 20);
  if (!IsLoopback(options.listen) && (options.tls_cert.empty() || !auth)) {
    spdlog::warn("listening on {} beyond loopback {}{}; anyone who reaches the port can use it",
                 options.listen, options.tls_cert.empty() ? "without TLS" : "",
                 auth ? "" : (options.tls_cert.empty() ? " and without tokens" : "without tokens"));
  }
  if (metrics != nullptr) {
    spdlog::info("serving Prometheus metrics on {}/metrics",
                 BoundAddress(options.metrics_listen, metrics->port()));
    std::printf("metrics on %s\n", BoundAddress(options.metrics_listen, metrics->port()).c_str());
  }
  std::printf("listening on %s\n", address.c_str());
  std::fflush(stdout);

  const sigset_t signals = HandledSignals();
  int signal_number = 0;
  while (true) {
    sigwait(&signals, &signal_number);
    if (signal_number != SIGHUP) break;
    if (!auth) {
      spdlog::info("received SIGHUP; no --auth-tokens-file to reload");
      continue;
    }
    const absl::Status reloaded = auth->Reload();
    if (reloaded.ok()) {
      spdlog::info("received SIGHUP; reloaded {} tokens from {}", auth->size(),
                   options.auth_tokens_file);
    } else {
      spdlog::error("received SIGHUP; kept the previous tokens: {}",
                    std::string(reloaded.message()));
    }
  }
  spdlog::info("received {}, shutting down (grace {} s)",
               signal_number == SIGTERM ? "SIGTERM" : "SIGINT", options.shutdown_grace.count());
  const auto deadline = std::chrono::system_clock::now() + options.shutdown_grace;

  if (grpc::HealthCheckServiceInterface* health = server->GetHealthCheckService()) {
    health->Shutdown();
  }
  // Jobs start stopping now, in parallel with the calls: open WatchJob
  // streams end (UNAVAILABLE: watch again after the restart); the server
  // stops accepting calls at once and cancels those still running at the
  // deadline.
  (*manager)->BeginShutdown();
  service.BeginShutdown();
  server->Shutdown(deadline);
  server->Wait();
  if (!(*manager)->Shutdown(absl::FromChrono(deadline))) {
    // A job did not reach a cancellation point in time (a single long
    // library call): the manager stored it back as QUEUED; end the process
    // without waiting for its worker.
    spdlog::warn("a running job did not stop within the grace period; it was re-queued and "
                 "the process exits without waiting for it");
    spdlog::shutdown();
    std::fflush(nullptr);
    std::_Exit(0);
  }
  manager->reset();
  store->reset();
  metrics.reset();
  spdlog::info("stopped");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  // Before any thread exists, so all of them inherit the mask.
  const sigset_t signals = HandledSignals();
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  if (std::optional<int> code = ParseServerFlags(argc, argv)) return *code;
  if (absl::Status st =
          crirl::service::ConfigureLogging("crirl_server", absl::GetFlag(FLAGS_log_format));
      !st.ok()) {
    std::fprintf(stderr, "crirl_server: --log-format: %s\n", std::string(st.message()).c_str());
    return 2;
  }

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
  options.jobs.max_attempts = absl::GetFlag(FLAGS_max_attempts);
  const int64_t job_mb = absl::GetFlag(FLAGS_max_job_memory_mb);
  if (job_mb <= 0 || job_mb > (int64_t{1} << 30)) {
    std::fprintf(stderr, "crirl_server: --max-job-memory-mb: %lld must be in [1, 2^30]\n",
                 static_cast<long long>(job_mb));
    return 2;
  }
  options.jobs.max_job_memory_bytes = job_mb << 20;
  options.auth_tokens_file = absl::GetFlag(FLAGS_auth_tokens_file);
  options.tls_cert = absl::GetFlag(FLAGS_tls_cert);
  options.tls_key = absl::GetFlag(FLAGS_tls_key);
  options.tls_client_ca = absl::GetFlag(FLAGS_tls_client_ca);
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
