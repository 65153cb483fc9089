// Project-local status helpers: abseil 20220623 (Debian 12) has no
// ABSL_RETURN_IF_ERROR / ASSIGN_OR_RETURN.
#ifndef CRIRL_CORE_BASE_STATUS_MACROS_H_
#define CRIRL_CORE_BASE_STATUS_MACROS_H_

#include "absl/status/status.h"
#include "absl/status/statusor.h"

#define CRIRL_STATUS_CONCAT_INNER_(a, b) a##b
#define CRIRL_STATUS_CONCAT_(a, b) CRIRL_STATUS_CONCAT_INNER_(a, b)

// Returns from the enclosing function if `expr` (an absl::Status) is not OK.
#define CRIRL_RETURN_IF_ERROR(expr)                  \
  do {                                               \
    ::absl::Status crirl_status_ = (expr);           \
    if (!crirl_status_.ok()) return crirl_status_;   \
  } while (false)

// `lhs = value of expr` (an absl::StatusOr<T>), or returns its error.
#define CRIRL_ASSIGN_OR_RETURN(lhs, expr) \
  CRIRL_ASSIGN_OR_RETURN_IMPL_(CRIRL_STATUS_CONCAT_(crirl_statusor_, __LINE__), lhs, expr)
#define CRIRL_ASSIGN_OR_RETURN_IMPL_(tmp, lhs, expr) \
  auto tmp = (expr);                                  \
  if (!tmp.ok()) return std::move(tmp).status();      \
  lhs = std::move(tmp).value()

#endif  // CRIRL_CORE_BASE_STATUS_MACROS_H_
