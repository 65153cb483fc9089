// One job's run on a worker thread (JobManager::Impl::Run): the core's
// progress callback (cancel, shutdown, a lost lease, progress events), the
// solve, and the fenced write of the job's end, retried while the store
// fails (WriteEnd), so the store and the log always agree on the outcome.
#include <algorithm>
#include <optional>
#include <string>
#include <utility>

#include <spdlog/spdlog.h>

#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "core/base/progress.h"
#include "core/base/status_macros.h"
#include "proto/convert/job_spec.h"
#include "proto/convert/job_state.h"
#include "server/jobs/job_manager_impl.h"
#include "server/jobs/job_solve.h"
#include "server/jobs/safe_log.h"

namespace crirl::jobs {

using internal::DuringPhase;
using internal::Now;
using internal::RequeueInterrupted;
using internal::SetError;

void JobManager::Impl::Run(const ClaimedJob& claimed) {
  const v1::Job& job = claimed.job;
  const std::string& id = job.job_id();
  const Lease lease = claimed.lease;
  std::string phase;
  double progress = 0.0;
  absl::Status store_error;  // the first store failure during the run sticks
  bool cancelled_by_request = false;
  bool interrupted = false;
  bool lost = false;
  absl::Time phase_start = absl::Now();
  absl::Time last_event = absl::Now();
  std::string last_message;

  auto fenced = [&](Mutation mutate, std::string message) {
    JobUpdate update;
    update.mutate = std::move(mutate);
    update.message = std::move(message);
    update.fence = Fence::kLeaseHeld;
    update.lease_token = lease.token;
    return update;
  };

  const ProgressCallback callback = [&](const Progress& p) -> bool {
    {
      absl::MutexLock lock(&mu_);
      const RunState& run = running_[id];
      if (abandoned_) return false;
      if (run.lost) {
        lost = true;
        return false;
      }
      if (run.cancel) {
        cancelled_by_request = true;
        return false;
      }
      if (stopping_) {
        interrupted = true;
        return false;
      }
    }
    const absl::Time now = absl::Now();
    const double fraction = std::max(progress, std::clamp(p.fraction, 0.0, 1.0));
    if (p.phase == phase) {
      // Inner reports poll for cancellation; now and then they also become
      // an event, so watchers see a long phase advance.
      if (now - last_event < options_.progress_event_interval ||
          (fraction == progress && p.message == last_message)) {
        return true;
      }
    } else {
      metrics_->PhaseFinished(phase, absl::ToDoubleSeconds(now - phase_start));
      phase_start = now;
    }
    phase = p.phase;
    progress = fraction;
    last_message = p.message;
    last_event = now;
    absl::StatusOr<v1::Job> updated = Update(id, fenced(
                                                     [&](v1::Job* j, std::string*) {
                                                       j->set_phase(phase);
                                                       j->set_progress(progress);
                                                       return true;
                                                     },
                                                     p.message));
    if (absl::IsFailedPrecondition(updated.status())) {
      lost = true;  // the lease is gone: stop without writing
      return false;
    }
    if (absl::IsUnavailable(updated.status())) {
      // A transient store failure costs one progress event, not the run:
      // the final write (fenced) decides, and if it cannot be made either
      // the lease expires and the job runs again.
      return true;
    }
    if (!updated.ok()) {
      store_error = updated.status();
      return false;
    }
    return true;
  };

  std::optional<convert::JobOptions> planned;
  {
    absl::MutexLock lock(&mu_);
    if (auto it = planned_.find(id); it != planned_.end()) {
      planned = std::move(it->second);
      planned_.erase(it);
    }
  }
  absl::StatusOr<v1::store::StoredResult> result =
      [&]() -> absl::StatusOr<v1::store::StoredResult> {
    CRIRL_ASSIGN_OR_RETURN(const v1::store::DatasetContent content,
                           store_->GetDatasetContent(job.spec().dataset_id()));
    if (!planned.has_value()) {
      CRIRL_ASSIGN_OR_RETURN(planned, convert::ToJobOptions(job.spec(), content.header()));
    }
    return SolveJob(id, content, *planned, callback, options_.bootstrap_threads);
  }();
  metrics_->PhaseFinished(phase, absl::ToDoubleSeconds(absl::Now() - phase_start));
  {
    absl::MutexLock lock(&mu_);
    if (abandoned_) return;  // Shutdown stored the job back already
    if (running_[id].lost) lost = true;
  }
  if (lost) {
    // The lease expired: the job is (or will be) re-run elsewhere, and the
    // fence would refuse any write anyway.
    metrics_->LeaseLost();
    return;
  }

  absl::Status outcome = result.status();
  if (result.ok()) {
    const std::string& summary = result->header().diagnostics().summary_json();
    JobUpdate done = fenced(
        [&](v1::Job* j, std::string*) {
          j->set_state(v1::JOB_STATE_SUCCEEDED);
          j->set_progress(1.0);
          *j->mutable_end_time() = Now();
          return true;
        },
        "succeeded");
    done.summary_json = summary;
    done.result = &*result;  // the result and SUCCEEDED commit together
    outcome = WriteEnd(id, done).status();
    if (outcome.ok()) {
      spdlog::info("job={} state=SUCCEEDED", id);
      metrics_->JobFinished(v1::JOB_STATE_SUCCEEDED);
      return;
    }
    if (absl::IsFailedPrecondition(outcome)) {
      LogLeaseLost(id, "SUCCEEDED", outcome);
      metrics_->LeaseLost();
      return;
    }
    // The result could not be stored: record that instead (a smaller write
    // that a full disk may still take), else the job is re-queued below.
    outcome = absl::Status(outcome.code(),
                           absl::StrCat("the result could not be stored: ", outcome.message()));
  }

  Mutation mutate;
  std::string message;
  v1::JobState final_state = v1::JOB_STATE_FAILED;
  if (absl::IsCancelled(outcome) && cancelled_by_request) {
    message = absl::StrCat("cancelled by request ", DuringPhase(phase));
    final_state = v1::JOB_STATE_CANCELLED;
    mutate = [&](v1::Job* j, std::string*) {
      j->set_state(v1::JOB_STATE_CANCELLED);
      *j->mutable_end_time() = Now();
      SetError(j, absl::CancelledError(message));
      return true;
    };
  } else if (!store_error.ok() && !result.ok()) {
    // The store refused a progress write (a full disk, say): not the job's
    // fault, so it runs again once the store takes writes, as a lost lease
    // would (counted against max_attempts, so a store that never recovers
    // does not loop).
    message = absl::StrCat("re-queued: the store refused a write ", DuringPhase(phase), " (",
                           store_error.message(), ")");
    final_state = v1::JOB_STATE_QUEUED;
    mutate = [&](v1::Job* j, std::string* m) {
      if (j->attempts() >= options_.max_attempts) {
        *m = absl::StrCat("the store refused a write ", DuringPhase(phase), " on attempt ",
                          j->attempts(), " of ", options_.max_attempts, ": ",
                          store_error.message());
        message = *m;
        j->set_state(v1::JOB_STATE_FAILED);
        *j->mutable_end_time() = Now();
        SetError(j, absl::Status(store_error.code(), *m));
        return true;
      }
      j->set_state(v1::JOB_STATE_QUEUED);
      j->set_phase("");
      j->set_progress(0.0);
      j->clear_start_time();
      return true;
    };
  } else if (absl::IsCancelled(outcome) && interrupted) {
    // Not the client's doing: resume on the next start (or on another
    // replica at once).
    message = absl::StrCat("interrupted by shutdown ", DuringPhase(phase),
                           "; re-queued for the next start");
    final_state = v1::JOB_STATE_QUEUED;
    mutate = RequeueInterrupted;
  } else {
    // The core's words name its option paths; the client's are the spec's.
    const absl::Status failure = convert::ForClient(outcome);
    message = std::string(failure.message());
    mutate = [&, failure](v1::Job* j, std::string*) {
      j->set_state(v1::JOB_STATE_FAILED);
      *j->mutable_end_time() = Now();
      SetError(j, failure);
      return true;
    };
  }
  // Logged once the store has the outcome, so the log says what the store
  // holds (the RPC that submitted the job is long gone); texts come from the
  // core, with ids of this server's making.
  const absl::StatusOr<v1::Job> stored = WriteEnd(id, fenced(mutate, message));
  const absl::Status written = stored.status();
  if (stored.ok()) final_state = stored->state();
  const std::string state_name = convert::JobStateName(final_state);
  if (written.ok()) {
    if (final_state == v1::JOB_STATE_FAILED) {
      spdlog::warn("job={} tenant={} state=FAILED code={} {} error=\"{}\"", id,
                   SafeForLog(job.tenant(), 64), absl::StatusCodeToString(outcome.code()),
                   DuringPhase(phase), SafeForLog(message, 1024));
    } else {
      spdlog::info("job={} state={} {}", id, state_name, SafeForLog(message, 1024));
    }
    if (final_state != v1::JOB_STATE_QUEUED) metrics_->JobFinished(final_state);
    return;
  }
  if (absl::IsFailedPrecondition(written)) {
    LogLeaseLost(id, state_name, written);
    metrics_->LeaseLost();
    return;
  }
  // The store refused even this: the job stays RUNNING under a lease that
  // nobody renews from now on, and the lease sweep re-queues it (fenced)
  // once the store takes writes again.
  spdlog::error(
      "job={} tenant={} could not record state={} ({}): {}; it stays RUNNING in the store and "
      "is re-queued when its lease expires and the store accepts writes",
      id, SafeForLog(job.tenant(), 64), state_name, SafeForLog(message, 256),
      SafeForLog(written.message(), 512));
  metrics_->LeaseLost();
}

absl::StatusOr<v1::Job> JobManager::Impl::WriteEnd(const std::string& job_id,
                                                   const JobUpdate& update) {
  absl::Duration backoff = options_.end_write_backoff;
  for (int32_t attempt = 1;; ++attempt) {
    absl::StatusOr<v1::Job> job = Update(job_id, update);
    const absl::Status st = job.status();
    // FAILED_PRECONDITION: the lease is gone (another replica may own the
    // job); NOT_FOUND: the job was deleted. Neither improves with time.
    if (st.ok() || absl::IsFailedPrecondition(st) || absl::IsNotFound(st) ||
        attempt >= options_.end_write_attempts) {
      return job;
    }
    spdlog::warn("job={} storing its end failed (attempt {} of {}): {}; retrying in {}", job_id,
                 attempt, options_.end_write_attempts, SafeForLog(st.message(), 512),
                 absl::FormatDuration(backoff));
    absl::MutexLock lock(&mu_);
    // The lease thread keeps the lease alive meanwhile (the job is still in
    // running_); a shutdown cuts the wait short.
    if (abandoned_ || running_[job_id].lost) return st;
    const absl::Time until = absl::Now() + backoff;
    while (!stopping_ && absl::Now() < until) work_cv_.WaitWithDeadline(&mu_, until);
    if (abandoned_ || running_[job_id].lost) return st;
    backoff *= 2;
  }
}

void JobManager::Impl::LogLeaseLost(const std::string& job_id, const std::string& state,
                                    const absl::Status& status) {
  spdlog::warn("job={} not recorded as {}: its lease was lost ({}); the replica holding the "
               "job now decides its outcome",
               job_id, state, SafeForLog(status.message(), 512));
}

}  // namespace crirl::jobs
