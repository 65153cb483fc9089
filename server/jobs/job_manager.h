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
//
// Attempts: a job whose replica died under it max_attempts times ends FAILED
// (ABORTED) when its lease expires instead of looping; a job stopped by a
// shutdown is re-queued without using an attempt.
//
// Tenancy: every call takes the caller's Scope (job_store.h); a job outside
// it is NOT_FOUND. Cancellation and shutdown reach a running job through the
// core's progress callback, which every long loop polls (about every 0.1 s),
// so a cancelled job ends within a second; progress inside a phase becomes
// an event at most every progress_event_interval.
#ifndef CRIRL_SERVER_JOBS_JOB_MANAGER_H_
#define CRIRL_SERVER_JOBS_JOB_MANAGER_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "crirl/v1/crirl.pb.h"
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
  // Starts of a job in all (>= 1): a job whose lease expires (its replica
  // died) after this many attempts ends FAILED (ABORTED) rather than
  // running again.
  int32_t max_attempts = 3;
  // SubmitJob refuses jobs whose estimated memory (job_memory.h) exceeds
  // this, RESOURCE_EXHAUSTED; > 0.
  int64_t max_job_memory_bytes = int64_t{4096} << 20;
  // Least time between two in-phase progress events of one job (>= 0).
  absl::Duration progress_event_interval = absl::Seconds(1);
  // Storing a job's end (its result and SUCCEEDED, or FAILED / CANCELLED)
  // is tried this many times (>= 1), waiting end_write_backoff (> 0), then
  // twice as long each time, while the store fails (a full disk, a
  // PostgreSQL restart). If every try fails the job stays RUNNING and the
  // lease sweep re-queues it once the store takes writes again.
  int32_t end_write_attempts = 5;
  absl::Duration end_write_backoff = absl::Milliseconds(200);
  // SubmitJob refuses specs with more bootstrap replicates than this
  // (INVALID_ARGUMENT naming spec.bootstrap_replicates; >= 0).
  int32_t max_bootstrap_replicates = 200;
  // Threads a job's bootstrap replicates run on (>= 1; the memory estimate
  // counts one solve's working set per thread).
  int32_t bootstrap_threads = 2;
  absl::Status Validate() const;
};

class JobManager {
 public:
  // Borrows `store` (must outlive the manager). Re-queues RUNNING jobs
  // without a live lease and starts the workers and the lease thread.
  static absl::StatusOr<std::unique_ptr<JobManager>> Start(JobStore* store,
                                                           const JobManagerOptions& options);
  ~JobManager();
  // Stops accepting and starting jobs and asks running jobs to stop; returns
  // at once (Shutdown waits). Call when the shutdown begins, so jobs drain
  // while the server finishes its calls.
  void BeginShutdown();
  // BeginShutdown, then waits for running jobs until `deadline`; they are
  // stored back as QUEUED (no attempt used) so a restart resumes them.
  // Returns false if some job had not stopped by the deadline: those are
  // stored back as QUEUED by Shutdown itself and their workers are
  // abandoned (they write nothing more); the caller must then end the
  // process without destroying the manager or the store.
  bool Shutdown(absl::Time deadline = absl::InfiniteFuture());

  // Validates the spec against the dataset in `scope` (NotFound for an
  // unknown dataset, InvalidArgument naming the field, RESOURCE_EXHAUSTED
  // for the memory estimate or a full queue), applies request_id
  // idempotency within scope.tenant(), stores the job QUEUED under
  // scope.tenant() and enqueues it.
  absl::StatusOr<v1::Job> Submit(const Scope& scope, const v1::JobSpec& spec,
                                 const std::string& request_id);
  absl::StatusOr<v1::Job> Get(const Scope& scope, const std::string& job_id);
  absl::StatusOr<v1::Job> Cancel(const Scope& scope, const std::string& job_id);
  absl::Status Delete(const Scope& scope, const std::string& job_id);

  // Calls `on_event` for every stored event after `after_sequence`, then for
  // live events, until the job is finished, `on_event` returns false, or
  // `is_cancelled` returns true (polled). Returns the final status.
  absl::Status Watch(const Scope& scope, const std::string& job_id, int64_t after_sequence,
                     const std::function<bool(const v1::JobEvent&)>& on_event,
                     const std::function<bool()>& is_cancelled);

 private:
  class Impl;
  explicit JobManager(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace crirl::jobs

#endif  // CRIRL_SERVER_JOBS_JOB_MANAGER_H_
