#include "core/linalg/sparse_lu.h"

#include <string>

#include "absl/strings/str_cat.h"

namespace crirl {
namespace {

std::string LuError(const EigenLu& lu) { return lu.lastErrorMessage(); }

}  // namespace

absl::Status Factorize(const SparseMatrix& m, const char* what, KluLu* lu) {
  if (const int status = lu->Factorize(m); status != 0) {
    return absl::InternalError(absl::StrCat("eco_r projector: sparse LU (KLU) of ", what,
                                            " failed: status ", status,
                                            " (singular or invalid matrix)"));
  }
  return absl::OkStatus();
}

// `m` must outlive `lu` (UMFPACK keeps a reference for its solves).
absl::Status Factorize(const SparseMatrix& m, const char* what, EigenLu* lu) {
  lu->analyzePattern(m);
  lu->factorize(m);
  if (lu->info() != Eigen::Success) {
    return absl::InternalError(absl::StrCat("eco_r projector: sparse LU of ", what,
                                            " failed: ", LuError(*lu)));
  }
  return absl::OkStatus();
}

absl::Status Factorize(const SparseMatrix& m, const char* what, UmfpackLu* lu) {
  if (const int status = lu->Factorize(m); status != UMFPACK_OK) {
    return absl::InternalError(absl::StrCat("eco_r projector: sparse LU of ", what,
                                            " failed: UMFPACK status ", status,
                                            " (singular or invalid matrix)"));
  }
  return absl::OkStatus();
}

}  // namespace crirl
