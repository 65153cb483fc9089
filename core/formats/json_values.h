// Eigen values as JSON and a JSON document written to a file: the one way
// the JSON formats (result, reward model) and the CLI's expert.json do it.
// JSON has no NaN or infinity: non-finite entries are written as null.
#ifndef CRIRL_CORE_FORMATS_JSON_VALUES_H_
#define CRIRL_CORE_FORMATS_JSON_VALUES_H_

#include <string>

#include <nlohmann/json.hpp>

#include "absl/status/status.h"
#include "core/base/types.h"

namespace crirl::formats {

// [v_0, v_1, ...], null for a non-finite entry.
nlohmann::json VectorToJson(const Vector& v);
// [[row 0], [row 1], ...], null for a non-finite entry.
nlohmann::json MatrixToJson(const Matrix& m);

// Writes json.dump(2) and a newline to `path` (replacing it). NotFound if
// the file cannot be opened (with the OS reason), Internal if writing fails.
absl::Status WriteJsonFile(const nlohmann::json& json, const std::string& path);

}  // namespace crirl::formats

#endif  // CRIRL_CORE_FORMATS_JSON_VALUES_H_
