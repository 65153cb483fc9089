// server/server_flags: crirl_server's flag table and its kebab-case parser.
#include "server/server_flags.h"

#include <string>
#include <vector>

#include "absl/flags/commandlineflag.h"
#include "absl/flags/reflection.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace crirl::server {
namespace {

using ::testing::HasSubstr;

// ParseServerFlags on these arguments (after the program name).
std::optional<int> Parse(std::vector<std::string> args) {
  args.insert(args.begin(), "crirl_server");
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  return ParseServerFlags(static_cast<int>(argv.size()), argv.data(), "test");
}

TEST(ServerFlags, KebabCaseAndSnakeCaseSetTheSameFlag) {
  ASSERT_EQ(Parse({"--max-dataset-mb=7", "--workers", "3"}), std::nullopt);
  absl::StatusOr<ServerConfig> c = ServerConfigFromFlags();
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->service.max_dataset_bytes, int64_t{7} << 20);
  EXPECT_EQ(c->jobs.workers, 3);
  ASSERT_EQ(Parse({"--max_dataset_mb", "9", "--tls_cert=c.pem", "--tls-key=k.pem"}), std::nullopt);
  c = ServerConfigFromFlags();
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->service.max_dataset_bytes, int64_t{9} << 20);
  EXPECT_EQ(c->tls_cert, "c.pem");
  EXPECT_EQ(c->tls_key, "k.pem");
  ASSERT_EQ(Parse({"--tls-cert=", "--tls-key="}), std::nullopt);
}

TEST(ServerFlags, UnknownFlagsAndBadValuesExit2) {
  EXPECT_EQ(Parse({"--no-such-flag=1"}), 2);
  EXPECT_EQ(Parse({"--workers=many"}), 2);
  EXPECT_EQ(Parse({"positional"}), 2);
  EXPECT_EQ(Parse({"--listen"}), 2);  // needs a value
}

TEST(ServerFlags, HelpAndVersionExit0) {
  testing::internal::CaptureStdout();
  EXPECT_EQ(Parse({"--help"}), 0);
  EXPECT_EQ(Parse({"--version"}), 0);
  const std::string out = testing::internal::GetCapturedStdout();
  EXPECT_THAT(out, HasSubstr("crirl_server test: the CR-IRL gRPC service."));
  EXPECT_THAT(out, HasSubstr("  --max-dataset-mb "));
  EXPECT_THAT(out, HasSubstr("crirl_server test\n"));
}

TEST(ServerConfigFromFlags, OutOfRangeValuesNameTheFlag) {
  ASSERT_EQ(Parse({"--lease-seconds=0.01"}), std::nullopt);
  absl::StatusOr<ServerConfig> c = ServerConfigFromFlags();
  EXPECT_EQ(c.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(c.status().message()),
              HasSubstr("--lease-seconds: 0.01 must be in [0.03, 3600]"));
  ASSERT_EQ(Parse({"--lease-seconds=10", "--max-job-memory-mb=0"}), std::nullopt);
  c = ServerConfigFromFlags();
  EXPECT_THAT(std::string(c.status().message()), HasSubstr("--max-job-memory-mb: 0 must be in"));
  ASSERT_EQ(Parse({"--max-job-memory-mb=4096", "--listen=nocolon"}), std::nullopt);
  c = ServerConfigFromFlags();
  EXPECT_THAT(std::string(c.status().message()), HasSubstr("--listen: \"nocolon\" is not HOST:PORT"));
  ASSERT_EQ(Parse({"--listen=127.0.0.1:0"}), std::nullopt);
  EXPECT_TRUE(ServerConfigFromFlags().ok());
}

