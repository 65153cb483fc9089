// The /metrics endpoint over real sockets on 127.0.0.1: the text format,
// the optional bearer token, and that idle connections neither hold the
// endpoint nor stay open past the request timeout. Reads have a 30 s guard
// only so that a regression fails instead of hanging.
#include "server/metrics/prometheus_metrics.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <memory>
#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace crirl::metrics {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;

// A connected socket to 127.0.0.1:port (-1 on failure), reads bounded by
// the guard.
int Connect(int port) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  timeval guard{30, 0};
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &guard, sizeof(guard));
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) {
    close(fd);
    return -1;
  }
  return fd;
}

// Everything the server sends until it closes (or the guard fires).
std::string ReadAll(int fd) {
  std::string out;
  char buf[4096];
  while (true) {
    const ssize_t n = recv(fd, buf, sizeof(buf), 0);
    if (n <= 0) break;
    out.append(buf, static_cast<size_t>(n));
  }
  return out;
}

std::string Get(int port, const std::string& extra_headers = "") {
  const int fd = Connect(port);
  if (fd < 0) return "connect failed";
  const std::string request =
      "GET /metrics HTTP/1.1\r\nHost: 127.0.0.1\r\n" + extra_headers + "Connection: close\r\n\r\n";
  (void)send(fd, request.data(), request.size(), 0);
  std::string response = ReadAll(fd);
  close(fd);
  return response;
}

std::unique_ptr<PrometheusMetrics> StartOrDie(const MetricsHttpOptions& http) {
  auto m = PrometheusMetrics::Start("127.0.0.1:0", /*workers=*/3, http);
  EXPECT_TRUE(m.ok()) << m.status();
  return m.ok() ? *std::move(m) : nullptr;
}

TEST(PrometheusMetrics, ServesTheTextFormatWithoutATokenWhenNoneIsSet) {
  auto m = StartOrDie({});
  ASSERT_NE(m, nullptr);
  m->JobFinished(v1::JOB_STATE_SUCCEEDED);
  const std::string response = Get(m->port());
  EXPECT_THAT(response, StartsWith("HTTP/1.1 200 OK"));
  EXPECT_THAT(response, HasSubstr("text/plain; version=0.0.4"));
  EXPECT_THAT(response, HasSubstr("\ncrirl_workers 3\n"));
  EXPECT_THAT(response, HasSubstr("crirl_jobs_finished_total{state=\"SUCCEEDED\"} 1"));
}

TEST(PrometheusMetrics, WithATokenOnlyScrapesThatSendItAreServed) {
  MetricsHttpOptions http;
  http.bearer_token = "s3cret-scrape-token";
  auto m = StartOrDie(http);
  ASSERT_NE(m, nullptr);
  const std::string none = Get(m->port());
  EXPECT_THAT(none, StartsWith("HTTP/1.1 401 Unauthorized"));
  EXPECT_THAT(none, HasSubstr("WWW-Authenticate: Bearer"));
  EXPECT_THAT(none, ::testing::Not(HasSubstr("crirl_workers")));
  for (const char* wrong : {"Bearer s3cret-scrape-toke", "Bearer s3cret-scrape-tokenX",
                            "Basic s3cret-scrape-token", "s3cret-scrape-token"}) {
    const std::string response = Get(m->port(), std::string("Authorization: ") + wrong + "\r\n");
    EXPECT_THAT(response, StartsWith("HTTP/1.1 401")) << wrong;
  }
  const std::string right = Get(m->port(), "Authorization: Bearer s3cret-scrape-token\r\n");
  EXPECT_THAT(right, StartsWith("HTTP/1.1 200 OK"));
  EXPECT_THAT(right, HasSubstr("\ncrirl_workers 3\n"));
}

TEST(PrometheusMetrics, IdleConnectionsDoNotHoldTheEndpoint) {
  // One thread fewer idle connections than threads: before, the single
  // HTTP thread waited 30 s on the first idle connection.
  MetricsHttpOptions http;
  http.threads = 4;
  http.request_timeout_ms = 60000;  // the idle ones stay open throughout
  auto m = StartOrDie(http);
  ASSERT_NE(m, nullptr);
  std::vector<int> idle;
  for (int i = 0; i < http.threads - 1; ++i) idle.push_back(Connect(m->port()));
  for (int fd : idle) ASSERT_GE(fd, 0);
  EXPECT_THAT(Get(m->port()), StartsWith("HTTP/1.1 200 OK"));
  for (int fd : idle) close(fd);
}

TEST(PrometheusMetrics, AnIdleConnectionIsClosedAfterTheRequestTimeout) {
  MetricsHttpOptions http;
  http.request_timeout_ms = 100;
  auto m = StartOrDie(http);
  ASSERT_NE(m, nullptr);
  const int fd = Connect(m->port());
  ASSERT_GE(fd, 0);
  char c = 0;
  // 0: the server closed it (the 30 s guard would give -1).
  EXPECT_EQ(recv(fd, &c, 1, 0), 0);
  close(fd);
}

TEST(PrometheusMetrics, BadHttpOptionsAreRefused) {
  MetricsHttpOptions http;
  http.threads = 0;
  EXPECT_EQ(PrometheusMetrics::Start("127.0.0.1:0", 1, http).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace crirl::metrics
