#include "server/metrics/prometheus_metrics.h"

#include <CivetServer.h>
#include <prometheus/counter.h>
#include <prometheus/gauge.h>
#include <prometheus/histogram.h>
#include <prometheus/registry.h>
#include <prometheus/text_serializer.h>

#include <exception>
#include <string_view>
#include <utility>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"

namespace crirl::metrics {
namespace {

// RPC latencies: 0.5 ms .. 60 s (uploads and WatchJob streams are long).
const prometheus::Histogram::BucketBoundaries& RpcBuckets() {
  static const auto* b = new prometheus::Histogram::BucketBoundaries{
      0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30, 60};
  return *b;
}

// CR-IRL phases: 1 ms .. 30 min.
const prometheus::Histogram::BucketBoundaries& PhaseBuckets() {
  static const auto* b = new prometheus::Histogram::BucketBoundaries{
      0.001, 0.01, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30, 60, 300, 1800};
  return *b;
}

std::string StateLabel(v1::JobState state) {
  std::string name = v1::JobState_Name(state);
  constexpr absl::string_view kPrefix = "JOB_STATE_";
  if (absl::StartsWith(name, kPrefix)) name = name.substr(kPrefix.size());
  return name.empty() ? absl::StrCat(static_cast<int>(state)) : name;
}

// A metric family registered on `r`; `builder` is prometheus::BuildCounter(),
// BuildGauge() or BuildHistogram().
template <typename Builder>
auto& Family(Builder builder, prometheus::Registry& r, const char* name, const char* help) {
  return builder.Name(name).Help(help).Register(r);
}

// The one unlabelled metric of a new family.
template <typename Builder>
auto& One(Builder builder, prometheus::Registry& r, const char* name, const char* help) {
  return Family(std::move(builder), r, name, help).Add({});
}

}  // namespace

struct PrometheusMetrics::Families {
  explicit Families(prometheus::Registry& r)
      : rpc_requests(Family(prometheus::BuildCounter(), r, "crirl_rpc_requests_total",
                            "Finished RPCs by method and status code")),
        rpc_duration(Family(prometheus::BuildHistogram(), r, "crirl_rpc_duration_seconds",
                            "RPC latency by method and status code")),
        jobs(Family(prometheus::BuildGauge(), r, "crirl_jobs",
                    "Jobs in the store by state (all replicas)")),
        queue_depth(One(prometheus::BuildGauge(), r, "crirl_queue_depth",
                        "QUEUED jobs in the store (all replicas)")),
        finished(Family(prometheus::BuildCounter(), r, "crirl_jobs_finished_total",
                        "Runs of this replica that ended a job, by final state")),
        phase_duration(Family(prometheus::BuildHistogram(), r, "crirl_job_phase_duration_seconds",
                              "Time spent in each CR-IRL phase")),
        upload_bytes(One(prometheus::BuildCounter(), r, "crirl_upload_bytes_total",
                         "Canonical bytes of uploaded datasets")),
        upload_steps(One(prometheus::BuildCounter(), r, "crirl_upload_steps_total",
                         "Steps of uploaded datasets")),
        uploads(One(prometheus::BuildCounter(), r, "crirl_uploads_total",
                    "Successful uploads")),
        lease_claims(One(prometheus::BuildCounter(), r, "crirl_lease_claims_total",
                         "Jobs claimed by this replica (new leases)")),
        lease_renewals(One(prometheus::BuildCounter(), r, "crirl_lease_renewals_total",
                           "Lease heartbeats of this replica")),
        lease_expiries(One(prometheus::BuildCounter(), r, "crirl_lease_expiries_total",
                           "Expired leases (of any replica) this replica re-queued")),
        leases_lost(One(prometheus::BuildCounter(), r, "crirl_leases_lost_total",
                        "Runs of this replica abandoned because their lease expired")),
        workers(One(prometheus::BuildGauge(), r, "crirl_workers",
                    "Worker threads of this replica")),
        workers_busy(One(prometheus::BuildGauge(), r, "crirl_workers_busy",
                         "Workers of this replica running a job")),
        utilisation(One(prometheus::BuildGauge(), r, "crirl_worker_utilisation",
                        "Busy workers / workers of this replica")) {}

  prometheus::Family<prometheus::Counter>& rpc_requests;
  prometheus::Family<prometheus::Histogram>& rpc_duration;
  prometheus::Family<prometheus::Gauge>& jobs;
  prometheus::Gauge& queue_depth;
  prometheus::Family<prometheus::Counter>& finished;
  prometheus::Family<prometheus::Histogram>& phase_duration;
  prometheus::Counter& upload_bytes;
  prometheus::Counter& upload_steps;
  prometheus::Counter& uploads;
  prometheus::Counter& lease_claims;
  prometheus::Counter& lease_renewals;
  prometheus::Counter& lease_expiries;
  prometheus::Counter& leases_lost;
  prometheus::Gauge& workers;
  prometheus::Gauge& workers_busy;
  prometheus::Gauge& utilisation;
};

// GET /metrics: the registry in Prometheus's text format, after the bearer
// token check when one is set.
class PrometheusMetrics::Endpoint : public CivetHandler {
 public:
  Endpoint(std::shared_ptr<prometheus::Registry> registry, std::string token)
      : registry_(std::move(registry)), expected_(token.empty() ? "" : "Bearer " + token) {}

