// The CR-IRL run of one job, transport-free: a stored dataset's content and
// the options converted from its spec -> SolveFinite or SolveContinuous
// (core/crirl.h, core/continuous/continuous_crirl.h) -> the result as the
// store keeps it. The job manager (job_manager.h) calls it on a worker
// thread, with the progress callback that carries cancellation.
#ifndef CRIRL_SERVER_JOBS_JOB_SOLVE_H_
#define CRIRL_SERVER_JOBS_JOB_SOLVE_H_

#include <cstdint>
#include <string>

#include "absl/status/statusor.h"
#include "core/base/progress.h"
#include "core/steps/bootstrap.h"
#include "crirl/v1/store.pb.h"
#include "proto/convert/job_spec.h"

namespace crirl::jobs {

// The stored result (whose diagnostics carry the summary JSON, built once).
// `options` were converted from the spec once, at submission or (for a job
// submitted to another replica, or recovered after a restart) just before
// the run. Exceptions (Eigen's bad_alloc on huge data) become statuses
// (RESOURCE_EXHAUSTED, INTERNAL) so that a worker thread never takes the
// process down.
// A bootstrap (options' bootstrap.replicates > 0) runs its replicates on
// `bootstrap_threads` threads (1 = the worker's own thread); results do not
// depend on the count (core/steps/bootstrap.h).
absl::StatusOr<v1::store::StoredResult> SolveJob(const std::string& job_id,
                                                 const v1::store::DatasetContent& content,
                                                 const convert::JobOptions& options,
                                                 const ProgressCallback& progress,
                                                 int32_t bootstrap_threads = 1);

}  // namespace crirl::jobs

#endif  // CRIRL_SERVER_JOBS_JOB_SOLVE_H_
