// The transport-free job layer: worker threads running CR-IRL jobs claimed
// from a JobStore, which is the queue (so several replicas can share one
// store). States QUEUED -> RUNNING -> SUCCEEDED / FAILED / CANCELLED;
// progress comes from the core's callback; the first error sticks.
//
// Leases: a worker claims a job under a lease of `lease_ttl`; one lease
// thread renews the leases of this replica's running jobs every
// lease_ttl / 3 (and learns of cancels requested on other replicas), and
// re-queues jobs whose lease expired (their replica died or lost the
// store), so another worker runs them again from the start (attempts + 1).
// Every write of a running job is fenced by its lease: a replica whose lease
// expired abandons its run without writing. On start, jobs found RUNNING
// without a live lease (a crash or restart) are re-queued at once.
#ifndef CRIRL_SERVER_JOBS_JOB_MANAGER_H_
#define CRIRL_SERVER_JOBS_JOB_MANAGER_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "crirl/v1/crirl.pb.h"
#include "absl/time/time.h"
#include "server/jobs/job_metrics.h"
#include "server/jobs/job_store.h"

namespace crirl::jobs {

struct JobManagerOptions {
  int32_t workers = 2;             // >= 1
  int32_t max_queued_jobs = 1000;  // RESOURCE_EXHAUSTED beyond
  // How long a claim lasts without a heartbeat (renewed every ttl / 3).
  absl::Duration lease_ttl = absl::Seconds(10);  // >= 30 ms
  // How often idle workers look for queued jobs (new submissions to this
  // replica wake them at once; those of other replicas are seen by polling).
  absl::Duration poll_interval = absl::Milliseconds(250);  // > 0
  // Names this replica in the store's lease rows ("" = hostname:pid).
  std::string owner;
  // Borrowed, may be null.
  JobMetrics* metrics = nullptr;
  absl::Status Validate() const;
};

class JobManager {
 public:
  // Borrows `store` (must outlive the manager). Re-queues RUNNING jobs
  // without a live lease and starts the workers and the lease thread.
  static absl::StatusOr<std::unique_ptr<JobManager>> Start(JobStore* store,
                                                           const JobManagerOptions& options);
  // Stops accepting jobs, asks running jobs to stop, and joins the workers;
  // interrupted jobs are stored back as QUEUED so a restart resumes them.
  ~JobManager();
  void Shutdown();

  // Validates the spec against the dataset (NotFound for an unknown dataset,
  // InvalidArgument naming the field), applies request_id idempotency, stores
  // the job QUEUED and enqueues it.
  absl::StatusOr<v1::Job> Submit(const v1::JobSpec& spec, const std::string& request_id);
  absl::StatusOr<v1::Job> Get(const std::string& job_id);
  absl::StatusOr<v1::Job> Cancel(const std::string& job_id);
  absl::Status Delete(const std::string& job_id);

  // Calls `on_event` for every stored event after `after_sequence`, then for
  // live events, until the job is finished, `on_event` returns false, or
  // `is_cancelled` returns true (polled). Returns the final status.
  absl::Status Watch(const std::string& job_id, int64_t after_sequence,
                     const std::function<bool(const v1::JobEvent&)>& on_event,
                     const std::function<bool()>& is_cancelled);

 private:
  class Impl;
  explicit JobManager(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace crirl::jobs

#endif  // CRIRL_SERVER_JOBS_JOB_MANAGER_H_
