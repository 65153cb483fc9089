#include "server/server_flags.h"

#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include "absl/flags/commandlineflag.h"
#include "absl/flags/flag.h"
#include "absl/flags/reflection.h"
#include "absl/strings/str_format.h"
#include "absl/strings/string_view.h"
#include "absl/time/time.h"

namespace {

// The flags' defaults are the options' own (ServerConfig in server_flags.h,
// jobs::JobManagerOptions, service::ServiceOptions), stated once there.
const crirl::server::ServerConfig& Defaults() {
  static const crirl::server::ServerConfig defaults;
  return defaults;
}

}  // namespace

ABSL_FLAG(std::string, listen, Defaults().listen,
          "address to serve on, HOST:PORT (port 0 = any); 0.0.0.0:PORT to accept other hosts");
ABSL_FLAG(std::string, store, Defaults().store_path,
          "job store: a path or sqlite:PATH (embedded SQLite, one replica), or a PostgreSQL URI "
          "postgresql://USER@HOST[:PORT]/DB (shared by any number of replicas)");
ABSL_FLAG(int32_t, pg_connections, Defaults().pg_connections,
          "PostgreSQL store: connections in the pool (0 = workers + 6)");
ABSL_FLAG(double, lease_seconds, absl::ToDoubleSeconds(Defaults().jobs.lease_ttl),
          "how long a claimed job stays leased without a heartbeat; a replica that dies "
          "loses its jobs to the others after this long");
ABSL_FLAG(std::string, metrics_listen, "",
          "HOST:PORT serving Prometheus metrics on /metrics (empty = off)");
ABSL_FLAG(std::string, metrics_token_file, "",
          "file holding the bearer token every /metrics scrape must send (empty = none)");
ABSL_FLAG(std::string, http_listen, "",
          "HOST:PORT serving the web view (job list, job pages) and its JSON API /api/v1 "
          "(empty = off; port 0 = any; HTTPS with --tls-cert)");
ABSL_FLAG(int32_t, max_watch_streams_per_tenant, Defaults().service.max_watch_streams_per_tenant,
          "open WatchJob streams per tenant (0 = no cap)");
ABSL_FLAG(int32_t, max_uploads_per_tenant, Defaults().service.max_uploads_per_tenant,
          "uploads in progress per tenant (0 = no cap)");
ABSL_FLAG(int32_t, workers, Defaults().jobs.workers, "worker threads running jobs");
ABSL_FLAG(int32_t, max_queued_jobs, Defaults().jobs.max_queued_jobs,
          "queued jobs beyond which SubmitJob is refused");
ABSL_FLAG(int64_t, max_dataset_mb, Defaults().service.max_dataset_bytes >> 20,
          "largest dataset an upload may store, MiB");
ABSL_FLAG(int64_t, max_message_mb, Defaults().service.max_message_bytes >> 20,
          "largest message the server accepts, MiB");
ABSL_FLAG(int32_t, shutdown_grace_seconds, static_cast<int32_t>(Defaults().shutdown_grace.count()),
          "on SIGTERM/SIGINT, how long in-flight calls and running jobs may take to stop");
ABSL_FLAG(std::string, auth_tokens_file, "",
          "bearer tokens, one \"TOKEN TENANT [user|admin]\" a line (reloaded on SIGHUP); "
          "empty = no authentication, one tenant");
ABSL_FLAG(std::string, tls_cert, "", "PEM certificate chain of the server (with --tls_key)");
ABSL_FLAG(std::string, tls_key, "", "PEM private key of the server");
ABSL_FLAG(std::string, tls_client_ca, "",
          "PEM CA bundle: require and verify client certificates (mutual TLS)");
ABSL_FLAG(int32_t, max_attempts, Defaults().jobs.max_attempts,
          "starts of a job in all; a job the process dies under this often ends FAILED");
ABSL_FLAG(int64_t, max_job_memory_mb, Defaults().jobs.max_job_memory_bytes >> 20,
          "SubmitJob refuses jobs whose estimated memory exceeds this, MiB");
ABSL_FLAG(std::string, log_format, Defaults().log_format, "log lines on stderr: text or json");
ABSL_FLAG(int32_t, max_bootstrap_replicates, Defaults().jobs.max_bootstrap_replicates,
          "SubmitJob refuses specs asking for more bootstrap replicates than this "
          "(INVALID_ARGUMENT naming spec.bootstrap_replicates)");
ABSL_FLAG(int32_t, bootstrap_threads, Defaults().jobs.bootstrap_threads,
          "threads a job's bootstrap replicates run on (the memory estimate counts one solve "
          "per thread)");

