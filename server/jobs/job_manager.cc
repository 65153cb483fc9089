// Over 500 lines by choice: the job state machine (submit, claim, run,
// cancel, recover, watch) shares one mutex and one event log, and every
// transition must be read next to the others to see that a job's row and
// its events change together; splitting it would expose the lock.
#include "server/jobs/job_manager.h"

#include <algorithm>
#include <cstdint>
#include <deque>
#include <exception>
#include <map>
#include <new>
#include <optional>
#include <random>
#include <string>
#include <thread>
#include <utility>
#include <variant>
#include <vector>

#include <spdlog/spdlog.h>

#include "absl/base/const_init.h"
#include "absl/base/thread_annotations.h"
#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "core/continuous_crirl.h"
#include "core/crirl.h"
#include "core/progress.h"
#include "core/status_macros.h"
#include "proto/convert/content_id.h"
#include "proto/convert/dataset.h"
#include "proto/convert/job_spec.h"
#include "proto/convert/stored_result.h"
#include "server/jobs/job_memory.h"
#include "server/jobs/safe_log.h"

namespace crirl::jobs {
namespace {

// How often a waiting Watch polls its is_cancelled callback.
constexpr absl::Duration kWatchPollInterval = absl::Milliseconds(100);
// Page size when scanning the store at start-up.
constexpr int32_t kRecoveryPageSize = 500;

google::protobuf::Timestamp Now() {
  const int64_t ns = absl::ToUnixNanos(absl::Now());
  google::protobuf::Timestamp t;
  t.set_seconds(ns / 1000000000);
  t.set_nanos(static_cast<int32_t>(ns % 1000000000));
  return t;
}

bool IsFinished(v1::JobState state) {
  return state == v1::JOB_STATE_SUCCEEDED || state == v1::JOB_STATE_FAILED ||
         state == v1::JOB_STATE_CANCELLED;
}

// "job-" + 16 hex digits: 44 bits of Unix milliseconds, then 20 random bits,
// kept strictly increasing within the process. Fixed width, so the store's
// id order (ListJobs) is creation order, also across restarts as long as
// the clock does not go back by more than the time between them.
std::string NewJobId() {
  ABSL_CONST_INIT static absl::Mutex mu(absl::kConstInit);
  static uint64_t last = 0;                 // guarded by mu
  static std::mt19937_64* rng = nullptr;    // guarded by mu
  absl::MutexLock lock(&mu);
  if (rng == nullptr) rng = new std::mt19937_64(std::random_device{}());
  const uint64_t ms = static_cast<uint64_t>(absl::ToUnixMillis(absl::Now()));
  uint64_t value = ((ms & ((uint64_t{1} << 44) - 1)) << 20) | ((*rng)() & 0xfffff);
  if (value <= last) value = last + 1;
  last = value;
  static constexpr char kHex[] = "0123456789abcdef";
  std::string id = "job-";
  for (int shift = 60; shift >= 0; shift -= 4) id.push_back(kHex[(value >> shift) & 0xf]);
  return id;
}

// "during phase 'eco_q'", or "before its first phase" when the core had not
// reported one yet.
std::string DuringPhase(const std::string& phase) {
  return phase.empty() ? "before its first phase" : absl::StrCat("during phase '", phase, "'");
}

void SetError(v1::Job* job, const absl::Status& status) {
  job->mutable_error()->set_code(static_cast<int32_t>(status.code()));
  job->mutable_error()->set_message(std::string(status.message()));
}

// The CR-IRL run of one job: content -> core types -> SolveFinite or
// SolveContinuous -> stored result (whose diagnostics carry the summary
// JSON, built once). `options` were converted from the spec once, at
// submission or (for a job recovered after a restart) just before the run.
// Exceptions (Eigen's bad_alloc on huge data) become statuses so that a
// worker thread never takes the process down.
absl::StatusOr<v1::store::StoredResult> Solve(const std::string& job_id,
                                              const v1::store::DatasetContent& content,
                                              const convert::JobOptions& options,
                                              const ProgressCallback& progress) {
  try {
    if (const auto* continuous = std::get_if<ContinuousCrIrlOptions>(&options)) {
      CRIRL_ASSIGN_OR_RETURN(ContinuousDataset dataset, convert::ToContinuousDataset(content));
      CRIRL_ASSIGN_OR_RETURN(ContinuousCrIrlResult result,
                             SolveContinuous(dataset, *continuous, progress));
      return convert::ToStoredResult(job_id, result);
    }
    CRIRL_ASSIGN_OR_RETURN(FiniteDataset dataset, convert::ToFiniteDataset(content));
    const Matrix features = convert::StateFeatures(content.header().finite());
    CRIRL_ASSIGN_OR_RETURN(CrIrlResult result,
                           SolveFinite(dataset, features.size() > 0 ? &features : nullptr,
                                       std::get<CrIrlOptions>(options), progress));
    return convert::ToStoredResult(job_id, result);
  } catch (const std::bad_alloc&) {
    return absl::ResourceExhaustedError("out of memory while running CR-IRL");
  } catch (const std::exception& e) {
    return absl::InternalError(absl::StrCat("CR-IRL failed: ", e.what()));
  }
}

}  // namespace

absl::Status JobManagerOptions::Validate() const {
  if (workers < 1) {
    return absl::InvalidArgumentError(absl::StrCat("workers: ", workers, " must be >= 1"));
  }
  if (max_queued_jobs < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("max_queued_jobs: ", max_queued_jobs, " must be >= 1"));
  }
  if (max_attempts < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("max_attempts: ", max_attempts, " must be >= 1"));
  }
  if (max_job_memory_bytes <= 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("max_job_memory_bytes: ", max_job_memory_bytes, " must be > 0"));
  }
  if (progress_event_interval < absl::ZeroDuration()) {
    return absl::InvalidArgumentError("progress_event_interval: must be >= 0");
  }
  return absl::OkStatus();
}

