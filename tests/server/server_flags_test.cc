// server/server_flags: crirl_server's flag table and its kebab-case parser.
#include "server/server_flags.h"

#include <string>
#include <vector>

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

}  // namespace
}  // namespace crirl::server
