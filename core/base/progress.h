// Progress reporting and cooperative cancellation for long-running core calls.
#ifndef CRIRL_CORE_BASE_PROGRESS_H_
#define CRIRL_CORE_BASE_PROGRESS_H_

#include <algorithm>
#include <functional>
#include <string>

#include "absl/status/status.h"

namespace crirl {

// One progress report: the phase that is running and how far the whole job is.
struct Progress {
  std::string phase;      // e.g. "bc", "eco_q", "eco_r", "hessian", "select"
  double fraction = 0.0;  // overall completion in [0, 1]
  std::string message;    // short human-readable detail (may be empty)
};

// Called by the core between (and inside long) phases. Returns true to go on,
// false to abort: the core then returns absl::CancelledError as soon as it can.
using ProgressCallback = std::function<bool(const Progress&)>;

// Reports `progress` to `callback` (may be empty); CancelledError if the
// callback asked to stop.
inline absl::Status ReportProgress(const ProgressCallback& callback,
                                   const Progress& progress) {
  if (callback && !callback(progress)) {
    return absl::CancelledError("cancelled during phase '" + progress.phase + "'");
  }
  return absl::OkStatus();
}

// A callback for a sub-phase that reports its own fraction in [0, 1]: the
// fraction is mapped to [lo, hi] of the overall job so it never goes back.
inline ProgressCallback SubProgress(const ProgressCallback& callback, double lo, double hi) {
  if (!callback) return {};
  return [callback, lo, hi](const Progress& p) {
    Progress mapped = p;
    mapped.fraction = lo + (hi - lo) * std::min(1.0, std::max(0.0, p.fraction));
    return callback(mapped);
  };
}

}  // namespace crirl

#endif  // CRIRL_CORE_BASE_PROGRESS_H_
