// RunAbandonable (core/base/abandonable_call.h): the work's own status when it
// ends first; the poll's error at once when the poll fails first, with the
// abandoned work still running at that moment and freeing what it owns when
// it ends. Ordering through flags and futures, no clocks.
#include "core/base/abandonable_call.h"

#include <atomic>
#include <chrono>
#include <future>
#include <memory>
#include <thread>

#include "gtest/gtest.h"
#include "tests/support/status_matchers.h"

namespace crirl {
namespace {

using ::crirl::testutil::StatusIs;

void WaitForNoRunningCalls(int32_t baseline) {
  while (RunningAbandonableCalls() > baseline)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
}

TEST(RunAbandonable, ReturnsTheWorksStatusWhenItEndsFirst) {
  int polls = 0;
  const absl::Status st = RunAbandonable([] { return absl::InternalError("from the work"); },
                                         [&polls] {
                                           ++polls;
                                           return absl::OkStatus();
                                         });
  EXPECT_THAT(st, StatusIs(absl::StatusCode::kInternal));
  EXPECT_EQ(st.message(), "from the work");
}

TEST(RunAbandonable, EmptyPollRunsTheWorkOnTheCallingThread) {
  const std::thread::id caller = std::this_thread::get_id();
  std::thread::id ran_on;
  EXPECT_TRUE(RunAbandonable(
                  [&ran_on] {
                    ran_on = std::this_thread::get_id();
                    return absl::OkStatus();
                  },
                  {})
                  .ok());
  EXPECT_EQ(ran_on, caller);
}

TEST(RunAbandonable, PollErrorReturnsWhileTheWorkRunsAndTheWorkFreesItsInputsWhenItEnds) {
  const int32_t baseline = RunningAbandonableCalls();
  std::promise<void> release;
  std::shared_future<void> released = release.get_future().share();
  std::atomic<bool> started{false}, finished{false};
  auto owned = std::make_shared<int>(7);  // stands for the LU's inputs
  std::weak_ptr<int> watch = owned;
  const absl::Status st = RunAbandonable(
      [owned = std::move(owned), released, &started, &finished] {
        started = true;
        released.wait();  // the "factorisation" ends only when the test says so
        finished = true;
        return *owned == 7 ? absl::OkStatus() : absl::InternalError("lost its input");
      },
      [&started] {
        return started ? absl::CancelledError("cancelled during phase 'eco_r'") : absl::OkStatus();
      });
  EXPECT_THAT(st, StatusIs(absl::StatusCode::kCancelled));
  EXPECT_FALSE(finished);  // returned before the work's own completion
  EXPECT_EQ(RunningAbandonableCalls(), baseline + 1);
  EXPECT_FALSE(watch.expired());  // the abandoned work still owns its input
  release.set_value();
  WaitForNoRunningCalls(baseline);
  EXPECT_TRUE(finished);
  EXPECT_TRUE(watch.expired());  // freed by the work's thread when it ended
}

}  // namespace
}  // namespace crirl
