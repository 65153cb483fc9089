// A bootstrap executor (BootstrapOptions::executor) for the tests that check
// that intervals do not depend on how replicates are scheduled: tasks
// 0 .. n-1 shared by the calling thread and one more, each taking the next
// index as it frees up.
#ifndef CRIRL_TESTS_SUPPORT_TWO_THREAD_EXECUTOR_H_
#define CRIRL_TESTS_SUPPORT_TWO_THREAD_EXECUTOR_H_

#include <atomic>
#include <cstdint>
#include <functional>
#include <thread>

namespace crirl::testutil {

inline void RunOnTwoThreads(int32_t n, const std::function<void(int32_t)>& task) {
  std::atomic<int32_t> next{0};
  auto worker = [&] {
    for (int32_t b = next++; b < n; b = next++) task(b);
  };
  std::thread t(worker);
  worker();
  t.join();
}

}  // namespace crirl::testutil

#endif  // CRIRL_TESTS_SUPPORT_TWO_THREAD_EXECUTOR_H_
