#include "core/formats/json_values.h"

#include <cmath>
#include <fstream>

#include "absl/strings/str_cat.h"
#include "core/formats/csv_lexer.h"

namespace crirl::formats {

nlohmann::json VectorToJson(const Vector& v) {
  nlohmann::json out = nlohmann::json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    if (std::isfinite(v(i))) out.push_back(v(i)); else out.push_back(nullptr);
  }
  return out;
}

nlohmann::json MatrixToJson(const Matrix& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (Eigen::Index i = 0; i < m.rows(); ++i) rows.push_back(VectorToJson(m.row(i).transpose()));
  return rows;
}

absl::Status WriteJsonFile(const nlohmann::json& json, const std::string& path) {
  std::ofstream out;
  if (absl::Status st = csv_internal::OpenForWriting(path, &out); !st.ok()) return st;
  out << json.dump(2) << "\n";
  out.close();
  if (out.fail()) return absl::InternalError(absl::StrCat("writing ", path, " failed"));
  return absl::OkStatus();
}

}  // namespace crirl::formats
