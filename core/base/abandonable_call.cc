#include "core/base/abandonable_call.h"

#include <atomic>
#include <memory>
#include <system_error>
#include <thread>  // the one place in core that starts threads: see the header comment
#include <utility>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"

namespace crirl {
namespace {

std::atomic<int32_t> running_calls{0};

// Owned jointly by the caller and the worker: whichever lets go last frees it.
struct Call {
  std::function<absl::Status()> work;  // touched by the worker only, once started
  absl::Mutex mu;
  bool done ABSL_GUARDED_BY(mu) = false;
  absl::Status status ABSL_GUARDED_BY(mu);
};

}  // namespace

absl::Status RunAbandonable(std::function<absl::Status()> work,
                            const std::function<absl::Status()>& poll,
                            std::chrono::milliseconds poll_interval) {
  if (!poll) return work();
  auto call = std::make_shared<Call>();
  call->work = std::move(work);
  running_calls.fetch_add(1);
  try {
    std::thread([call] {
      absl::Status status = call->work();
      // Free what the call owns before announcing the end, so a caller that
      // abandoned it sees RunningAbandonableCalls() drop only when it is gone.
      call->work = nullptr;
      {
        absl::MutexLock lock(&call->mu);
        call->status = std::move(status);
        call->done = true;
      }
      running_calls.fetch_sub(1);
    }).detach();
  } catch (const std::system_error&) {
    // No thread to be had: run it here (uninterruptible, as before).
    running_calls.fetch_sub(1);
    return call->work();
  }
  const absl::Duration slice = absl::FromChrono(poll_interval);
  while (true) {
    {
      absl::MutexLock lock(&call->mu);
      if (call->mu.AwaitWithTimeout(absl::Condition(&call->done), slice)) return call->status;
    }
    if (absl::Status st = poll(); !st.ok()) return st;
  }
}

int32_t RunningAbandonableCalls() { return running_calls.load(); }

}  // namespace crirl
