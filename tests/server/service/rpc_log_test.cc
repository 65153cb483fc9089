// server/service/rpc_log: one log line and one metrics call per RPC, client
// text escaped, the status converted once.
#include "server/service/rpc_log.h"

#include <string>
#include <vector>

#include <grpcpp/support/status.h>

#include "absl/status/status.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/service/service_metrics.h"
#include "tests/support/captured_log.h"

namespace crirl::service {
namespace {

using ::crirl::testutil::CapturedLog;
using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::MatchesRegex;
using ::testing::Not;
using ::testing::SizeIs;

struct RecordedRpc {
  std::string method;
  absl::StatusCode code;
  double seconds;
};

class RecordingMetrics : public ServiceMetrics {
 public:
  void Rpc(const std::string& method, absl::StatusCode code, double seconds) override {
    rpcs.push_back({method, code, seconds});
  }
  std::vector<RecordedRpc> rpcs;
};

TEST(RpcLog, AnOkCallIsOneInfoLineWithTenantIdAndLatencyAndOneMetricsCall) {
  CapturedLog log;
  RecordingMetrics metrics;
  RpcLog rpc("GetJob", &metrics);
  rpc.SetTenant("tenant-a");
  rpc.SetId("job", "job-7");
  const grpc::Status st = rpc.Finish(absl::OkStatus());
  EXPECT_TRUE(st.ok());
  const std::vector<std::string> lines = log.Lines("rpc=GetJob");
  ASSERT_THAT(lines, SizeIs(1));
  EXPECT_THAT(lines[0], MatchesRegex(".*\\[info\\] rpc=GetJob code=OK ms=[0-9]+\\.[0-9]{2} "
                                     "tenant=tenant-a job=job-7.*"));
  ASSERT_THAT(metrics.rpcs, SizeIs(1));
  EXPECT_EQ(metrics.rpcs[0].method, "GetJob");
  EXPECT_EQ(metrics.rpcs[0].code, absl::StatusCode::kOk);
  EXPECT_GE(metrics.rpcs[0].seconds, 0.0);
}

TEST(RpcLog, AClientErrorIsInfoAServerFaultAWarningBothWithTheEscapedMessage) {
  CapturedLog log;
  {
    RpcLog rpc("SubmitJob", nullptr);  // no metrics: nothing to call
    const grpc::Status st =
        rpc.Finish(absl::InvalidArgumentError("spec.eps: \"1\" is\noutside [0, 1)"));
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_EQ(st.error_message(), "spec.eps: \"1\" is\noutside [0, 1)") << "the client's copy is not escaped";
  }
  {
    RpcLog rpc("GetResult", nullptr);
    EXPECT_EQ(rpc.Finish(absl::DataLossError("row")).error_code(), grpc::StatusCode::DATA_LOSS);
  }
  const std::vector<std::string> submit = log.Lines("rpc=SubmitJob");
  ASSERT_THAT(submit, SizeIs(1));
  EXPECT_THAT(submit[0], HasSubstr("[info] rpc=SubmitJob code=INVALID_ARGUMENT"));
  EXPECT_THAT(submit[0], HasSubstr("error=\"spec.eps: \\\"1\\\" is\\noutside [0, 1)\""));
  EXPECT_THAT(log.Lines("rpc=GetResult"),
              ElementsAre(HasSubstr("[warning] rpc=GetResult code=DATA_LOSS")));
}

TEST(RpcLog, ClientTextInIdsAndTenantsIsCappedAndEscaped) {
  CapturedLog log;
  RpcLog rpc("GetJob", nullptr);
  rpc.SetTenant(std::string(100, 't'));
  rpc.SetId("job", "job\n\x1b[31m" + std::string(300, 'x'));
  rpc.Finish(absl::NotFoundError("no such job"));
  const std::vector<std::string> lines = log.Lines("rpc=GetJob");
  ASSERT_THAT(lines, SizeIs(1));
  EXPECT_THAT(lines[0], HasSubstr("tenant=" + std::string(64, 't') + "...(100 bytes)"));
  EXPECT_THAT(lines[0], HasSubstr("job=job\\n\\x1b[31m"));
  EXPECT_THAT(lines[0], HasSubstr("...(309 bytes)"));
  EXPECT_THAT(lines[0], Not(HasSubstr("\x1b")));
}

}  // namespace
}  // namespace crirl::service
