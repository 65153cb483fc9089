// ThreadExecutor (core/base/thread_executor.h): every task exactly once,
// whatever the thread and task counts; at most `threads` run at once and
// more than one does when several are allowed; <= 1 thread is no executor.
#include "core/base/thread_executor.h"

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <vector>

#include "gtest/gtest.h"

namespace crirl {
namespace {

TEST(ThreadExecutor, OneThreadOrFewerIsNoExecutor) {
  EXPECT_FALSE(static_cast<bool>(ThreadExecutor(1)));
  EXPECT_FALSE(static_cast<bool>(ThreadExecutor(0)));
  EXPECT_FALSE(static_cast<bool>(ThreadExecutor(-3)));
  EXPECT_TRUE(static_cast<bool>(ThreadExecutor(2)));
}

TEST(ThreadExecutor, RunsEveryTaskExactlyOnce) {
  for (int32_t threads : {2, 3, 8}) {
    const TaskExecutor executor = ThreadExecutor(threads);
    for (int32_t tasks : {0, 1, 2, 7, 100}) {
      std::vector<std::atomic<int32_t>> runs(static_cast<size_t>(tasks));
      executor(tasks, [&](int32_t b) { runs[static_cast<size_t>(b)]++; });
      for (int32_t b = 0; b < tasks; ++b) {
        EXPECT_EQ(runs[static_cast<size_t>(b)].load(), 1) << threads << " threads, task " << b;
      }
    }
  }
}

TEST(ThreadExecutor, RunsUpToThreadsTasksAtOnce) {
  // Every task waits until two are inside at once (so a serial executor
  // would never return), then records the concurrency it saw.
  const TaskExecutor executor = ThreadExecutor(2);
  std::atomic<int32_t> inside{0}, most{0}, arrived{0};
  executor(4, [&](int32_t) {
    const int32_t now = ++inside;
    int32_t seen = most.load();
    while (now > seen && !most.compare_exchange_weak(seen, now)) {
    }
    ++arrived;
    while (arrived.load() < 2) {
    }
    --inside;
  });
  EXPECT_EQ(most.load(), 2);
  EXPECT_EQ(arrived.load(), 4);
}

}  // namespace
}  // namespace crirl
