// What the gRPC service reports for monitoring: an observer interface so the
// service stays free of any metrics library (server/metrics/ implements it
// with Prometheus). Thread-safe implementations; no-op defaults.
#ifndef CRIRL_SERVER_SERVICE_SERVICE_METRICS_H_
#define CRIRL_SERVER_SERVICE_SERVICE_METRICS_H_

#include <cstdint>
#include <string>

#include "absl/status/status.h"

namespace crirl::service {

class ServiceMetrics {
 public:
  virtual ~ServiceMetrics() = default;
  // One finished RPC: method name, status code and latency.
  virtual void Rpc(const std::string& method, absl::StatusCode code, double seconds) {}
  // One stored (or already stored) upload: canonical bytes and steps.
  virtual void Upload(int64_t bytes, int64_t steps) {}
};

}  // namespace crirl::service

#endif  // CRIRL_SERVER_SERVICE_SERVICE_METRICS_H_
