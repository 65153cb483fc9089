// Running independent tasks on several threads, for the bootstrap's
// replicates (core/steps/bootstrap.h): the type the solvers take and the one
// thread-pool implementation that `crirl_server --bootstrap-threads` and
// `crirl solve --bootstrap-threads` both use. The solvers start no threads
// themselves; a caller hands them ThreadExecutor(n) or nothing.
#ifndef CRIRL_CORE_BASE_THREAD_EXECUTOR_H_
#define CRIRL_CORE_BASE_THREAD_EXECUTOR_H_

#include <cstdint>
#include <functional>

namespace crirl {

// Runs task(0), ..., task(num_tasks - 1), each exactly once, in any order and
// possibly concurrently, and returns when every call has returned. Results
// never depend on the order: each task writes its own slot.
using TaskExecutor =
    std::function<void(int32_t num_tasks, const std::function<void(int32_t)>& task)>;

// A TaskExecutor that runs the tasks on `threads` threads (the calling one
// and threads - 1 more, started per call and joined before it returns),
// each task once, tasks taken in index order. threads <= 1: an empty
// executor (the caller runs the tasks in a plain loop).
TaskExecutor ThreadExecutor(int32_t threads);

}  // namespace crirl

#endif  // CRIRL_CORE_BASE_THREAD_EXECUTOR_H_
