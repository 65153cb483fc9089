// Shared by the conversion files: the InvalidArgument shape every
// validation error has ("<field as the client wrote it>: <what>"), and the
// checks that recur over repeated numeric fields.
#ifndef CRIRL_PROTO_CONVERT_FIELD_ERROR_H_
#define CRIRL_PROTO_CONVERT_FIELD_ERROR_H_

#include <cmath>
#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "core/base/types.h"

namespace crirl::convert {

// InvalidArgument "field: what".
inline absl::Status Invalid(const std::string& field, const std::string& what) {
  return absl::InvalidArgumentError(absl::StrCat(field, ": ", what));
}

// "[lo, hi)".
inline std::string Range(int64_t lo, int64_t hi) {
  return absl::StrCat("[", lo, ", ", hi, ")");
}

// InvalidArgument naming "field[i]" for the first value that is not finite.
template <typename Repeated>
absl::Status CheckFinite(const std::string& field, const Repeated& values) {
  for (int i = 0; i < values.size(); ++i) {
    if (!std::isfinite(values[i])) {
      return Invalid(absl::StrCat(field, "[", i, "]"), absl::StrCat(values[i], " is not finite"));
    }
  }
  return absl::OkStatus();
}

// The values of a repeated double field as a Vector; InvalidArgument naming
// "field[i]" for the first value that is not finite (CheckFinite).
template <typename Repeated>
absl::StatusOr<Vector> FiniteVector(const std::string& field, const Repeated& values) {
  if (absl::Status st = CheckFinite(field, values); !st.ok()) return st;
  Vector out(values.size());
  for (int i = 0; i < values.size(); ++i) out(i) = values[i];
  return out;
}

}  // namespace crirl::convert

#endif  // CRIRL_PROTO_CONVERT_FIELD_ERROR_H_