TEST(ServerConfigFromFlags, BootstrapLimitsReachTheJobManager) {
  ASSERT_EQ(Parse({"--listen=127.0.0.1:0", "--max-bootstrap-replicates=50",
                   "--bootstrap-threads=3"}),
            std::nullopt);
  absl::StatusOr<ServerConfig> c = ServerConfigFromFlags();
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->jobs.max_bootstrap_replicates, 50);
  EXPECT_EQ(c->jobs.bootstrap_threads, 3);
  ASSERT_EQ(Parse({"--bootstrap-threads=0"}), std::nullopt);
  c = ServerConfigFromFlags();
  EXPECT_THAT(std::string(c.status().message()), HasSubstr("--bootstrap-threads: 0 must be in"));
  ASSERT_EQ(Parse({"--bootstrap-threads=2", "--max-bootstrap-replicates=-1"}), std::nullopt);
  c = ServerConfigFromFlags();
  EXPECT_THAT(std::string(c.status().message()),
              HasSubstr("--max-bootstrap-replicates: -1 must be >= 0"));
  ASSERT_EQ(Parse({"--max-bootstrap-replicates=200"}), std::nullopt);
}

// The flags' defaults are read from the options (stated once, in
// ServerConfig, JobManagerOptions and ServiceOptions): with every flag at its
// default, the configuration is the default-constructed one.
TEST(ServerConfigFromFlags, TheFlagsDefaultsAreTheOptionsOwn) {
  int reset = 0;
  for (const auto& [name, flag] : absl::GetAllFlags()) {
    if (flag->Filename().find("server/server_flags.cc") == std::string::npos) continue;
    std::string error;
    ASSERT_TRUE(flag->ParseFrom(flag->DefaultValue(), &error)) << name << ": " << error;
    ++reset;
  }
  EXPECT_GE(reset, 20);
  absl::StatusOr<ServerConfig> c = ServerConfigFromFlags();
  ASSERT_TRUE(c.ok()) << c.status();
  const ServerConfig d;
  EXPECT_EQ(c->listen, d.listen);
  EXPECT_EQ(c->store_path, d.store_path);
  EXPECT_EQ(c->pg_connections, d.pg_connections);
  EXPECT_EQ(c->log_format, d.log_format);
  EXPECT_EQ(c->shutdown_grace, d.shutdown_grace);
  EXPECT_EQ(c->jobs.workers, d.jobs.workers);
  EXPECT_EQ(c->jobs.max_queued_jobs, d.jobs.max_queued_jobs);
  EXPECT_EQ(c->jobs.lease_ttl, d.jobs.lease_ttl);
  EXPECT_EQ(c->jobs.max_attempts, d.jobs.max_attempts);
  EXPECT_EQ(c->jobs.max_job_memory_bytes, d.jobs.max_job_memory_bytes);
  EXPECT_EQ(c->jobs.max_bootstrap_replicates, d.jobs.max_bootstrap_replicates);
  EXPECT_EQ(c->jobs.bootstrap_threads, d.jobs.bootstrap_threads);
  EXPECT_EQ(c->service.max_dataset_bytes, d.service.max_dataset_bytes);
  EXPECT_EQ(c->service.max_message_bytes, d.service.max_message_bytes);
  EXPECT_EQ(c->service.max_watch_streams_per_tenant, d.service.max_watch_streams_per_tenant);
  EXPECT_EQ(c->service.max_uploads_per_tenant, d.service.max_uploads_per_tenant);
  // What --help prints as the defaults (the values the docs state).
  EXPECT_EQ(absl::FindCommandLineFlag("workers")->DefaultValue(), "2");
  EXPECT_EQ(absl::FindCommandLineFlag("lease_seconds")->DefaultValue(), "10");
  EXPECT_EQ(absl::FindCommandLineFlag("max_dataset_mb")->DefaultValue(), "256");
  EXPECT_EQ(absl::FindCommandLineFlag("max_job_memory_mb")->DefaultValue(), "4096");
  EXPECT_EQ(absl::FindCommandLineFlag("listen")->DefaultValue(), "127.0.0.1:50051");
}

}  // namespace
}  // namespace crirl::server
