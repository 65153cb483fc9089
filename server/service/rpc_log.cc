#include "server/service/rpc_log.h"

#include <spdlog/spdlog.h>

#include "absl/strings/str_cat.h"
#include "server/jobs/safe_log.h"
#include "server/service/status_convert.h"

namespace crirl::service {

void RpcLog::SetId(const char* kind, const std::string& id) {
  kind_ = kind;
  id_ = jobs::SafeForLog(id);
}

void RpcLog::SetTenant(const std::string& tenant) { tenant_ = jobs::SafeForLog(tenant, 64); }

grpc::Status RpcLog::Finish(const absl::Status& status) {
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start_)
          .count();
  std::string ids;
  if (!tenant_.empty()) absl::StrAppend(&ids, " tenant=", tenant_);
  if (!id_.empty()) absl::StrAppend(&ids, " ", kind_, "=", id_);
  const std::string code = absl::StatusCodeToString(status.code());
  if (metrics_ != nullptr) metrics_->Rpc(method_, status.code(), ms / 1000.0);
  if (status.ok()) {
    spdlog::info("rpc={} code={} ms={:.2f}{}", method_, code, ms, ids);
  } else {
    const bool server_fault = status.code() == absl::StatusCode::kInternal ||
                              status.code() == absl::StatusCode::kUnknown ||
                              status.code() == absl::StatusCode::kDataLoss ||
                              status.code() == absl::StatusCode::kResourceExhausted;
    spdlog::log(server_fault ? spdlog::level::warn : spdlog::level::info,
                "rpc={} code={} ms={:.2f}{} error=\"{}\"", method_, code, ms, ids,
                jobs::SafeForLog(status.message(), 1024));
  }
  return ToGrpcStatus(status);
}

}  // namespace crirl::service
