// The job manager's life cycle (start-up recovery, workers, the lease
// thread, shutdown) and its API (Submit ... Watch). One job's run and the
// write of its end are in job_run.cc; the class they share is in
// job_manager_impl.h; the CR-IRL solve of a job in job_solve.cc.
#include "server/jobs/job_manager.h"

#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <map>
#include <optional>
#include <random>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <spdlog/spdlog.h>

#include "absl/base/const_init.h"
#include "absl/base/thread_annotations.h"
#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "core/base/progress.h"
#include "core/base/status_macros.h"
#include "core/base/validate.h"
#include "proto/convert/content_id.h"
#include "proto/convert/job_spec.h"
#include "proto/convert/job_state.h"
#include "proto/convert/string_map.h"
#include "server/jobs/job_manager_impl.h"
#include "server/jobs/job_memory.h"
#include "server/jobs/safe_log.h"

namespace crirl::jobs {
namespace {

// How often a waiting Watch polls its is_cancelled callback.
constexpr absl::Duration kWatchPollInterval = absl::Milliseconds(100);
// How often a waiting Watch re-reads the store (events written by other
// replicas).
constexpr absl::Duration kWatchStorePollInterval = absl::Milliseconds(500);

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

}  // namespace

namespace internal {

google::protobuf::Timestamp Now() {
  const int64_t ns = absl::ToUnixNanos(absl::Now());
  google::protobuf::Timestamp t;
  t.set_seconds(ns / 1000000000);
  t.set_nanos(static_cast<int32_t>(ns % 1000000000));
  return t;
}

std::string DuringPhase(const std::string& phase) {
  return phase.empty() ? "before its first phase" : absl::StrCat("during phase '", phase, "'");
}

void SetError(v1::Job* job, const absl::Status& status) {
  job->mutable_error()->set_code(static_cast<int32_t>(status.code()));
  job->mutable_error()->set_message(std::string(status.message()));
}

bool RequeueInterrupted(v1::Job* j, std::string*) {
  j->set_state(v1::JOB_STATE_QUEUED);
  j->set_phase("");
  j->set_progress(0.0);
  j->clear_start_time();
  j->set_attempts(std::max(0, j->attempts() - 1));  // not the job's fault
  return true;
}

std::string DefaultOwner() {
  char host[256] = {0};
  if (gethostname(host, sizeof(host) - 1) != 0) host[0] = '\0';
  return absl::StrCat(host[0] != '\0' ? host : "replica", ":", getpid());
}

}  // namespace internal

using internal::DuringPhase;
using internal::Now;
using internal::RequeueInterrupted;
using internal::SetError;

absl::Status JobManagerOptions::Validate() const {
  CRIRL_RETURN_IF_ERROR(CheckAtLeast(workers, 1, "workers"));
  CRIRL_RETURN_IF_ERROR(CheckAtLeast(max_queued_jobs, 1, "max_queued_jobs"));
  CRIRL_RETURN_IF_ERROR(CheckAtLeast(max_attempts, 1, "max_attempts"));
  CRIRL_RETURN_IF_ERROR(CheckPositive(max_job_memory_bytes, "max_job_memory_bytes"));
  CRIRL_RETURN_IF_ERROR(CheckAtLeast(end_write_attempts, 1, "end_write_attempts"));
  CRIRL_RETURN_IF_ERROR(CheckAtLeast(max_bootstrap_replicates, 0, "max_bootstrap_replicates"));
  CRIRL_RETURN_IF_ERROR(CheckAtLeast(bootstrap_threads, 1, "bootstrap_threads"));
  if (end_write_backoff <= absl::ZeroDuration()) {
    return absl::InvalidArgumentError("end_write_backoff: must be > 0");
  }
  if (progress_event_interval < absl::ZeroDuration()) {
    return absl::InvalidArgumentError("progress_event_interval: must be >= 0");
  }
  if (lease_ttl < absl::Milliseconds(30)) {
    return absl::InvalidArgumentError(
        absl::StrCat("lease_ttl: ", absl::FormatDuration(lease_ttl), " must be >= 30ms"));
  }
  if (poll_interval <= absl::ZeroDuration()) {
    return absl::InvalidArgumentError("poll_interval: must be > 0");
  }
  return absl::OkStatus();
}

absl::StatusOr<v1::Job> JobManager::Impl::Update(const std::string& job_id, JobUpdate update) {
  bool wrote = false;
  const Mutation mutate = std::move(update.mutate);
  update.mutate = [&](v1::Job* j, std::string* message) { return wrote = mutate(j, message); };
  absl::StatusOr<v1::Job> job = store_->UpdateJob(job_id, update);
  if (job.ok() && wrote) NotifyEvent();
  return job;
}

void JobManager::Impl::NotifyEvent() {
  absl::MutexLock lock(&mu_);
  ++event_version_;
  events_cv_.SignalAll();
}

// ------------------------------------------------------------ lifecycle

absl::Status JobManager::Impl::ExpireLeases() {
  constexpr int32_t kPage = 100;
  while (true) {
    CRIRL_ASSIGN_OR_RETURN(const std::vector<Lease> expired, store_->ListExpiredLeases(kPage));
    int32_t done = 0;
    for (const Lease& lease : expired) {
      JobUpdate update;
      update.fence = Fence::kLeaseExpired;
      update.lease_token = lease.token;
      update.mutate = [this](v1::Job* j, std::string* message) {
        if (!j->cancel_requested() && j->attempts() >= options_.max_attempts) {
          // Every start of this job ended with its replica (out of memory,
          // a crash in a library, a kill): running it again would only
          // repeat that.
          *message = absl::StrCat(
              "the server process ended while running this job ", j->attempts(),
              " time(s) (last ", DuringPhase(j->phase()), "); not retried (--max_attempts = ",
              options_.max_attempts, "). The job may need more memory than the server has");
          j->set_state(v1::JOB_STATE_FAILED);
          *j->mutable_end_time() = Now();
          SetError(j, absl::AbortedError(*message));
          return true;
        }
        if (j->cancel_requested()) {
          // The cancel was acknowledged before the replica stopped: honour
          // it rather than run the job again.
          *message = "cancelled: the server restarted before the job stopped";
          j->set_state(v1::JOB_STATE_CANCELLED);
          *j->mutable_end_time() = Now();
          SetError(j, absl::CancelledError("cancelled by request (the server restarted before "
                                           "the job stopped)"));
        } else {
          *message = absl::StrCat("re-queued after a restart or a lost replica (attempt ",
                                  j->attempts(), " was interrupted ", DuringPhase(j->phase()),
                                  "; its lease expired)");
          j->set_state(v1::JOB_STATE_QUEUED);
          j->set_phase("");
          j->set_progress(0.0);
          j->clear_start_time();
        }
        return true;
      };
      std::string logged;
      const Mutation mutate = std::move(update.mutate);
      update.mutate = [&](v1::Job* j, std::string* message) {
        const bool wrote = mutate(j, message);
        if (wrote) logged = *message;
        return wrote;
      };
      const absl::StatusOr<v1::Job> job = Update(lease.job_id, std::move(update));
      if (job.ok()) {
        ++done;
        metrics_->LeaseExpired();
        if (!logged.empty()) {
          spdlog::warn("job={} tenant={} state={}: {}", lease.job_id, SafeForLog(job->tenant(), 64),
                       convert::JobStateName(job->state()),
                       SafeForLog(logged, 512));
        }
      } else if (!absl::IsFailedPrecondition(job.status()) && !absl::IsNotFound(job.status())) {
        return job.status();  // another replica got there first otherwise
      }
    }
    if (static_cast<int32_t>(expired.size()) < kPage || done == 0) break;
  }
  absl::MutexLock lock(&mu_);
  work_cv_.SignalAll();
  return absl::OkStatus();
}

void JobManager::Impl::StartWorkers() {
  absl::MutexLock lock(&workers_mu_);
  for (int32_t i = 0; i < options_.workers; ++i) workers_.emplace_back([this] { WorkerLoop(); });
  lease_thread_ = std::thread([this] { LeaseLoop(); });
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
  // stopping_) and are stored back as QUEUED by their worker, under leases
  // the lease thread keeps renewing until the workers are gone.
  bool drained = true;
  std::vector<std::pair<std::string, Lease>> stuck;
  {
    absl::MutexLock lock(&mu_);
    if (abandoned_) return false;
    const absl::Condition idle(
        +[](std::map<std::string, RunState>* running) { return running->empty(); }, &running_);
    if (!mu_.AwaitWithDeadline(idle, deadline)) {
      drained = false;
      abandoned_ = true;  // from here on those workers write nothing
      for (const auto& [id, run] : running_) {
        if (!run.lost) stuck.emplace_back(id, run.lease);
      }
    }
  }
  if (drained) {
    for (std::thread& t : workers_) t.join();
  } else {
    // Store the stuck jobs back (their leases are still held: fenced) so
    // that a restart, or another replica at once, runs them again.
    for (const auto& [id, lease] : stuck) {
      JobUpdate update;
      update.fence = Fence::kLeaseHeld;
      update.lease_token = lease.token;
      update.message =
          "interrupted by shutdown (it did not stop within the grace period); re-queued for "
          "the next start";
      update.mutate = RequeueInterrupted;
      (void)Update(id, std::move(update));
    }
    for (std::thread& t : workers_) t.detach();
  }
  workers_.clear();
  {
    absl::MutexLock lock(&mu_);
    lease_stop_ = true;
    work_cv_.SignalAll();
  }
  if (lease_thread_.joinable()) lease_thread_.join();
  return drained;
}

void JobManager::Impl::RenewLeases() {
  std::vector<Lease> held;
  {
    absl::MutexLock lock(&mu_);
    for (const auto& [id, run] : running_) {
      if (!run.lost) held.push_back(run.lease);
    }
  }
  for (const Lease& lease : held) {
    absl::StatusOr<bool> cancel = store_->RenewLease(lease, options_.lease_ttl);
    if (cancel.ok()) metrics_->LeaseRenewed();
    absl::MutexLock lock(&mu_);
    auto run = running_.find(lease.job_id);
    if (run == running_.end() || run->second.lease.token != lease.token) continue;
    if (cancel.ok()) {
      if (*cancel) run->second.cancel = true;
    } else if (absl::IsFailedPrecondition(cancel.status())) {
      // Another replica may run the job now: stop without writing.
      run->second.lost = true;
    }
    // Other errors (the store is unreachable): retry at the next beat; if
    // the lease expires meanwhile, the fenced writes refuse.
  }
}

void JobManager::Impl::LeaseLoop() {
  const absl::Duration beat = options_.lease_ttl / 3;
  // Expiry sweeps and job counts are cheaper to do less often than renewals.
  absl::Time next_sweep = absl::Now();
  while (true) {
    {
      absl::MutexLock lock(&mu_);
      if (lease_stop_) return;
      work_cv_.WaitWithTimeout(&mu_, beat);
      if (lease_stop_) return;
    }
    RenewLeases();
    bool stopping = false;
    {
      absl::MutexLock lock(&mu_);
      stopping = stopping_;
    }
    if (!stopping && absl::Now() >= next_sweep) {
      next_sweep = absl::Now() + beat;
      (void)ExpireLeases();  // failures: retried at the next sweep
      if (absl::StatusOr<std::map<v1::JobState, int64_t>> counts = store_->CountJobs();
          counts.ok()) {
        metrics_->JobCounts(*counts);
      }
    }
  }
}

void JobManager::Impl::WorkerLoop() {
  while (true) {
    {
      absl::MutexLock lock(&mu_);
      if (stopping_) return;
    }
    absl::StatusOr<std::optional<ClaimedJob>> claimed =
        store_->ClaimJob(owner_, options_.lease_ttl, "started");
    if (claimed.ok()) {
      absl::MutexLock lock(&mu_);
      if (claim_failing_since_ != absl::InfinitePast()) {
        spdlog::info("claiming queued jobs works again");
        claim_failing_since_ = absl::InfinitePast();
      }
    }
    if (!claimed.ok() || !claimed->has_value()) {
      // Nothing queued (or the store is unreachable): wait for a local
      // submission or poll again. A failing claim is logged when it starts
      // failing and every minute while it goes on, not at every poll.
      if (!claimed.ok()) {
        const absl::Time now = absl::Now();
        absl::MutexLock lock(&mu_);
        if (claim_failing_since_ == absl::InfinitePast() || now >= next_claim_error_log_) {
          spdlog::error("cannot claim a queued job: {} (failing since {}); queued jobs wait",
                        SafeForLog(claimed.status().message(), 512),
                        absl::FormatTime(claim_failing_since_ == absl::InfinitePast()
                                             ? now
                                             : claim_failing_since_));
          if (claim_failing_since_ == absl::InfinitePast()) claim_failing_since_ = now;
          next_claim_error_log_ = now + absl::Minutes(1);
        }
      }
      absl::MutexLock lock(&mu_);
      if (!stopping_) work_cv_.WaitWithTimeout(&mu_, options_.poll_interval);
      continue;
    }
    NotifyEvent();
    metrics_->LeaseClaimed();
    ClaimedJob job = **std::move(claimed);
    int32_t busy = 0;
    {
      absl::MutexLock lock(&mu_);
      RunState& run = running_[job.lease.job_id];
      run.lease = job.lease;
      run.cancel = job.job.cancel_requested();
      busy = static_cast<int32_t>(running_.size());
    }
    metrics_->BusyWorkers(busy, options_.workers);
    Run(job);
    {
      absl::MutexLock lock(&mu_);
      running_.erase(job.lease.job_id);
      busy = static_cast<int32_t>(running_.size());
    }
    metrics_->BusyWorkers(busy, options_.workers);
  }
}

// ------------------------------------------------------------ API

absl::StatusOr<v1::Job> JobManager::Submit(const Scope& scope, const v1::JobSpec& spec,
                                           const std::string& request_id) {
  {
    absl::MutexLock lock(&impl_->mu_);
    if (impl_->stopping_) return absl::UnavailableError("the job manager is shutting down");
  }
  if (request_id.size() > 128) {
    return absl::InvalidArgumentError(
        absl::StrCat("request_id: ", request_id.size(), " characters, at most 128"));
  }
  auto existing_job = [&]() -> absl::StatusOr<std::optional<v1::Job>> {
    if (request_id.empty()) return std::optional<v1::Job>();
    CRIRL_ASSIGN_OR_RETURN(const std::optional<v1::Job> existing,
                           impl_->store_->FindJobByRequestId(scope.tenant(), request_id));
    if (!existing.has_value()) return existing;
    if (convert::SerializeDeterministic(existing->spec()) ==
        convert::SerializeDeterministic(spec)) {
      return existing;
    }
    return absl::AlreadyExistsError(absl::StrCat("request_id '", request_id,
                                                 "' was already used for job '",
                                                 existing->job_id(), "' with another spec"));
  };
  CRIRL_ASSIGN_OR_RETURN(std::optional<v1::Job> existing, existing_job());
  if (existing.has_value()) return *std::move(existing);
  if (spec.dataset_id().empty()) {
    return absl::InvalidArgumentError("spec.dataset_id: is required");
  }
  CRIRL_RETURN_IF_ERROR(convert::ValidateStringMap(spec.labels(), "spec.labels"));
  absl::StatusOr<v1::DatasetInfo> info =
      impl_->store_->GetDatasetInfo(scope, spec.dataset_id());
  if (absl::IsNotFound(info.status())) {
    return absl::NotFoundError(
        absl::StrCat("spec.dataset_id: dataset '", spec.dataset_id(), "' not found"));
  }
  CRIRL_RETURN_IF_ERROR(info.status());
  // Before the spec is converted: the conversion itself allocates (the
  // action_dim^2 covariance), and nothing large may happen on this thread.
  CRIRL_RETURN_IF_ERROR(CheckJobShape(*info, spec));
  CRIRL_RETURN_IF_ERROR(
      CheckBootstrapReplicates(spec, impl_->options_.max_bootstrap_replicates));
  CRIRL_RETURN_IF_ERROR(CheckJobMemory(
      EstimateJobMemory(*info, spec, impl_->options_.bootstrap_threads),
      impl_->options_.max_job_memory_bytes));
  CRIRL_ASSIGN_OR_RETURN(convert::JobOptions options,
                         convert::ToJobOptions(spec, info->header()));
  // The queue is the store's, shared by all replicas.
  CRIRL_ASSIGN_OR_RETURN(const auto counts, impl_->store_->CountJobs());
  const auto queued_it = counts.find(v1::JOB_STATE_QUEUED);
  const int64_t queued = queued_it == counts.end() ? 0 : queued_it->second;
  if (queued >= impl_->options_.max_queued_jobs) {
    return absl::ResourceExhaustedError(absl::StrCat("queue is full (", queued,
                                                     " queued jobs, limit ",
                                                     impl_->options_.max_queued_jobs, ")"));
  }
  v1::Job job;
  job.set_job_id(NewJobId());
  job.set_tenant(scope.tenant());
  job.set_request_id(request_id);
  *job.mutable_spec() = spec;
  job.set_state(v1::JOB_STATE_QUEUED);
  *job.mutable_create_time() = Now();
  absl::Status created = impl_->store_->CreateJob(job, "queued");
  if (absl::IsAlreadyExists(created) && !request_id.empty()) {
    // The same request_id submitted concurrently (maybe on another
    // replica): answer as if this call had come second.
    CRIRL_ASSIGN_OR_RETURN(existing, existing_job());
    if (existing.has_value()) return *std::move(existing);
  }
  CRIRL_RETURN_IF_ERROR(created);
  impl_->NotifyEvent();
  absl::MutexLock lock(&impl_->mu_);
  impl_->planned_.emplace(job.job_id(), std::move(options));
  while (static_cast<int64_t>(impl_->planned_.size()) > impl_->options_.max_queued_jobs) {
    impl_->planned_.erase(impl_->planned_.begin());
  }
  impl_->work_cv_.SignalAll();  // the lease thread waits on it too
  return job;
}

// The stored job if `scope` admits it; otherwise NOT_FOUND, worded as for a
// job that does not exist.
static absl::StatusOr<v1::Job> GetScoped(JobStore* store, const Scope& scope,
                                         const std::string& id) {
  absl::StatusOr<v1::Job> job = store->GetJob(id);
  if (job.ok() && !scope.Admits(job->tenant())) {
    return absl::NotFoundError(absl::StrCat("job '", id, "' not found"));
  }
  return job;
}

absl::StatusOr<v1::Job> JobManager::Get(const Scope& scope, const std::string& job_id) {
  return GetScoped(impl_->store_, scope, job_id);
}

absl::StatusOr<v1::Job> JobManager::Cancel(const Scope& scope, const std::string& job_id) {
  // A job's tenant never changes, so checking it before the update is safe.
  CRIRL_RETURN_IF_ERROR(GetScoped(impl_->store_, scope, job_id).status());
  JobUpdate update;
  update.mutate = [](v1::Job* j, std::string* message) {
    if (convert::IsFinished(j->state())) return false;
    if (j->state() == v1::JOB_STATE_RUNNING) {
      // Cooperative: the replica running it stops at the next progress
      // report (another replica learns of it at its next heartbeat).
      if (j->cancel_requested()) return false;
      j->set_cancel_requested(true);
      *message = "cancel requested";
      return true;
    }
    *message = "cancelled by request before it started";
    j->set_state(v1::JOB_STATE_CANCELLED);
    j->set_cancel_requested(true);
    *j->mutable_end_time() = Now();
    SetError(j, absl::CancelledError(*message));
    return true;
  };
  CRIRL_ASSIGN_OR_RETURN(v1::Job job, impl_->Update(job_id, std::move(update)));
  absl::MutexLock lock(&impl_->mu_);
  if (auto running = impl_->running_.find(job_id); running != impl_->running_.end()) {
    running->second.cancel = true;  // a job of this replica stops at once
  }
  if (convert::IsFinished(job.state())) impl_->planned_.erase(job_id);
  return job;
}

absl::Status JobManager::Delete(const Scope& scope, const std::string& job_id) {
  CRIRL_ASSIGN_OR_RETURN(const v1::Job job, GetScoped(impl_->store_, scope, job_id));
  if (!convert::IsFinished(job.state())) {
    return absl::FailedPreconditionError(
        absl::StrCat("job '", job_id, "' is ",
                     job.state() == v1::JOB_STATE_QUEUED ? "queued" : "running",
                     "; cancel it first"));
  }
  CRIRL_RETURN_IF_ERROR(impl_->store_->DeleteJob(job_id));
  impl_->NotifyEvent();  // wakes watchers, which then see NotFound
  return absl::OkStatus();
}

absl::Status JobManager::Watch(const Scope& scope, const std::string& job_id,
                               int64_t after_sequence,
                               const std::function<bool(const v1::JobEvent&)>& on_event,
                               const std::function<bool()>& is_cancelled) {
  int64_t last = after_sequence;
  while (true) {
    uint64_t version = 0;
    bool stopping = false;
    {
      absl::MutexLock lock(&impl_->mu_);
      version = impl_->event_version_;
      stopping = impl_->stopping_;
    }
    // The job row is read before the events: a job seen finished has its
    // final event stored (row and event commit together).
    CRIRL_ASSIGN_OR_RETURN(const v1::Job job, GetScoped(impl_->store_, scope, job_id));
    CRIRL_ASSIGN_OR_RETURN(const std::vector<v1::JobEvent> events,
                           impl_->store_->ListEvents(job_id, last));
    // Callbacks run without the lock: a slow consumer never stalls workers.
    for (const v1::JobEvent& event : events) {
      if (!on_event(event)) return absl::OkStatus();
      last = event.sequence();
    }
    if (convert::IsFinished(job.state())) return absl::OkStatus();
    if (stopping) {
      return absl::UnavailableError(
          "the job manager is shutting down; the job resumes after the restart");
    }
    // Local writes wake the watcher at once; those of other replicas are
    // seen by polling the store every kWatchStorePollInterval.
    const absl::Time poll_store_at = absl::Now() + kWatchStorePollInterval;
    while (true) {
      if (is_cancelled && is_cancelled()) return absl::CancelledError("watch cancelled");
      absl::MutexLock lock(&impl_->mu_);
      if (impl_->event_version_ != version || impl_->stopping_) break;
      impl_->events_cv_.WaitWithTimeout(&impl_->mu_, kWatchPollInterval);
      if (impl_->event_version_ != version || impl_->stopping_ || absl::Now() >= poll_store_at) {
        break;
      }
    }
  }
}

// ------------------------------------------------------------ JobManager

absl::StatusOr<std::unique_ptr<JobManager>> JobManager::Start(JobStore* store,
                                                              const JobManagerOptions& options) {
  if (store == nullptr) return absl::InvalidArgumentError("store: must not be null");
  CRIRL_RETURN_IF_ERROR(options.Validate());
  auto impl = std::make_unique<Impl>(store, options);
  if (absl::Status recovered = impl->Recover(); !recovered.ok()) {
    // A store that is there but refuses writes (a full disk, PostgreSQL
    // failing over) should not keep the server down: the lease sweep
    // retries the recovery every lease_ttl / 3 once workers run.
    if (!absl::IsResourceExhausted(recovered) && !absl::IsUnavailable(recovered)) {
      return recovered;
    }
    spdlog::error("cannot re-queue the jobs left RUNNING yet: {}; retrying in the background",
                  SafeForLog(recovered.message(), 512));
  }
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

}  // namespace crirl::jobs
