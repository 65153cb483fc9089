// SolveContinuous for the tests that read the reduced path's projector
// summary: one StatusOr, so that a test checks it once before reading
// summary.projector.
#ifndef CRIRL_TESTS_SUPPORT_CONTINUOUS_SOLVE_H_
#define CRIRL_TESTS_SUPPORT_CONTINUOUS_SOLVE_H_

#include <utility>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/base/status_macros.h"
#include "core/continuous/continuous_crirl.h"

namespace crirl::testutil {

// SolveContinuous(data, options); FAILED_PRECONDITION where the solve
// succeeded without a projector summary (it did not take the reduced path).
inline absl::StatusOr<ContinuousCrIrlResult> SolveContinuousWithProjector(
    const ContinuousDataset& data, const ContinuousCrIrlOptions& options) {
  CRIRL_ASSIGN_OR_RETURN(ContinuousCrIrlResult result, SolveContinuous(data, options));
  if (!result.summary.projector.has_value()) {
    return absl::FailedPreconditionError("the solve reported no projector (not the reduced path)");
  }
  return result;
}

}  // namespace crirl::testutil

#endif  // CRIRL_TESTS_SUPPORT_CONTINUOUS_SOLVE_H_
