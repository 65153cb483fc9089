// Prometheus metrics of one crirl_server replica (prometheus-cpp), served
// as text on http://HOST:PORT/metrics by an embedded civetweb server
// (--metrics-listen): several worker threads and a short request timeout, so
// an idle or slow connection cannot hold the endpoint, and an optional bearer
// token (--metrics-token-file) that every scrape must send
// ("Authorization: Bearer TOKEN"; 401 otherwise). Implements the observer interfaces of the job layer
// (jobs::JobMetrics) and of the service layer (service::ServiceMetrics), so
// neither layer depends on prometheus-cpp. Families (docs/operations.md):
//   crirl_rpc_requests_total{method,code}, crirl_rpc_duration_seconds{method,code}
//   crirl_jobs{state} (whole store), crirl_queue_depth
//   crirl_jobs_finished_total{state} (this replica)
//   crirl_job_phase_duration_seconds{phase}
//   crirl_upload_bytes_total, crirl_upload_steps_total, crirl_uploads_total
//   crirl_lease_claims_total, crirl_lease_renewals_total,
//   crirl_lease_expiries_total, crirl_leases_lost_total
//   crirl_workers, crirl_workers_busy, crirl_worker_utilisation
#ifndef CRIRL_SERVER_METRICS_PROMETHEUS_METRICS_H_
#define CRIRL_SERVER_METRICS_PROMETHEUS_METRICS_H_

#include <cstdint>
#include <map>
#include <memory>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "server/jobs/job_metrics.h"
#include "server/service/service_metrics.h"

class CivetServer;
namespace prometheus {
class Registry;
}  // namespace prometheus

namespace crirl::metrics {

struct MetricsHttpOptions {
  // Non-empty: scrapes must send "Authorization: Bearer <token>".
  std::string bearer_token;
  // HTTP worker threads (>= 1) and how long one waits for a request on an
  // accepted connection before closing it (> 0).
  int32_t threads = 4;
  int32_t request_timeout_ms = 2000;
};

class PrometheusMetrics final : public jobs::JobMetrics, public service::ServiceMetrics {
 public:
  // Starts serving /metrics on `listen` (HOST:PORT; port 0 picks one).
  // UNAVAILABLE when the address cannot be bound.
  static absl::StatusOr<std::unique_ptr<PrometheusMetrics>> Start(
      const std::string& listen, int32_t workers, const MetricsHttpOptions& http = {});
  ~PrometheusMetrics() override;

  // The bound port (the real one when `listen` asked for 0).
  int port() const { return port_; }

  // service::ServiceMetrics
  void Rpc(const std::string& method, absl::StatusCode code, double seconds) override;
  void Upload(int64_t bytes, int64_t steps) override;

  // jobs::JobMetrics
  void LeaseClaimed() override;
  void LeaseRenewed() override;
  void LeaseExpired() override;
  void LeaseLost() override;
  void PhaseFinished(const std::string& phase, double seconds) override;
  void JobFinished(v1::JobState state) override;
  void JobCounts(const std::map<v1::JobState, int64_t>& counts) override;
  void BusyWorkers(int32_t busy, int32_t total) override;

 private:
  struct Families;
  class Endpoint;
  PrometheusMetrics();
  std::shared_ptr<prometheus::Registry> registry_;
  std::unique_ptr<Families> f_;
  std::unique_ptr<Endpoint> endpoint_;  // before server_: outlives its calls
  std::unique_ptr<CivetServer> server_;
  int port_ = 0;
};

}  // namespace crirl::metrics

#endif  // CRIRL_SERVER_METRICS_PROMETHEUS_METRICS_H_
