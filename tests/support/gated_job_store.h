// Forwards to a real store; while closed, GetDatasetContent (the first store
// call of a job once a worker has marked it RUNNING, made outside the
// manager's lock) blocks, so tests can hold jobs RUNNING and others QUEUED.
#ifndef CRIRL_TESTS_SUPPORT_GATED_JOB_STORE_H_
#define CRIRL_TESTS_SUPPORT_GATED_JOB_STORE_H_

#include <string>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "tests/support/forwarding_job_store.h"

namespace crirl::testutil {

class GatedJobStore : public ForwardingJobStore {
 public:
  explicit GatedJobStore(jobs::JobStore* base) : ForwardingJobStore(base) {}

  void Close() {
    absl::MutexLock lock(&mu_);
    open_ = false;
  }
  void Open() {
    absl::MutexLock lock(&mu_);
    open_ = true;
  }
  // Waits up to `timeout` until `n` workers are blocked at the gate.
  bool AwaitBlocked(int n, absl::Duration timeout) {
    absl::MutexLock lock(&mu_);
    auto enough = [&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return blocked_ >= n; };
    return mu_.AwaitWithTimeout(absl::Condition(&enough), timeout);
  }
  // How many GetDatasetContent calls passed the gate.
  int loads() {
    absl::MutexLock lock(&mu_);
    return loads_;
  }

  absl::StatusOr<v1::store::DatasetContent> GetDatasetContent(const std::string& id) override {
    {
      absl::MutexLock lock(&mu_);
      ++blocked_;
      mu_.Await(absl::Condition(&open_));
      --blocked_;
      ++loads_;
    }
    return ForwardingJobStore::GetDatasetContent(id);
  }

 private:
  absl::Mutex mu_;
  bool open_ ABSL_GUARDED_BY(mu_) = true;
  int blocked_ ABSL_GUARDED_BY(mu_) = 0;
  int loads_ ABSL_GUARDED_BY(mu_) = 0;
};

}  // namespace crirl::testutil

#endif  // CRIRL_TESTS_SUPPORT_GATED_JOB_STORE_H_
