// Progress reporting and cooperative cancellation for long-running core calls.
#ifndef CRIRL_CORE_PROGRESS_H_
#define CRIRL_CORE_PROGRESS_H_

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

}  // namespace crirl

#endif  // CRIRL_CORE_PROGRESS_H_
