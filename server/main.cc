// crirl_server: the CR-IRL gRPC service over a job store: an embedded
// SQLite file (one replica) or PostgreSQL (any number of replicas sharing
// one database, `--store postgresql://...`). Flags are read once in main
// into a ServerConfig (server/server_flags.h); Run() owns the lifecycle:
// open store -> metrics (--metrics-listen) -> the one server assembly
// (server/server.h: job manager, service, gRPC) -> serve (crirl.v1.CrIrl,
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
// With --http-listen, also serves the web view and its JSON API
// (server/http/) and prints "http listening on HOST:PORT" before the gRPC
// line.
//
// Prints "listening on HOST:PORT" on stdout once serving (with the real port
// when --listen asks for port 0), so scripts can find the server. Logs go to
// stderr. Exit codes: 0 clean shutdown, 1 startup failure, 2 bad flags.
#include <pthread.h>
#include <signal.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <optional>
#include <string>
#include <utility>

#include <grpcpp/security/server_credentials.h>
#include <spdlog/spdlog.h>

#include "absl/status/status.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "server/jobs/job_store.h"
#include "server/jobs/pg_job_store.h"
#include "server/jobs/sqlite_job_store.h"
#include "server/metrics/prometheus_metrics.h"
#include "server/server.h"
#include "server/server_flags.h"
#include "server/service/auth.h"
#include "server/service/log_format.h"

#ifndef CRIRL_VERSION
#define CRIRL_VERSION "unknown"
#endif

namespace {

using crirl::server::ServerConfig;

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

sigset_t HandledSignals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGHUP);
  return set;
}

absl::StatusOr<std::unique_ptr<crirl::jobs::JobStore>> OpenStore(const ServerConfig& options) {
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

bool IsLoopback(const std::string& listen) {
  const std::string host = listen.substr(0, listen.rfind(':'));
  return host == "127.0.0.1" || host == "localhost" || host == "[::1]" ||
         host.rfind("127.", 0) == 0 || host.rfind("unix:", 0) == 0;
}

int Run(ServerConfig options) {
  std::unique_ptr<crirl::service::TokenAuthenticator> auth;
  if (!options.auth_tokens_file.empty()) {
    auto loaded = crirl::service::TokenAuthenticator::FromFile(options.auth_tokens_file);
    if (!loaded.ok()) {
      spdlog::error("cannot load tokens: {}", std::string(loaded.status().message()));
      return 1;
    }
    auth = *std::move(loaded);
  }
  std::shared_ptr<grpc::ServerCredentials> credentials;
  if (!options.tls_cert.empty()) {
    auto tls = crirl::server::TlsCredentials(options.tls_cert, options.tls_key,
                                             options.tls_client_ca);
    if (!tls.ok()) {
      spdlog::error("cannot set up TLS: {}", std::string(tls.status().message()));
      return 1;
    }
    credentials = *std::move(tls);
  }
  const std::string store_name = RedactedStore(options.store_path);
  auto store = OpenStore(options);
  if (!store.ok()) {
    spdlog::error("cannot open store {}: {}", store_name, store.status().ToString());
    return 1;
  }
  std::unique_ptr<crirl::metrics::PrometheusMetrics> metrics;
  if (!options.metrics_listen.empty()) {
    crirl::metrics::MetricsHttpOptions http;
    if (!options.metrics_token_file.empty()) {
      auto token = crirl::service::ReadTokenFile(options.metrics_token_file,
                                                 "--metrics-token-file");
      if (!token.ok()) {
        spdlog::error("{}", std::string(token.status().message()));
        return 1;
      }
      http.bearer_token = *std::move(token);
    }
    const std::string host = options.metrics_listen.substr(0, options.metrics_listen.rfind(':'));
    if (http.bearer_token.empty() && host != "127.0.0.1" && host != "localhost" &&
        host != "[::1]") {
      spdlog::warn("serving metrics on {} without --metrics-token-file: anyone who reaches the "
                   "port can read them",
                   options.metrics_listen);
    }
    auto started = crirl::metrics::PrometheusMetrics::Start(options.metrics_listen,
                                                            options.jobs.workers, http);
    if (!started.ok()) {
      spdlog::error("{}", std::string(started.status().message()));
      return 1;
    }
    metrics = *std::move(started);
    options.jobs.metrics = metrics.get();
    options.service.metrics = metrics.get();
  }
  options.service.auth = auth.get();
  crirl::server::ServerOptions so;
  so.listen = options.listen;
  so.credentials = credentials;
  so.jobs = options.jobs;
  so.service = options.service;
  so.http.listen = options.http_listen;
  so.http.tls_cert = options.tls_cert;
  so.http.tls_key = options.tls_key;
  auto server = crirl::server::Server::BuildAndStart(store->get(), std::move(so));
  if (!server.ok()) {
    spdlog::error("{}", std::string(server.status().message()));
    return 1;
  }
  const std::string address = (*server)->address();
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
                 crirl::server::BoundAddress(options.metrics_listen, metrics->port()));
    std::printf("metrics on %s\n",
                crirl::server::BoundAddress(options.metrics_listen, metrics->port()).c_str());
  }
  if ((*server)->http_port() != 0) {
    const std::string http_address =
        crirl::server::BoundAddress(options.http_listen, (*server)->http_port());
    spdlog::info("serving the web view on {}://{}/ ({})",
                 options.tls_cert.empty() ? "http" : "https", http_address,
                 auth ? "the API needs a bearer token" : "no authentication");
    std::printf("http listening on %s\n", http_address.c_str());
    if (!IsLoopback(options.http_listen) && (options.tls_cert.empty() || !auth)) {
      spdlog::warn("serving the web view on {} beyond loopback {}{}; anyone who reaches the port "
                   "can {}",
                   options.http_listen, options.tls_cert.empty() ? "without TLS" : "",
                   auth ? "" : (options.tls_cert.empty() ? " and without tokens" : "without tokens"),
                   auth ? "read the tokens on the wire" : "read every job");
    }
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

  if (!(*server)->Shutdown(deadline)) {
    spdlog::warn("a running job did not stop within the grace period; it was re-queued and "
                 "the process exits without waiting for it");
    spdlog::shutdown();
    std::fflush(nullptr);
    std::_Exit(0);
  }
  server->reset();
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

  if (std::optional<int> code = crirl::server::ParseServerFlags(argc, argv, CRIRL_VERSION)) {
    return *code;
  }
  absl::StatusOr<ServerConfig> config = crirl::server::ServerConfigFromFlags();
  if (!config.ok()) {
    std::fprintf(stderr, "crirl_server: %s\n", std::string(config.status().message()).c_str());
    return 2;
  }
  if (absl::Status st = crirl::service::ConfigureLogging("crirl_server", config->log_format);
      !st.ok()) {
    std::fprintf(stderr, "crirl_server: --log-format: %s\n", std::string(st.message()).c_str());
    return 2;
  }
  return Run(*std::move(config));
}
