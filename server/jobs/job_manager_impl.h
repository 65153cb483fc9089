// JobManager::Impl, shared by the files of the job manager: job_manager.cc
// (start-up, shutdown, leases, the API) and job_run.cc (one job's run and
// the write of its end). Private to server/jobs: nothing outside includes it.
#ifndef CRIRL_SERVER_JOBS_JOB_MANAGER_IMPL_H_
#define CRIRL_SERVER_JOBS_JOB_MANAGER_IMPL_H_

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "crirl/v1/crirl.pb.h"
#include "proto/convert/job_spec.h"
#include "server/jobs/job_manager.h"
#include "server/jobs/job_metrics.h"
#include "server/jobs/job_store.h"
#include "server/jobs/lease_table.h"

namespace crirl::jobs {
namespace internal {

// The wall clock as a protobuf timestamp.
google::protobuf::Timestamp Now();
// "during phase 'eco_q'", or "before its first phase" when the core had not
// reported one yet.
std::string DuringPhase(const std::string& phase);
// job.error = status (code and message).
void SetError(v1::Job* job, const absl::Status& status);
// A JobUpdate::mutate that puts a job a shutdown interrupted back to QUEUED
// as if it had never started: the attempt is not counted against it.
bool RequeueInterrupted(v1::Job* j, std::string*);
// "host:pid", the owner of this replica's leases by default.
std::string DefaultOwner();

}  // namespace internal

// The store is the queue and the source of truth; every job write is one
// atomic JobStore::UpdateJob (row + event in one transaction), fenced by the
// lease while the job runs. mu_ guards only this replica's bookkeeping
// (running_, stopping_, the event counter that wakes local watchers); store
// calls are made without it except where noted.
class JobManager::Impl {
 public:
  Impl(JobStore* store, const JobManagerOptions& options)
      : store_(store),
        options_(options),
        owner_(options.owner.empty() ? internal::DefaultOwner() : options.owner),
        metrics_(options.metrics != nullptr ? options.metrics : &no_metrics_) {}
  ~Impl() { Shutdown(absl::InfiniteFuture()); }

  absl::Status Recover() { return ExpireLeases(); }
  void StartWorkers();
  void BeginShutdown();
  bool Shutdown(absl::Time deadline);

  // The API (JobManager::Submit ... Watch) works on the state below.
  friend class JobManager;

 private:
  struct RunState {
    Lease lease;
    bool cancel = false;  // requested (here or, via the heartbeat, elsewhere)
    bool lost = false;    // the lease expired and may be someone else's now
  };
  using Mutation = std::function<bool(v1::Job*, std::string*)>;
  // One atomic store update; wakes local watchers when it wrote.
  absl::StatusOr<v1::Job> Update(const std::string& job_id, JobUpdate update);
  void NotifyEvent();
  // Re-queues (or, with a cancel requested, cancels) jobs whose lease expired.
  absl::Status ExpireLeases();
  void RenewLeases();
  void LeaseLoop();
  void WorkerLoop();
  void Run(const ClaimedJob& claimed);
  // The fenced write of a job's end, retried end_write_attempts times with
  // a doubling backoff while the store fails (not when the lease is lost or
  // the job is gone); the last status.
  absl::StatusOr<v1::Job> WriteEnd(const std::string& job_id, const JobUpdate& update);
  void LogLeaseLost(const std::string& job_id, const std::string& state,
                    const absl::Status& status);

  JobStore* const store_;
  const JobManagerOptions options_;
  const std::string owner_;
  JobMetrics no_metrics_;
  JobMetrics* const metrics_;

  absl::Mutex mu_;
  absl::CondVar work_cv_;    // a job was queued here or stopping_
  absl::CondVar events_cv_;  // event_version_ changed or stopping_
  std::map<std::string, RunState> running_ ABSL_GUARDED_BY(mu_);
  // Options converted at Submit, taken by the worker that runs the job if it
  // is one of this replica's (others convert the spec again). Bounded to
  // max_queued_jobs entries, dropping the oldest: those are the likeliest to
  // have been claimed by another replica.
  std::map<std::string, convert::JobOptions> planned_ ABSL_GUARDED_BY(mu_);
  bool stopping_ ABSL_GUARDED_BY(mu_) = false;
  bool lease_stop_ ABSL_GUARDED_BY(mu_) = false;
  // Shutdown's deadline passed with jobs still running: their workers must
  // not write any more (Shutdown stored the jobs back as QUEUED).
  bool abandoned_ ABSL_GUARDED_BY(mu_) = false;
  uint64_t event_version_ ABSL_GUARDED_BY(mu_) = 0;
  // Since when ClaimJob fails (InfinitePast while it works), for the log.
  absl::Time claim_failing_since_ ABSL_GUARDED_BY(mu_) = absl::InfinitePast();
  absl::Time next_claim_error_log_ ABSL_GUARDED_BY(mu_) = absl::InfinitePast();

  absl::Mutex workers_mu_;  // serialises StartWorkers / Shutdown
  std::vector<std::thread> workers_ ABSL_GUARDED_BY(workers_mu_);
  std::thread lease_thread_ ABSL_GUARDED_BY(workers_mu_);
};

}  // namespace crirl::jobs

#endif  // CRIRL_SERVER_JOBS_JOB_MANAGER_IMPL_H_
