// The one exit-code map of every crirl subcommand (and crirl-eval), and the
// two ways an error is reported (docs/file-formats.md, "Exit codes"):
//   0 success
//   1 other failure (internal error, a cancelled job)
//   2 usage error (CLI11: unknown option, missing required option)
//   3 invalid input: INVALID_ARGUMENT, NOT_FOUND, OUT_OF_RANGE, ALREADY_EXISTS
//     (unreadable file, parse error, bad value; the message names the field)
//   4 FAILED_PRECONDITION: the data admits no selectable reward, or the
//     request does not fit the job's state (the result of an unfinished job)
//   5 UNAVAILABLE / DEADLINE_EXCEEDED: the server is not there or too slow
//   6 RESOURCE_EXHAUSTED: a limit was exceeded (local --max-samples, the
//     server's dataset, queue or memory limits); the message names it
//   7 UNAUTHENTICATED / PERMISSION_DENIED: no or a wrong token (--token,
//     CRIRL_TOKEN) or client certificate
#ifndef CRIRL_CLIENT_CLI_EXIT_CODES_H_
#define CRIRL_CLIENT_CLI_EXIT_CODES_H_

#include <exception>
#include <string>

#include "absl/status/status.h"

namespace crirl::cli {

// 2: a usage error (CLI11's parse errors, and flags that do not go together).
inline constexpr int kUsageExitCode = 2;

int ExitCode(absl::StatusCode code);
inline int ExitCode(const absl::Status& status) { return ExitCode(status.code()); }

// A local error (bad file or flag): "<program>: error: <message>" on stderr.
// `program` is "crirl" or "crirl eval" etc.
int Fail(const absl::Status& status, const std::string& program = "crirl");

// An error answered by (or on the way to) the server: the message prefixed
// with its code, plus a hint for UNAVAILABLE / DEADLINE_EXCEEDED.
int FailRemote(const absl::Status& status, const std::string& server,
               const std::string& program = "crirl");

// The exit code of a job that FAILED with `code`: the job's own error
// decides, as for an in-process `crirl solve` (e.g. 4 when the data admits
// no selectable reward); a transport code of the job is not the server
// being unavailable now, so 0 and 5 become 1.
int FailedJobExitCode(absl::StatusCode code);

// What escaped a command as a C++ exception (std::bad_alloc from a large
// input, a std::exception from a library): "<program>: error: internal
// error: <what>" on stderr, and the exit code of the status it stands for
// (RESOURCE_EXHAUSTED for bad_alloc: 6; INTERNAL otherwise: 1).
int FailException(const std::exception& e, const std::string& program = "crirl");

}  // namespace crirl::cli

#endif  // CRIRL_CLIENT_CLI_EXIT_CODES_H_
