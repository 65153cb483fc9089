// The DSDP adapter of the SDP criteria (core/steps/sdp_criteria.h): one
// DSDP solve of TR-opt / ME-opt on the reduced Hessian map, with DSDP's
// process-wide state behind one global lock. Internal to crirl_core (this
// header includes DSDP's C header, a private include directory).
#ifndef CRIRL_CORE_LINALG_DSDP_H_
#define CRIRL_CORE_LINALG_DSDP_H_

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>

#include "absl/status/status.h"
#include "core/base/types.h"

extern "C" {
#include "dsdp5.h"
}

namespace crirl {

// sqrt(2): svec's scaling of the off-diagonal entries.
inline constexpr double kSqrt2 = 1.4142135623730951;
// DSDP's packed symmetric layout (checked against the solver: an entry at
// position i(i+1)/2 + j, i >= j, sets both a_ij and a_ji).
inline int64_t PackedIndex(int64_t i, int64_t j) { return i * (i + 1) / 2 + j; }

// DSDP's stop reason and solution type in words (the summary's termination).
std::string TerminationText(DSDPTerminationReason reason);
std::string SolutionTypeText(DSDPSolutionType type);

// One DSDP solve: its inputs, outputs and the flags shared with the caller.
// DSDP has no callback inside an iteration (one iteration of a few hundred
// weights on a 240 x 240 LMI takes seconds), so the solve runs on a thread of
// its own (RunAbandonable) while the caller polls the cancel. DSDP calls the
// monitor once per iteration: it records the iteration and, once the caller
// has walked away, stops DSDP (DSDP_USER_TERMINATION), so an abandoned solve
// ends at the next iteration and releases the DSDP lock.
struct DsdpRun {
  // Inputs.
  Matrix reduced_map;  // p x r
  int64_t n = 0;       // LMI size
  bool me_opt = false;
  double eps = 0.0;  // scaled epsilon
  double gap_tolerance = 0.0;
  int max_iterations = 1;
  std::function<void()> before_solve;  // test seam (SdpOptions)
  // Shared with the caller while it runs.
  std::atomic<bool> abandoned{false};
  std::atomic<int> iteration{0};
  // Outputs.
  DSDPTerminationReason reason = CONTINUE_ITERATING;
  DSDPSolutionType type = DSDP_PDUNKNOWN;
  int iterations = 0;
  double dd = 0.0, pp = 0.0, penalty = 0.0;
  Vector y;
  double setup_seconds = 0.0, solve_seconds = 0.0;

  // Sets up and solves under the DSDP lock (DSDP keeps process-wide state;
  // the job server runs several workers, so solves are serialised).
  absl::Status Run();
};

}  // namespace crirl

#endif  // CRIRL_CORE_LINALG_DSDP_H_