// All job-row read-modify-writes and event appends happen under mu_, so a
// job's row and its event log change together and sequence numbers never
// race; Watch reads the row and the events under the same lock, so a job
// seen finished has its final event stored. The store calls under mu_ are
// single small SQLite transactions; the CR-IRL work runs outside it.
class JobManager::Impl {
 public:
  Impl(JobStore* store, const JobManagerOptions& options) : store_(store), options_(options) {}
  ~Impl() { Shutdown(absl::InfiniteFuture()); }

  absl::Status Recover();
  void StartWorkers();
  void BeginShutdown();
  bool Shutdown(absl::Time deadline);

  absl::StatusOr<v1::Job> Submit(const Scope& scope, const v1::JobSpec& spec,
                                 const std::string& request_id);
  absl::StatusOr<v1::Job> Get(const Scope& scope, const std::string& job_id);
  absl::StatusOr<v1::Job> Cancel(const Scope& scope, const std::string& job_id);
  absl::Status Delete(const Scope& scope, const std::string& job_id);
  absl::Status Watch(const Scope& scope, const std::string& job_id, int64_t after_sequence,
                     const std::function<bool(const v1::JobEvent&)>& on_event,
                     const std::function<bool()>& is_cancelled);

 private:
  struct RunState {
    bool cancel = false;
  };
  // Applies `mutate` to the stored job; when it returns true, stores the job
  // and appends an event with its state, phase and progress.
  using Mutation = std::function<bool(v1::Job*)>;
  absl::StatusOr<v1::Job> UpdateLocked(const std::string& job_id, const Mutation& mutate,
                                       const std::string& message,
                                       const std::string& summary_json = "")
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  absl::Status AppendEventLocked(const v1::Job& job, const std::string& message,
                                 const std::string& summary_json)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void WorkerLoop();
  void Run(const v1::Job& job);

