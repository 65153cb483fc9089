#include "server/service/status_convert.h"

#include <string>

namespace crirl::service {

grpc::Status ToGrpcStatus(const absl::Status& status) {
  if (status.ok()) return grpc::Status::OK;
  const int code = static_cast<int>(status.code());
  // OK (0) .. UNAUTHENTICATED (16) are the codes both libraries define.
  if (code < 1 || code > static_cast<int>(grpc::StatusCode::UNAUTHENTICATED)) {
    return grpc::Status(grpc::StatusCode::INTERNAL,
                        "status code " + std::to_string(code) + ": " + std::string(status.message()));
  }
  return grpc::Status(static_cast<grpc::StatusCode>(code), std::string(status.message()));
}

}  // namespace crirl::service
