// The transport-free job layer: a bounded queue with worker threads running
// CR-IRL jobs from a JobStore. States QUEUED -> RUNNING -> SUCCEEDED /
// FAILED / CANCELLED; progress comes from the core's callback; the first
// error sticks. On start, jobs found RUNNING (a crash or restart) are
// re-queued with attempts + 1.
#ifndef CRIRL_SERVER_JOBS_JOB_MANAGER_H_
#define CRIRL_SERVER_JOBS_JOB_MANAGER_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "crirl/v1/crirl.pb.h"
#include "server/jobs/job_store.h"

namespace crirl::jobs {

struct JobManagerOptions {
  int32_t workers = 2;             // >= 1
  int32_t max_queued_jobs = 1000;  // RESOURCE_EXHAUSTED beyond
  absl::Status Validate() const;
};

class JobManager {
 public:
  // Borrows `store` (must outlive the manager). Re-queues RUNNING jobs and
  // starts the workers.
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
