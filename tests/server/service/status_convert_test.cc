// server/service/status_convert: the one absl -> gRPC status conversion.
#include "server/service/status_convert.h"

#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace crirl::service {
namespace {

TEST(ToGrpcStatus, SameCodeSameMessage) {
  for (const absl::Status& st :
       {absl::InvalidArgumentError("spec.eps: 2 is outside [0, 1)"),
        absl::NotFoundError("job 'x' not found"), absl::ResourceExhaustedError("queue is full"),
        absl::UnauthenticatedError("bearer token"), absl::FailedPreconditionError("running")}) {
    const grpc::Status g = ToGrpcStatus(st);
    EXPECT_EQ(static_cast<int>(g.error_code()), static_cast<int>(st.code()));
    EXPECT_EQ(g.error_message(), std::string(st.message()));
  }
  EXPECT_TRUE(ToGrpcStatus(absl::OkStatus()).ok());
}

// absl::Status itself turns a code outside google.rpc.Code into UNKNOWN,
// which passes through as UNKNOWN.
TEST(ToGrpcStatus, ACodeOutsideTheRangeArrivesAsUnknown) {
  const grpc::Status g = ToGrpcStatus(absl::Status(static_cast<absl::StatusCode>(99), "odd"));
  EXPECT_EQ(g.error_code(), grpc::StatusCode::UNKNOWN);
  EXPECT_EQ(g.error_message(), "odd");
}

}  // namespace
}  // namespace crirl::service
