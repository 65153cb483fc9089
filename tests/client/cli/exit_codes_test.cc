// client/cli/exit_codes: the one exit-code table (docs/file-formats.md).
#include "client/cli/exit_codes.h"

#include <new>
#include <stdexcept>

#include "gtest/gtest.h"

namespace crirl::cli {
namespace {

TEST(ExitCode, TheDocumentedTable) {
  EXPECT_EQ(ExitCode(absl::StatusCode::kOk), 0);
  EXPECT_EQ(ExitCode(absl::StatusCode::kInternal), 1);
  EXPECT_EQ(ExitCode(absl::StatusCode::kCancelled), 1);
  EXPECT_EQ(kUsageExitCode, 2);
  for (absl::StatusCode code :
       {absl::StatusCode::kInvalidArgument, absl::StatusCode::kNotFound,
        absl::StatusCode::kOutOfRange, absl::StatusCode::kAlreadyExists}) {
    EXPECT_EQ(ExitCode(code), 3) << absl::StatusCodeToString(code);
  }
  EXPECT_EQ(ExitCode(absl::StatusCode::kFailedPrecondition), 4);
  EXPECT_EQ(ExitCode(absl::StatusCode::kUnavailable), 5);
  EXPECT_EQ(ExitCode(absl::StatusCode::kDeadlineExceeded), 5);
  EXPECT_EQ(ExitCode(absl::StatusCode::kResourceExhausted), 6);
  EXPECT_EQ(ExitCode(absl::StatusCode::kUnauthenticated), 7);
  EXPECT_EQ(ExitCode(absl::StatusCode::kPermissionDenied), 7);
}

TEST(FailedJobExitCode, TransportCodesOfAJobAreNotTheServerBeingDown) {
  EXPECT_EQ(FailedJobExitCode(absl::StatusCode::kFailedPrecondition), 4);
  EXPECT_EQ(FailedJobExitCode(absl::StatusCode::kUnavailable), 1);
  EXPECT_EQ(FailedJobExitCode(absl::StatusCode::kDeadlineExceeded), 1);
  EXPECT_EQ(FailedJobExitCode(absl::StatusCode::kOk), 1);
}

TEST(FailException, MapsToTheTableAndSaysWhat) {
  testing::internal::CaptureStderr();
  EXPECT_EQ(FailException(std::bad_alloc()), 6);
  EXPECT_EQ(FailException(std::runtime_error("boom")), 1);
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_NE(err.find("crirl: error: internal error: out of memory"), std::string::npos) << err;
  EXPECT_NE(err.find("crirl: error: internal error: boom"), std::string::npos) << err;
}

}  // namespace
}  // namespace crirl::cli