  JobStore* const store_;
  const JobManagerOptions options_;

  absl::Mutex mu_;
  absl::CondVar work_cv_;    // queue_ grew or stopping_
  absl::CondVar events_cv_;  // event_version_ changed or stopping_
  std::deque<std::string> queue_ ABSL_GUARDED_BY(mu_);
  std::map<std::string, RunState> running_ ABSL_GUARDED_BY(mu_);
  // Options converted at Submit, taken by the worker that runs the job.
  std::map<std::string, convert::JobOptions> planned_ ABSL_GUARDED_BY(mu_);
  // The last event sequence of each job this process appended to (read from
  // the store once per job, the first time).
  std::map<std::string, int64_t> last_sequence_ ABSL_GUARDED_BY(mu_);
  bool stopping_ ABSL_GUARDED_BY(mu_) = false;
  // Shutdown's deadline passed with jobs still running: their workers must
  // not write any more (Shutdown stored the jobs back as QUEUED).
  bool abandoned_ ABSL_GUARDED_BY(mu_) = false;
  uint64_t event_version_ ABSL_GUARDED_BY(mu_) = 0;

  absl::Mutex workers_mu_;  // serialises StartWorkers / Shutdown
  std::vector<std::thread> workers_ ABSL_GUARDED_BY(workers_mu_);
};

absl::StatusOr<v1::Job> JobManager::Impl::UpdateLocked(const std::string& job_id,
                                                       const Mutation& mutate,
                                                       const std::string& message,
                                                       const std::string& summary_json) {
  CRIRL_ASSIGN_OR_RETURN(v1::Job job, store_->GetJob(job_id));
  if (!mutate(&job)) return job;
  CRIRL_RETURN_IF_ERROR(store_->PutJob(job));
  CRIRL_RETURN_IF_ERROR(AppendEventLocked(job, message, summary_json));
  return job;
}

absl::Status JobManager::Impl::AppendEventLocked(const v1::Job& job, const std::string& message,
                                                 const std::string& summary_json) {
  auto last = last_sequence_.find(job.job_id());
  if (last == last_sequence_.end()) {
    CRIRL_ASSIGN_OR_RETURN(const std::vector<v1::JobEvent> events,
                           store_->ListEvents(job.job_id(), 0));
    last = last_sequence_.emplace(job.job_id(), events.empty() ? 0 : events.back().sequence())
               .first;
  }
  v1::JobEvent event;
  event.set_job_id(job.job_id());
  event.set_sequence(last->second + 1);
  *event.mutable_time() = Now();
  event.set_state(job.state());
  event.set_phase(job.phase());
  event.set_progress(job.progress());
  event.set_message(message);
  event.set_summary_json(summary_json);
  CRIRL_RETURN_IF_ERROR(store_->AppendEvent(event));
  if (IsFinished(job.state())) {
    last_sequence_.erase(last);  // rarely appended to again: read back if it is
  } else {
    last->second = event.sequence();
  }
  ++event_version_;
  events_cv_.SignalAll();
  return absl::OkStatus();
}

// ------------------------------------------------------------ lifecycle

