// The field checks behind the core's and the environments' Validate()
// methods: one wording per rule, INVALID_ARGUMENT naming the field, so a
// caller (or a job's error) reads the same message whichever options it set.
// Each check is written as "ok if in range", so NaN fails it.
#ifndef CRIRL_CORE_BASE_VALIDATE_H_
#define CRIRL_CORE_BASE_VALIDATE_H_

#include <cmath>
#include <cstdint>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/base/types.h"

namespace crirl {

// "<field>: <value> is not positive" unless value > 0.
inline absl::Status CheckPositive(int64_t value, const char* field) {
  if (value > 0) return absl::OkStatus();
  return absl::InvalidArgumentError(absl::StrCat(field, ": ", value, " is not positive"));
}

// "<field>: <value> is below <min>" unless value >= min.
inline absl::Status CheckAtLeast(int64_t value, int64_t min, const char* field) {
  if (value >= min) return absl::OkStatus();
  return absl::InvalidArgumentError(absl::StrCat(field, ": ", value, " is below ", min));
}

// "<field>: <value> is not a positive finite number" unless 0 < value < inf.
inline absl::Status CheckPositiveFinite(double value, const char* field) {
  if (value > 0.0 && std::isfinite(value)) return absl::OkStatus();
  return absl::InvalidArgumentError(
      absl::StrCat(field, ": ", value, " is not a positive finite number"));
}

// "<field>(i, j): <value> is not finite" for the first non-finite entry,
// row by row.
inline absl::Status CheckFiniteEntries(ConstMatrixRef m, const char* field) {
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    for (Eigen::Index j = 0; j < m.cols(); ++j) {
      if (!std::isfinite(m(i, j))) {
        return absl::InvalidArgumentError(
            absl::StrCat(field, "(", i, ", ", j, "): ", m(i, j), " is not finite"));
      }
    }
  }
  return absl::OkStatus();
}

// The continuous options' wording (clients and the CLI tests match it):
// "<field>: <value> must be <rule>" unless `ok`.
template <typename T>
absl::Status CheckOption(bool ok, const char* field, T value, const char* rule) {
  if (ok) return absl::OkStatus();
  return absl::InvalidArgumentError(absl::StrCat(field, ": ", value, " must be ", rule));
}

// Finite and >= 0; NaN is not.
inline bool FiniteNonNegative(double value) { return value >= 0.0 && std::isfinite(value); }

// A discount factor: "<field>: <value> is outside (0, 1]" unless 0 < value <= 1.
inline absl::Status CheckDiscount(double value, const char* field = "gamma") {
  if (value > 0.0 && value <= 1.0) return absl::OkStatus();
  return absl::InvalidArgumentError(absl::StrCat(field, ": ", value, " is outside (0, 1]"));
}

}  // namespace crirl

#endif  // CRIRL_CORE_BASE_VALIDATE_H_
