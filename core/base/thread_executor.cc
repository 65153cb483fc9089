#include "core/base/thread_executor.h"

#include <algorithm>
#include <atomic>
#include <thread>
#include <vector>

namespace crirl {

TaskExecutor ThreadExecutor(int32_t threads) {
  if (threads <= 1) return {};
  return [threads](int32_t num_tasks, const std::function<void(int32_t)>& task) {
    std::atomic<int32_t> next{0};
    auto work = [&] {
      for (int32_t b = next++; b < num_tasks; b = next++) task(b);
    };
    std::vector<std::thread> helpers;
    const int32_t extra = std::min(threads, num_tasks) - 1;
    helpers.reserve(static_cast<size_t>(std::max(0, extra)));
    for (int32_t t = 0; t < extra; ++t) helpers.emplace_back(work);
    work();
    for (std::thread& h : helpers) h.join();
  };
}

}  // namespace crirl
