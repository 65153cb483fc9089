// One log line (and one ServiceMetrics call) per RPC: method, status code,
// latency, tenant and the resource id. Ids and messages may carry client
// text: capped and escaped. The handlers (crirl_service.cc) and the
// parse-failure interceptor (rpc_interceptor.cc) both log through it, so a
// call has one line of one shape whoever answered it.
#ifndef CRIRL_SERVER_SERVICE_RPC_LOG_H_
#define CRIRL_SERVER_SERVICE_RPC_LOG_H_

#include <chrono>
#include <string>
#include <utility>

#include <grpcpp/support/status.h>

#include "absl/status/status.h"
#include "server/service/service_metrics.h"

namespace crirl::service {

class RpcLog {
 public:
  // Starts the call's timer. `metrics` may be null.
  RpcLog(std::string method, ServiceMetrics* metrics)
      : method_(std::move(method)), metrics_(metrics), start_(std::chrono::steady_clock::now()) {}

  void SetId(const char* kind, const std::string& id);
  void SetTenant(const std::string& tenant);

  // Converts `status` (once), records the call's metrics and logs it.
  grpc::Status Finish(const absl::Status& status);

 private:
  const std::string method_;
  ServiceMetrics* metrics_;
  std::chrono::steady_clock::time_point start_;
  const char* kind_ = "";
  std::string id_;
  std::string tenant_;
};

}  // namespace crirl::service

#endif  // CRIRL_SERVER_SERVICE_RPC_LOG_H_