absl::Status JobManager::Impl::Recover() {
  absl::MutexLock lock(&mu_);
  std::vector<v1::Job> pending;
  for (v1::JobState state : {v1::JOB_STATE_RUNNING, v1::JOB_STATE_QUEUED}) {
    std::string after;
    while (true) {
      CRIRL_ASSIGN_OR_RETURN(std::vector<v1::Job> page,
                             store_->ListJobs(Scope::All(), state, "", after, kRecoveryPageSize));
      if (page.empty()) break;
      after = page.back().job_id();
      for (v1::Job& job : page) pending.push_back(std::move(job));
      if (static_cast<int32_t>(page.size()) < kRecoveryPageSize) break;
    }
  }
  // Ids are time-ordered: this is creation order.
  std::sort(pending.begin(), pending.end(),
            [](const v1::Job& a, const v1::Job& b) { return a.job_id() < b.job_id(); });
  for (const v1::Job& job : pending) {
    if (job.state() == v1::JOB_STATE_RUNNING) {
      if (job.attempts() >= options_.max_attempts) {
        // The process died under every start of this job (out of memory,
        // a crash in a library): running it again would only repeat that.
        const std::string message = absl::StrCat(
            "the server process ended while running this job ", job.attempts(),
            " time(s) (last ", DuringPhase(job.phase()), "); not retried (--max_attempts = ",
            options_.max_attempts, "). The job may need more memory than the server has");
        CRIRL_RETURN_IF_ERROR(UpdateLocked(
                                  job.job_id(),
                                  [&](v1::Job* j) {
                                    j->set_state(v1::JOB_STATE_FAILED);
                                    *j->mutable_end_time() = Now();
                                    SetError(j, absl::AbortedError(message));
                                    return true;
                                  },
                                  message)
                                  .status());
        continue;
      }
      if (job.cancel_requested()) {
        // The cancel was acknowledged before the crash: honour it rather
        // than run the job again.
        CRIRL_RETURN_IF_ERROR(
            UpdateLocked(
                job.job_id(),
                [](v1::Job* j) {
                  j->set_state(v1::JOB_STATE_CANCELLED);
                  *j->mutable_end_time() = Now();
                  SetError(j, absl::CancelledError(
                                  "cancelled by request (the server restarted before the job "
                                  "stopped)"));
                  return true;
                },
                "cancelled: the server restarted before the job stopped")
                .status());
        continue;
      }
      const std::string message =
          absl::StrCat("re-queued after a restart (attempt ", job.attempts(),
                       " was interrupted ", DuringPhase(job.phase()), ")");
      CRIRL_RETURN_IF_ERROR(UpdateLocked(
                                job.job_id(),
                                [](v1::Job* j) {
                                  j->set_state(v1::JOB_STATE_QUEUED);
                                  j->set_phase("");
                                  j->set_progress(0.0);
                                  j->clear_start_time();
                                  return true;
                                },
                                message)
                                .status());
    }
    // Recovered jobs were accepted before: they are queued even beyond
    // max_queued_jobs (new submissions are refused until the queue drains).
    queue_.push_back(job.job_id());
  }
  return absl::OkStatus();
}

void JobManager::Impl::StartWorkers() {
  absl::MutexLock lock(&workers_mu_);
  for (int32_t i = 0; i < options_.workers; ++i) workers_.emplace_back([this] { WorkerLoop(); });
}

void JobManager::Impl::BeginShutdown() {
  absl::MutexLock lock(&mu_);
  stopping_ = true;
  work_cv_.SignalAll();
  events_cv_.SignalAll();
}

bool JobManager::Impl::Shutdown(absl::Time deadline) {
  absl::MutexLock workers_lock(&workers_mu_);
  BeginShutdown();
  // Running jobs stop at their next progress poll (the callback sees
  // stopping_) and are stored back as QUEUED by their worker.
  {
    absl::MutexLock lock(&mu_);
    if (abandoned_) return false;
    const absl::Condition idle(
        +[](std::map<std::string, RunState>* running) { return running->empty(); }, &running_);
    if (!mu_.AwaitWithDeadline(idle, deadline)) {
      for (const auto& [id, state] : running_) {
        (void)UpdateLocked(
            id,
            [](v1::Job* j) {
              j->set_state(v1::JOB_STATE_QUEUED);
              j->set_phase("");
              j->set_progress(0.0);
              j->clear_start_time();
              j->set_attempts(std::max(0, j->attempts() - 1));
              return true;
            },
            "interrupted by shutdown (it did not stop within the grace period); re-queued for "
            "the next start");
      }
      abandoned_ = true;
      for (std::thread& t : workers_) t.detach();
      workers_.clear();
      return false;
    }
  }
  for (std::thread& t : workers_) t.join();
  workers_.clear();
  return true;
}

