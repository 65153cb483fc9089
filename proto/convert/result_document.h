// A fetched job's result as the result document `crirl solve --out` writes
// (crirl.finite_result.v1 / crirl.continuous_result.v1, docs/file-formats.md)
// with the job id added: what `crirl result --out` saves and what the web
// view's "result JSON" download serves, built by core/formats' one writer
// of each format.
#ifndef CRIRL_PROTO_CONVERT_RESULT_DOCUMENT_H_
#define CRIRL_PROTO_CONVERT_RESULT_DOCUMENT_H_

#include <string>

#include <nlohmann/json.hpp>

#include "absl/status/statusor.h"
#include "core/base/types.h"
#include "crirl/v1/crirl.pb.h"

namespace crirl::convert {

// `table`: the finite reward table streamed after the header (empty for a
// continuous result). InvalidArgument when the continuous model is
// malformed (ToKnnRewardModel).
absl::StatusOr<nlohmann::json> ResultDocumentJson(const std::string& job_id,
                                                  const v1::ResultHeader& header,
                                                  const Matrix& table);

}  // namespace crirl::convert

#endif  // CRIRL_PROTO_CONVERT_RESULT_DOCUMENT_H_