namespace crirl::server {
namespace {

// The flags defined in this file (absl also registers its own, e.g.
// --flagfile, which the server does not offer), by their kebab-case name.
std::vector<absl::CommandLineFlag*> ServerFlags() {
  std::vector<absl::CommandLineFlag*> flags;
  for (const auto& [name, flag] : absl::GetAllFlags()) {
    if (flag->Filename().find("server/server_flags.cc") != std::string::npos) flags.push_back(flag);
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

void PrintHelp(const char* version) {
  std::printf("crirl_server %s: the CR-IRL gRPC service.\nUsage: crirl_server [flags]\n\nFlags:\n", version);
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

}  // namespace

std::optional<int> ParseServerFlags(int argc, char** argv, const char* version) {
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
      PrintHelp(version);
      return 0;
    }
    if (arg == "--version") {
      std::printf("crirl_server %s\n", version);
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


absl::Status ServerConfig::Validate() const {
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
  if (!http_listen.empty() && http_listen.find(':') == std::string::npos) {
    return absl::InvalidArgumentError("--http-listen: \"" + http_listen + "\" is not HOST:PORT");
  }
  if (!metrics_token_file.empty() && metrics_listen.empty()) {
    return absl::InvalidArgumentError("--metrics-token-file: needs --metrics-listen");
  }
  if (service.max_watch_streams_per_tenant < 0) {
    return absl::InvalidArgumentError("--max-watch-streams-per-tenant: must be >= 0 (0 = no cap)");
  }
  if (service.max_uploads_per_tenant < 0) {
    return absl::InvalidArgumentError("--max-uploads-per-tenant: must be >= 0 (0 = no cap)");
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

absl::StatusOr<ServerConfig> ServerConfigFromFlags() {
  ServerConfig options;
  options.listen = absl::GetFlag(FLAGS_listen);
  options.store_path = absl::GetFlag(FLAGS_store);
  options.pg_connections = absl::GetFlag(FLAGS_pg_connections);
  options.metrics_listen = absl::GetFlag(FLAGS_metrics_listen);
  options.metrics_token_file = absl::GetFlag(FLAGS_metrics_token_file);
  options.http_listen = absl::GetFlag(FLAGS_http_listen);
  options.service.max_watch_streams_per_tenant = absl::GetFlag(FLAGS_max_watch_streams_per_tenant);
  options.service.max_uploads_per_tenant = absl::GetFlag(FLAGS_max_uploads_per_tenant);
  const double lease_seconds = absl::GetFlag(FLAGS_lease_seconds);
  if (!(lease_seconds >= 0.03 && lease_seconds <= 3600)) {
    return absl::InvalidArgumentError(absl::StrFormat("--lease-seconds: %g must be in [0.03, 3600]", lease_seconds));
  }
  options.jobs.lease_ttl = absl::Seconds(lease_seconds);
  options.jobs.workers = absl::GetFlag(FLAGS_workers);
  options.jobs.max_queued_jobs = absl::GetFlag(FLAGS_max_queued_jobs);
  options.jobs.max_attempts = absl::GetFlag(FLAGS_max_attempts);
  const int64_t job_mb = absl::GetFlag(FLAGS_max_job_memory_mb);
  if (job_mb <= 0 || job_mb > (int64_t{1} << 30)) {
    return absl::InvalidArgumentError(absl::StrFormat("--max-job-memory-mb: %lld must be in [1, 2^30]", static_cast<long long>(job_mb)));
  }
  options.jobs.max_job_memory_bytes = job_mb << 20;
  options.jobs.max_bootstrap_replicates = absl::GetFlag(FLAGS_max_bootstrap_replicates);
  if (options.jobs.max_bootstrap_replicates < 0) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "--max-bootstrap-replicates: %d must be >= 0", options.jobs.max_bootstrap_replicates));
  }
  options.jobs.bootstrap_threads = absl::GetFlag(FLAGS_bootstrap_threads);
  if (options.jobs.bootstrap_threads < 1 || options.jobs.bootstrap_threads > 256) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "--bootstrap-threads: %d must be in [1, 256]", options.jobs.bootstrap_threads));
  }
  options.auth_tokens_file = absl::GetFlag(FLAGS_auth_tokens_file);
  options.tls_cert = absl::GetFlag(FLAGS_tls_cert);
  options.tls_key = absl::GetFlag(FLAGS_tls_key);
  options.tls_client_ca = absl::GetFlag(FLAGS_tls_client_ca);
  const int64_t dataset_mb = absl::GetFlag(FLAGS_max_dataset_mb);
  const int64_t message_mb = absl::GetFlag(FLAGS_max_message_mb);
  if (dataset_mb <= 0 || dataset_mb > (int64_t{1} << 30)) {
    return absl::InvalidArgumentError(absl::StrFormat("--max-dataset-mb: %lld must be in [1, 2^30]", static_cast<long long>(dataset_mb)));
  }
  if (message_mb <= 0 || message_mb >= 2048) {
    return absl::InvalidArgumentError(absl::StrFormat("--max-message-mb: %lld must be in [1, 2047]", static_cast<long long>(message_mb)));
  }
  options.service.max_dataset_bytes = dataset_mb << 20;
  options.service.max_message_bytes = message_mb << 20;
  options.shutdown_grace = std::chrono::seconds(absl::GetFlag(FLAGS_shutdown_grace_seconds));
  options.log_format = absl::GetFlag(FLAGS_log_format);
  if (absl::Status st = options.Validate(); !st.ok()) return st;
  return options;
}

}  // namespace crirl::server
