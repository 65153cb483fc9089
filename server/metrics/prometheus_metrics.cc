#include "server/metrics/prometheus_metrics.h"

#include <prometheus/counter.h>
#include <prometheus/exposer.h>
#include <prometheus/gauge.h>
#include <prometheus/histogram.h>
#include <prometheus/registry.h>

#include <exception>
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

}  // namespace

struct PrometheusMetrics::Families {
  explicit Families(prometheus::Registry& r)
      : rpc_requests(prometheus::BuildCounter()
                         .Name("crirl_rpc_requests_total")
                         .Help("Finished RPCs by method and status code")
                         .Register(r)),
        rpc_duration(prometheus::BuildHistogram()
                         .Name("crirl_rpc_duration_seconds")
                         .Help("RPC latency by method and status code")
                         .Register(r)),
        jobs(prometheus::BuildGauge()
                 .Name("crirl_jobs")
                 .Help("Jobs in the store by state (all replicas)")
                 .Register(r)),
        queue_depth(prometheus::BuildGauge()
                        .Name("crirl_queue_depth")
                        .Help("QUEUED jobs in the store (all replicas)")
                        .Register(r)
                        .Add({})),
        finished(prometheus::BuildCounter()
                     .Name("crirl_jobs_finished_total")
                     .Help("Runs of this replica that ended a job, by final state")
                     .Register(r)),
        phase_duration(prometheus::BuildHistogram()
                           .Name("crirl_job_phase_duration_seconds")
                           .Help("Time spent in each CR-IRL phase")
                           .Register(r)),
        upload_bytes(prometheus::BuildCounter()
                         .Name("crirl_upload_bytes_total")
                         .Help("Canonical bytes of uploaded datasets")
                         .Register(r)
                         .Add({})),
        upload_steps(prometheus::BuildCounter()
                         .Name("crirl_upload_steps_total")
                         .Help("Steps of uploaded datasets")
                         .Register(r)
                         .Add({})),
        uploads(prometheus::BuildCounter()
                    .Name("crirl_uploads_total")
                    .Help("Successful uploads")
                    .Register(r)
                    .Add({})),
        lease_claims(prometheus::BuildCounter()
                         .Name("crirl_lease_claims_total")
                         .Help("Jobs claimed by this replica (new leases)")
                         .Register(r)
                         .Add({})),
        lease_renewals(prometheus::BuildCounter()
                           .Name("crirl_lease_renewals_total")
                           .Help("Lease heartbeats of this replica")
                           .Register(r)
                           .Add({})),
        lease_expiries(prometheus::BuildCounter()
                           .Name("crirl_lease_expiries_total")
                           .Help("Expired leases (of any replica) this replica re-queued")
                           .Register(r)
                           .Add({})),
        leases_lost(prometheus::BuildCounter()
                        .Name("crirl_leases_lost_total")
                        .Help("Runs of this replica abandoned because their lease expired")
                        .Register(r)
                        .Add({})),
        workers(prometheus::BuildGauge()
                    .Name("crirl_workers")
                    .Help("Worker threads of this replica")
                    .Register(r)
                    .Add({})),
        workers_busy(prometheus::BuildGauge()
                         .Name("crirl_workers_busy")
                         .Help("Workers of this replica running a job")
                         .Register(r)
                         .Add({})),
        utilisation(prometheus::BuildGauge()
                        .Name("crirl_worker_utilisation")
                        .Help("Busy workers / workers of this replica")
                        .Register(r)
                        .Add({})) {}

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

PrometheusMetrics::PrometheusMetrics()
    : registry_(std::make_shared<prometheus::Registry>()),
      f_(std::make_unique<Families>(*registry_)) {}

PrometheusMetrics::~PrometheusMetrics() = default;

absl::StatusOr<std::unique_ptr<PrometheusMetrics>> PrometheusMetrics::Start(
    const std::string& listen, int32_t workers) {
  std::unique_ptr<PrometheusMetrics> m(new PrometheusMetrics());
  try {
    m->exposer_ = std::make_unique<prometheus::Exposer>(listen, /*num_threads=*/1);
  } catch (const std::exception& e) {
    return absl::UnavailableError(
        absl::StrCat("--metrics_listen: cannot serve metrics on ", listen, ": ", e.what()));
  }
  const std::vector<int> ports = m->exposer_->GetListeningPorts();
  if (ports.empty()) {
    return absl::UnavailableError(
        absl::StrCat("--metrics_listen: cannot serve metrics on ", listen));
  }
  m->port_ = ports.front();
  m->exposer_->RegisterCollectable(m->registry_);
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
