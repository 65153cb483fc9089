// What the remote commands print and write: a job and its result's
// diagnostics as text, the progress of an upload or a watch, and a fetched
// result written by the same core/formats writers as `crirl solve --out`.
#ifndef CRIRL_CLIENT_CLI_RESULT_OUTPUT_H_
#define CRIRL_CLIENT_CLI_RESULT_OUTPUT_H_

#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "client/lib/client.h"
#include "core/base/types.h"
#include "crirl/v1/crirl.pb.h"

namespace crirl::cli {

// Bytes as MiB with one decimal ("12.5").
std::string Mib(int64_t bytes);
// A progress bar: "[#######---------]  42%".
std::string Bar(double fraction);

// The result document of a fetched job (the finite or continuous result
// JSON of core/formats), with the job id added.
absl::StatusOr<nlohmann::json> ResultJson(const std::string& job_id, const client::JobResult& r);
// `text` to `path` ("-" = stdout).
absl::Status WriteText(const std::string& path, const std::string& text);
// The reward table CSV to `path` ("-" = stdout); FailedPrecondition for a
// result without one (continuous domain).
absl::Status WriteTable(const Matrix& table, const std::string& path);

// `crirl status`: the job's state, phase, times, attempts and error.
void PrintJob(const v1::Job& job);
// `crirl run`'s summary of a result.
void PrintDiagnostics(const v1::ResultHeader& h, const Matrix& table);

}  // namespace crirl::cli

#endif  // CRIRL_CLIENT_CLI_RESULT_OUTPUT_H_
