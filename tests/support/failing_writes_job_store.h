// Forwards to a real store, but while told to, refuses writes the way a full
// disk does (RESOURCE_EXHAUSTED, nothing written): either only the writes
// that end a job (UpdateJob leaving RUNNING), a given number of times, or
// every job write (UpdateJob and ClaimJob) until told to stop. Reads, lease
// renewals and the lease sweep's listing go through.
#ifndef CRIRL_TESTS_SUPPORT_FAILING_WRITES_JOB_STORE_H_
#define CRIRL_TESTS_SUPPORT_FAILING_WRITES_JOB_STORE_H_

#include <string>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"
#include "tests/support/forwarding_job_store.h"

namespace crirl::testutil {

class FailingWritesJobStore : public ForwardingJobStore {
 public:
  explicit FailingWritesJobStore(jobs::JobStore* base) : ForwardingJobStore(base) {}

  // Refuses the next `n` writes that would move a job out of RUNNING.
  void FailEndWrites(int n) {
    absl::MutexLock lock(&mu_);
    end_failures_ = n;
  }
  // Refuses every job write while `full`.
  void SetFull(bool full) {
    absl::MutexLock lock(&mu_);
    full_ = full;
  }
  // How many writes were refused so far.
  int refused() {
    absl::MutexLock lock(&mu_);
    return refused_;
  }

  absl::StatusOr<v1::Job> UpdateJob(const std::string& job_id,
                                    const jobs::JobUpdate& update) override {
    {
      absl::MutexLock lock(&mu_);
      if (full_) return Refuse();
      if (end_failures_ > 0) {
        absl::StatusOr<v1::Job> current = ForwardingJobStore::GetJob(job_id);
        if (current.ok() && current->state() == v1::JOB_STATE_RUNNING) {
          // A copy of the update applied to a copy of the row: would it end?
          v1::Job probe = *current;
          std::string message = update.message;
          const auto mutate = update.mutate;
          if (mutate(&probe, &message) && probe.state() != v1::JOB_STATE_RUNNING) {
            --end_failures_;
            return Refuse();
          }
        }
      }
    }
    return ForwardingJobStore::UpdateJob(job_id, update);
  }
  absl::StatusOr<std::optional<jobs::ClaimedJob>> ClaimJob(const std::string& owner,
                                                           absl::Duration ttl,
                                                           const std::string& message) override {
    {
      absl::MutexLock lock(&mu_);
      if (full_) return Refuse();
    }
    return ForwardingJobStore::ClaimJob(owner, ttl, message);
  }

 private:
  absl::Status Refuse() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    ++refused_;
    return absl::ResourceExhaustedError(
        "database or disk is full (sqlite code 13, refused by the test store)");
  }

  absl::Mutex mu_;
  int end_failures_ ABSL_GUARDED_BY(mu_) = 0;
  bool full_ ABSL_GUARDED_BY(mu_) = false;
  int refused_ ABSL_GUARDED_BY(mu_) = 0;
};

}  // namespace crirl::testutil

#endif  // CRIRL_TESTS_SUPPORT_FAILING_WRITES_JOB_STORE_H_