void JobManager::Impl::WorkerLoop() {
  while (true) {
    v1::Job job;
    {
      absl::MutexLock lock(&mu_);
      while (!stopping_ && queue_.empty()) work_cv_.Wait(&mu_);
      if (stopping_) return;
      const std::string id = queue_.front();
      queue_.pop_front();
      // Popping and marking RUNNING under one lock: a job is QUEUED in the
      // store exactly while it is in queue_, so Cancel never misses it.
      int32_t attempt = 0;
      absl::StatusOr<v1::Job> started = UpdateLocked(
          id,
          [&](v1::Job* j) {
            if (j->state() != v1::JOB_STATE_QUEUED) return false;
            j->set_state(v1::JOB_STATE_RUNNING);
            *j->mutable_start_time() = Now();
            j->set_attempts(j->attempts() + 1);
            attempt = j->attempts();
            return true;
          },
          "started");
      if (!started.ok() || started->state() != v1::JOB_STATE_RUNNING || attempt == 0) {
        if (started.ok() || absl::IsNotFound(started.status())) continue;  // gone or not queued
        // The store refused the transition: record the failure if it can.
        (void)UpdateLocked(
            id,
            [&](v1::Job* j) {
              j->set_state(v1::JOB_STATE_FAILED);
              *j->mutable_end_time() = Now();
              SetError(j, started.status());
              return true;
            },
            std::string(started.status().message()));
        continue;
      }
      running_[id] = RunState{};
      job = *std::move(started);
    }
    Run(job);
  }
}