  bool handleGet(CivetServer* /*server*/, mg_connection* conn) override {
    if (!expected_.empty()) {
      const char* given = mg_get_header(conn, "Authorization");
      if (given == nullptr || !SameBytes(given, expected_)) {
        static constexpr std::string_view kBody = "401 Unauthorized: send the scrape token\n";
        mg_printf(conn,
                  "HTTP/1.1 401 Unauthorized\r\nWWW-Authenticate: Bearer realm=\"crirl\"\r\n"
                  "Content-Type: text/plain; charset=utf-8\r\nContent-Length: %zu\r\n"
                  "Connection: close\r\n\r\n",
                  kBody.size());
        mg_write(conn, kBody.data(), kBody.size());
        return true;
      }
    }
    const std::string body = prometheus::TextSerializer().Serialize(registry_->Collect());
    mg_printf(conn,
              "HTTP/1.1 200 OK\r\nContent-Type: text/plain; version=0.0.4; charset=utf-8\r\n"
              "Content-Length: %zu\r\nConnection: close\r\n\r\n",
              body.size());
    mg_write(conn, body.data(), body.size());
    return true;
  }

 private:
  // Compares in time independent of where equal-length strings differ.
  static bool SameBytes(std::string_view given, std::string_view expected) {
    if (given.size() != expected.size()) return false;
    unsigned char diff = 0;
    for (size_t i = 0; i < given.size(); ++i) {
      diff |= static_cast<unsigned char>(given[i] ^ expected[i]);
    }
    return diff == 0;
  }

  const std::shared_ptr<prometheus::Registry> registry_;
  const std::string expected_;
};

PrometheusMetrics::PrometheusMetrics()
    : registry_(std::make_shared<prometheus::Registry>()),
      f_(std::make_unique<Families>(*registry_)) {}

PrometheusMetrics::~PrometheusMetrics() {
  server_.reset();  // stops the HTTP threads before the endpoint goes
}

absl::StatusOr<std::unique_ptr<PrometheusMetrics>> PrometheusMetrics::Start(
    const std::string& listen, int32_t workers, const MetricsHttpOptions& http) {
  if (http.threads < 1 || http.request_timeout_ms <= 0) {
    return absl::InvalidArgumentError("metrics: threads must be >= 1 and the timeout > 0");
  }
  std::unique_ptr<PrometheusMetrics> m(new PrometheusMetrics());
  m->endpoint_ = std::make_unique<Endpoint>(m->registry_, http.bearer_token);
  const std::vector<std::string> options = {
      "listening_ports", listen,
      "num_threads", absl::StrCat(http.threads),
      "request_timeout_ms", absl::StrCat(http.request_timeout_ms),
      "enable_keep_alive", "no"};
  try {
    m->server_ = std::make_unique<CivetServer>(options);
  } catch (const std::exception& e) {
    return absl::UnavailableError(
        absl::StrCat("--metrics-listen: cannot serve metrics on ", listen, ": ", e.what()));
  }
  const std::vector<int> ports = m->server_->getListeningPorts();
  if (ports.empty()) {
    return absl::UnavailableError(
        absl::StrCat("--metrics-listen: cannot serve metrics on ", listen));
  }
  m->port_ = ports.front();
  m->server_->addHandler("/metrics", m->endpoint_.get());
  m->f_->workers.Set(workers);
  // Every job state appears from the first scrape on (0 until counted).
  for (v1::JobState s : {v1::JOB_STATE_QUEUED, v1::JOB_STATE_RUNNING, v1::JOB_STATE_SUCCEEDED,
                         v1::JOB_STATE_FAILED, v1::JOB_STATE_CANCELLED}) {
    m->f_->jobs.Add({{"state", StateLabel(s)}}).Set(0);
  }
  return m;
}

void PrometheusMetrics::Rpc(const std::string& method, absl::StatusCode code, double seconds) {
  const prometheus::Labels labels{{"method", method}, {"code", absl::StatusCodeToString(code)}};
  f_->rpc_requests.Add(labels).Increment();
  f_->rpc_duration.Add(labels, RpcBuckets()).Observe(seconds);
}

void PrometheusMetrics::Upload(int64_t bytes, int64_t steps) {
  f_->uploads.Increment();
  f_->upload_bytes.Increment(static_cast<double>(bytes));
  f_->upload_steps.Increment(static_cast<double>(steps));
}

void PrometheusMetrics::LeaseClaimed() { f_->lease_claims.Increment(); }
void PrometheusMetrics::LeaseRenewed() { f_->lease_renewals.Increment(); }
void PrometheusMetrics::LeaseExpired() { f_->lease_expiries.Increment(); }
void PrometheusMetrics::LeaseLost() { f_->leases_lost.Increment(); }

void PrometheusMetrics::PhaseFinished(const std::string& phase, double seconds) {
  f_->phase_duration.Add({{"phase", phase.empty() ? "start" : phase}}, PhaseBuckets())
      .Observe(seconds);
}

void PrometheusMetrics::JobFinished(v1::JobState state) {
  f_->finished.Add({{"state", StateLabel(state)}}).Increment();
}

void PrometheusMetrics::JobCounts(const std::map<v1::JobState, int64_t>& counts) {
  for (v1::JobState s : {v1::JOB_STATE_QUEUED, v1::JOB_STATE_RUNNING, v1::JOB_STATE_SUCCEEDED,
                         v1::JOB_STATE_FAILED, v1::JOB_STATE_CANCELLED}) {
    const auto it = counts.find(s);
    const double n = it == counts.end() ? 0.0 : static_cast<double>(it->second);
    f_->jobs.Add({{"state", StateLabel(s)}}).Set(n);
    if (s == v1::JOB_STATE_QUEUED) f_->queue_depth.Set(n);
  }
}

void PrometheusMetrics::BusyWorkers(int32_t busy, int32_t total) {
  f_->workers.Set(total);
  f_->workers_busy.Set(busy);
  f_->utilisation.Set(total > 0 ? static_cast<double>(busy) / total : 0.0);
}

}  // namespace crirl::metrics
