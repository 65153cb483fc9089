// Holds a call that runs on an abandonable thread (core/base/abandonable_call.h)
// at its test seam until the test lets go, so that a test can cancel while
// the call is known to be running, check that the caller returned first, and
// then wait for the abandoned thread to finish and free what it owns.
#ifndef CRIRL_TESTS_SUPPORT_HELD_CALL_H_
#define CRIRL_TESTS_SUPPORT_HELD_CALL_H_

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <future>
#include <thread>

#include "core/base/abandonable_call.h"

namespace crirl::testutil {

class HeldCall {
 public:
  HeldCall() : baseline_(RunningAbandonableCalls()), released_(release_.get_future().share()) {}
  HeldCall(const HeldCall&) = delete;
  HeldCall& operator=(const HeldCall&) = delete;
  ~HeldCall() { ReleaseAndWait(); }

  // The seam's hook: records that the call started and blocks it until
  // ReleaseAndWait().
  std::function<void()> Hook() {
    return [this] {
      started_ = true;
      released_.wait();
      returned_ = true;
    };
  }
  bool started() const { return started_.load(); }
  bool returned() const { return returned_.load(); }
  // Abandonable calls started since construction that have not yet ended.
  int32_t running() const { return RunningAbandonableCalls() - baseline_; }
  // Lets the held call go on and waits until every abandonable call started
  // since construction has ended (and freed what it owned).
  void ReleaseAndWait() {
    if (!released_once_) {
      released_once_ = true;
      release_.set_value();
    }
    while (running() > 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }

 private:
  const int32_t baseline_;
  std::promise<void> release_;
  std::shared_future<void> released_;
  bool released_once_ = false;
  std::atomic<bool> started_{false}, returned_{false};
};

}  // namespace crirl::testutil

#endif  // CRIRL_TESTS_SUPPORT_HELD_CALL_H_