void JobManager::Impl::Run(const v1::Job& job) {
  const std::string& id = job.job_id();
  std::string phase;
  double progress = 0.0;
  absl::Status store_error;  // the first store failure during the run sticks
  bool cancelled_by_request = false;
  bool interrupted = false;
  absl::Time last_event = absl::Now();
  std::string last_message;

  const ProgressCallback callback = [&](const Progress& p) -> bool {
    absl::MutexLock lock(&mu_);
    if (abandoned_) return false;
    if (running_[id].cancel) {
      cancelled_by_request = true;
      return false;
    }
    if (stopping_) {
      interrupted = true;
      return false;
    }
    const double fraction = std::max(progress, std::clamp(p.fraction, 0.0, 1.0));
    if (p.phase == phase) {
      // Inner reports poll for cancellation; now and then they also become
      // an event, so watchers see a long phase advance.
      const absl::Time now = absl::Now();
      if (now - last_event < options_.progress_event_interval ||
          (fraction == progress && p.message == last_message)) {
        return true;
      }
    }
    phase = p.phase;
    progress = fraction;
    last_message = p.message;
    last_event = absl::Now();
    absl::StatusOr<v1::Job> updated = UpdateLocked(
        id,
        [&](v1::Job* j) {
          j->set_phase(phase);
          j->set_progress(progress);
          return true;
        },
        p.message);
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
  absl::StatusOr<v1::store::StoredResult> result = [&]() -> absl::StatusOr<v1::store::StoredResult> {
    CRIRL_ASSIGN_OR_RETURN(const v1::store::DatasetContent content,
                           store_->GetDatasetContent(job.spec().dataset_id()));
    if (!planned.has_value()) {
      CRIRL_ASSIGN_OR_RETURN(planned, convert::ToJobOptions(job.spec(), content.header()));
    }
    return Solve(id, content, *planned, callback);
  }();

  absl::MutexLock lock(&mu_);
  running_.erase(id);
  if (abandoned_) return;  // Shutdown stored the job back already
  absl::Status outcome = result.status();
  if (result.ok()) {
    outcome = store_->PutResult(id, *result);
    if (outcome.ok()) {
      const std::string& summary = result->header().diagnostics().summary_json();
      outcome = UpdateLocked(
                    id,
                    [&](v1::Job* j) {
                      j->set_state(v1::JOB_STATE_SUCCEEDED);
                      j->set_progress(1.0);
                      *j->mutable_end_time() = Now();
                      return true;
                    },
                    "succeeded", summary)
                    .status();
      if (outcome.ok()) return;
    }
  } else if (!store_error.ok()) {
    outcome = store_error;
  }

  Mutation mutate;
  std::string message;
  if (absl::IsCancelled(outcome) && cancelled_by_request) {
    message = absl::StrCat("cancelled by request ", DuringPhase(phase));
    mutate = [&](v1::Job* j) {
      j->set_state(v1::JOB_STATE_CANCELLED);
      *j->mutable_end_time() = Now();
      SetError(j, absl::CancelledError(message));
      return true;
    };
  } else if (absl::IsCancelled(outcome) && interrupted) {
    // Not the client's doing: resume on the next start.
    message = absl::StrCat("interrupted by shutdown ", DuringPhase(phase),
                           "; re-queued for the next start");
    mutate = [](v1::Job* j) {
      j->set_state(v1::JOB_STATE_QUEUED);
      j->set_phase("");
      j->set_progress(0.0);
      j->clear_start_time();
      j->set_attempts(std::max(0, j->attempts() - 1));  // not the job's fault
      return true;
    };
  } else {
    message = std::string(outcome.message());
    mutate = [&](v1::Job* j) {
      j->set_state(v1::JOB_STATE_FAILED);
      *j->mutable_end_time() = Now();
      SetError(j, outcome);
      return true;
    };
  }
  // Failures are logged here once (the RPC that submitted the job is long
  // gone); their text comes from the core, with ids of this server's making.
  if (!absl::IsCancelled(outcome)) {
    spdlog::warn("job={} tenant={} state=FAILED code={} {} error=\"{}\"", id,
                 SafeForLog(job.tenant(), 64), absl::StatusCodeToString(outcome.code()),
                 DuringPhase(phase), SafeForLog(message, 1024));
  } else {
    spdlog::info("job={} {}", id, SafeForLog(message, 1024));
  }
  // If even this write fails the job stays RUNNING in the store, and the
  // next start re-queues it.
  (void)UpdateLocked(id, mutate, message);
}

// ------------------------------------------------------------ API

absl::StatusOr<v1::Job> JobManager::Impl::Submit(const Scope& scope, const v1::JobSpec& spec,
                                                 const std::string& request_id) {
  absl::MutexLock lock(&mu_);
  if (stopping_) return absl::UnavailableError("the job manager is shutting down");
  if (request_id.size() > 128) {
    return absl::InvalidArgumentError(
        absl::StrCat("request_id: ", request_id.size(), " characters, at most 128"));
  }
  if (!request_id.empty()) {
    CRIRL_ASSIGN_OR_RETURN(const std::optional<v1::Job> existing,
                           store_->FindJobByRequestId(scope.tenant(), request_id));
    if (existing.has_value()) {
      if (convert::SerializeDeterministic(existing->spec()) ==
          convert::SerializeDeterministic(spec)) {
        return *existing;
      }
      return absl::AlreadyExistsError(absl::StrCat("request_id '", request_id,
                                                   "' was already used for job '",
                                                   existing->job_id(), "' with another spec"));
    }
  }
  if (spec.dataset_id().empty()) {
    return absl::InvalidArgumentError("spec.dataset_id: is required");
  }
  absl::StatusOr<v1::DatasetInfo> info = store_->GetDatasetInfo(scope, spec.dataset_id());
  if (absl::IsNotFound(info.status())) {
    return absl::NotFoundError(
        absl::StrCat("spec.dataset_id: dataset '", spec.dataset_id(), "' not found"));
  }
  CRIRL_RETURN_IF_ERROR(info.status());
  // Before the spec is converted: the conversion itself allocates (the
  // action_dim^2 covariance), and nothing large may happen on this thread.
  CRIRL_RETURN_IF_ERROR(
      CheckJobMemory(EstimateJobMemory(*info, spec), options_.max_job_memory_bytes));
  CRIRL_ASSIGN_OR_RETURN(convert::JobOptions options,
                         convert::ToJobOptions(spec, info->header()));
  if (static_cast<int64_t>(queue_.size()) >= options_.max_queued_jobs) {
    return absl::ResourceExhaustedError(absl::StrCat("queue is full (", queue_.size(),
                                                     " queued jobs, limit ",
                                                     options_.max_queued_jobs, ")"));
  }
  v1::Job job;
  job.set_job_id(NewJobId());
  job.set_tenant(scope.tenant());
  job.set_request_id(request_id);
  *job.mutable_spec() = spec;
  job.set_state(v1::JOB_STATE_QUEUED);
  *job.mutable_create_time() = Now();
  CRIRL_RETURN_IF_ERROR(store_->PutJob(job));
  if (absl::Status st = AppendEventLocked(job, "queued", ""); !st.ok()) {
    (void)store_->DeleteJob(job.job_id());  // all or nothing
    return st;
  }
  planned_.emplace(job.job_id(), std::move(options));
  queue_.push_back(job.job_id());
  work_cv_.Signal();
  return job;
}

// The stored job if `scope` admits it; otherwise NOT_FOUND, worded as for a
// job that does not exist.
static absl::StatusOr<v1::Job> GetScoped(JobStore* store, const Scope& scope, const std::string& id) {
  absl::StatusOr<v1::Job> job = store->GetJob(id);
  if (job.ok() && !scope.Admits(job->tenant())) {
    return absl::NotFoundError(absl::StrCat("job '", id, "' not found"));
  }
  return job;
}

absl::StatusOr<v1::Job> JobManager::Impl::Get(const Scope& scope, const std::string& job_id) {
  return GetScoped(store_, scope, job_id);
}

absl::StatusOr<v1::Job> JobManager::Impl::Cancel(const Scope& scope, const std::string& job_id) {
  absl::MutexLock lock(&mu_);
  CRIRL_ASSIGN_OR_RETURN(const v1::Job job, GetScoped(store_, scope, job_id));
  if (IsFinished(job.state())) return job;
  auto running = running_.find(job_id);
  if (job.state() == v1::JOB_STATE_RUNNING && running != running_.end()) {
    // Cooperative: the worker stops at the next progress report.
    running->second.cancel = true;
    if (job.cancel_requested()) return job;
    return UpdateLocked(
        job_id,
        [](v1::Job* j) {
          j->set_cancel_requested(true);
          return true;
        },
        "cancel requested");
  }
  // Queued (or a RUNNING row no worker owns): cancelled at once.
  queue_.erase(std::remove(queue_.begin(), queue_.end(), job_id), queue_.end());
  planned_.erase(job_id);
  const std::string message = job.state() == v1::JOB_STATE_QUEUED
                                  ? "cancelled by request before it started"
                                  : "cancelled by request";
  return UpdateLocked(
      job_id,
      [&](v1::Job* j) {
        j->set_state(v1::JOB_STATE_CANCELLED);
        j->set_cancel_requested(true);
        *j->mutable_end_time() = Now();
        SetError(j, absl::CancelledError(message));
        return true;
      },
      message);
}

absl::Status JobManager::Impl::Delete(const Scope& scope, const std::string& job_id) {
  absl::MutexLock lock(&mu_);
  CRIRL_ASSIGN_OR_RETURN(const v1::Job job, GetScoped(store_, scope, job_id));
  if (!IsFinished(job.state())) {
    return absl::FailedPreconditionError(
        absl::StrCat("job '", job_id, "' is ",
                     job.state() == v1::JOB_STATE_QUEUED ? "queued" : "running",
                     "; cancel it first"));
  }
  CRIRL_RETURN_IF_ERROR(store_->DeleteJob(job_id));
  last_sequence_.erase(job_id);
  ++event_version_;  // wakes watchers, which then see NotFound
  events_cv_.SignalAll();
  return absl::OkStatus();
}

absl::Status JobManager::Impl::Watch(const Scope& scope, const std::string& job_id,
                                     int64_t after_sequence,
                                     const std::function<bool(const v1::JobEvent&)>& on_event,
                                     const std::function<bool()>& is_cancelled) {
  int64_t last = after_sequence;
  while (true) {
    uint64_t version = 0;
    bool stopping = false;
    v1::Job job;
    std::vector<v1::JobEvent> events;
    {
      absl::MutexLock lock(&mu_);
      version = event_version_;
      stopping = stopping_;
      CRIRL_ASSIGN_OR_RETURN(job, GetScoped(store_, scope, job_id));
      CRIRL_ASSIGN_OR_RETURN(events, store_->ListEvents(job_id, last));
    }
    // Callbacks run without the lock: a slow consumer never stalls workers.
    for (const v1::JobEvent& event : events) {
      if (!on_event(event)) return absl::OkStatus();
      last = event.sequence();
    }
    if (IsFinished(job.state())) return absl::OkStatus();
    if (stopping) {
      return absl::UnavailableError(
          "the job manager is shutting down; the job resumes after the restart");
    }
    while (true) {
      if (is_cancelled && is_cancelled()) return absl::CancelledError("watch cancelled");
      absl::MutexLock lock(&mu_);
      if (event_version_ != version || stopping_) break;
      events_cv_.WaitWithTimeout(&mu_, kWatchPollInterval);
      if (event_version_ != version || stopping_) break;
    }
  }
}

// ------------------------------------------------------------ JobManager

absl::StatusOr<std::unique_ptr<JobManager>> JobManager::Start(JobStore* store,
                                                              const JobManagerOptions& options) {
  if (store == nullptr) return absl::InvalidArgumentError("store: must not be null");
  CRIRL_RETURN_IF_ERROR(options.Validate());
  auto impl = std::make_unique<Impl>(store, options);
  CRIRL_RETURN_IF_ERROR(impl->Recover());
  impl->StartWorkers();
  return std::unique_ptr<JobManager>(new JobManager(std::move(impl)));
}

JobManager::JobManager(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

JobManager::~JobManager() {
  // After an abandoning Shutdown the process is about to end: leave the
  // workers alone rather than wait for them.
  if (impl_->Shutdown(absl::InfiniteFuture())) return;
  (void)impl_.release();
}

void JobManager::BeginShutdown() { impl_->BeginShutdown(); }

bool JobManager::Shutdown(absl::Time deadline) { return impl_->Shutdown(deadline); }

absl::StatusOr<v1::Job> JobManager::Submit(const Scope& scope, const v1::JobSpec& spec,
                                           const std::string& request_id) {
  return impl_->Submit(scope, spec, request_id);
}

absl::StatusOr<v1::Job> JobManager::Get(const Scope& scope, const std::string& job_id) {
  return impl_->Get(scope, job_id);
}

absl::StatusOr<v1::Job> JobManager::Cancel(const Scope& scope, const std::string& job_id) {
  return impl_->Cancel(scope, job_id);
}

absl::Status JobManager::Delete(const Scope& scope, const std::string& job_id) {
  return impl_->Delete(scope, job_id);
}

absl::Status JobManager::Watch(const Scope& scope, const std::string& job_id,
                               int64_t after_sequence,
                               const std::function<bool(const v1::JobEvent&)>& on_event,
                               const std::function<bool()>& is_cancelled) {
  return impl_->Watch(scope, job_id, after_sequence, on_event, is_cancelled);
}

}  // namespace crirl::jobs
