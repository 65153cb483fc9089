#include "client/cli/exit_codes.h"

#include <iostream>
#include <new>
#include <string>

namespace crirl::cli {

int ExitCode(absl::StatusCode code) {
  switch (code) {
    case absl::StatusCode::kOk: return 0;
    case absl::StatusCode::kInvalidArgument:
    case absl::StatusCode::kNotFound:
    case absl::StatusCode::kOutOfRange:
    case absl::StatusCode::kAlreadyExists: return 3;
    case absl::StatusCode::kFailedPrecondition: return 4;
    case absl::StatusCode::kUnavailable:
    case absl::StatusCode::kDeadlineExceeded: return 5;
    case absl::StatusCode::kResourceExhausted: return 6;
    case absl::StatusCode::kUnauthenticated:
    case absl::StatusCode::kPermissionDenied: return 7;
    default: return 1;
  }
}

int Fail(const absl::Status& status, const std::string& program) {
  std::cerr << program << ": error: " << status.message() << "\n";
  return ExitCode(status);
}

int FailRemote(const absl::Status& status, const std::string& server,
               const std::string& program) {
  std::cerr << program << ": error: " << absl::StatusCodeToString(status.code()) << ": "
            << status.message();
  if (status.code() == absl::StatusCode::kUnavailable) {
    std::cerr << " (is crirl_server running at " << server << "? see --server)";
  } else if (status.code() == absl::StatusCode::kDeadlineExceeded) {
    std::cerr << " (raise --timeout, or --wait for watch/run)";
  }
  std::cerr << "\n";
  return ExitCode(status);
}

int FailedJobExitCode(absl::StatusCode code) {
  const int rc = ExitCode(code);
  return rc == 0 || rc == 5 ? 1 : rc;
}

int FailException(const std::exception& e, const std::string& program) {
  const bool memory = dynamic_cast<const std::bad_alloc*>(&e) != nullptr;
  return Fail(memory ? absl::ResourceExhaustedError(
                           "internal error: out of memory (std::bad_alloc); try smaller input")
                     : absl::InternalError(std::string("internal error: ") + e.what()),
              program);
}

}  // namespace crirl::cli
