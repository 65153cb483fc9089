// A blocking call that its caller can walk away from: the one place in the
// core that starts a thread.
//
// Why a thread in the core (STYLE.md keeps threads out of it): some library
// calls cannot be interrupted, in particular UMFPACK's sparse LU of the
// ECO-R projector's transient block (core/steps/eco_r_projector.cc), seconds at
// 1e6 samples, with no callback; likewise the eigendecomposition of the
// Hessian-relevant subspace's Gram matrix (core/steps/hessian_subspace.cc) and
// DSDP's interior-point iterations (core/steps/sdp_criteria.cc). A job must still
// stop within a second of a cancel (STYLE.md habit 13), and the thread inside
// such a call can only return early if it is not the thread that runs the
// call. RunAbandonable
// runs the call on a thread of its own and waits for it in short slices,
// polling the caller's cancel/progress callback between slices (on the
// caller's thread, so the callback needs no locking); when the poll asks to
// stop it returns that status at once and leaves the call to finish alone.
//
// The price of abandoning: the abandoned thread keeps one core busy for the
// rest of the call (nothing can stop it either), and the memory the call owns
// is freed only when the call ends, by that thread. Hence `work` must own
// everything it touches (capture std::shared_ptr or values, never references
// to the caller's stack), and must not call the caller's callbacks.
#ifndef CRIRL_CORE_BASE_ABANDONABLE_CALL_H_
#define CRIRL_CORE_BASE_ABANDONABLE_CALL_H_

#include <chrono>
#include <cstdint>
#include <functional>

#include "absl/status/status.h"

namespace crirl {

// Runs `work` on a new thread and returns its status once it has returned,
// polling `poll` every `poll_interval` while it runs. When `poll` returns an
// error first (e.g. CancelledError from ReportProgress), returns that error
// immediately and abandons the thread (header comment). An empty `poll`, or
// a thread that cannot be started, runs `work` on the calling thread.
absl::Status RunAbandonable(
    std::function<absl::Status()> work, const std::function<absl::Status()>& poll,
    std::chrono::milliseconds poll_interval = std::chrono::milliseconds(20));

// Threads started by RunAbandonable whose `work` has not yet returned and
// been destroyed (with what it owned), abandoned ones included. For tests and
// diagnostics: an abandoned call has freed its memory once this drops.
int32_t RunningAbandonableCalls();

}  // namespace crirl

#endif  // CRIRL_CORE_BASE_ABANDONABLE_CALL_H_
