// The one place where a domain absl::Status becomes a grpc::Status.
#ifndef CRIRL_SERVER_SERVICE_STATUS_CONVERT_H_
#define CRIRL_SERVER_SERVICE_STATUS_CONVERT_H_

#include <grpcpp/support/status.h>

#include "absl/status/status.h"

namespace crirl::service {

// Same code, same message: absl and gRPC share the google.rpc.Code numbering,
// so the caller's next step (fix the request, retry, wait, ...) is preserved.
// A code outside the known range (a bug, never produced by the domain)
// becomes INTERNAL rather than UNKNOWN, with the original number in the
// message.
grpc::Status ToGrpcStatus(const absl::Status& status);

}  // namespace crirl::service

#endif  // CRIRL_SERVER_SERVICE_STATUS_CONVERT_H_
