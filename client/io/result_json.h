// JSON form of a CR-IRL result (summary + reward over D + optional table),
// the format `crirl solve --out` writes (docs/file-formats.md).
#ifndef CRIRL_CLIENT_IO_RESULT_JSON_H_
#define CRIRL_CLIENT_IO_RESULT_JSON_H_

#include <string>

#include <nlohmann/json.hpp>

#include "absl/status/status.h"
#include "core/crirl.h"

namespace crirl::io {

nlohmann::json SummaryToJson(const CrIrlSummary& summary);
nlohmann::json ResultToJson(const CrIrlResult& result);
// Writes ResultToJson(result) (2-space indent). NotFound if the file cannot
// be created.
absl::Status WriteResultJson(const CrIrlResult& result, const std::string& path);

}  // namespace crirl::io

#endif  // CRIRL_CLIENT_IO_RESULT_JSON_H_
