#include "tests/support/fake_job_store.h"

#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "core/status_macros.h"

namespace crirl::testutil {

void FakeJobStore::FailNextPutResult(absl::Status status) {
  absl::MutexLock lock(&mu_);
  fail_put_result_ = std::move(status);
}

void FakeJobStore::FailNextAppendEvent(absl::Status status) {
  absl::MutexLock lock(&mu_);
  fail_append_event_ = std::move(status);
}

namespace {

std::string DatasetKey(const std::string& id, const std::string& tenant) {
  return id + std::string(1, '\0') + tenant;
}

bool HasIdPrefix(const std::string& key, const std::string& id) {
  return key.size() > id.size() && key.compare(0, id.size(), id) == 0 && key[id.size()] == '\0';
}

}  // namespace

absl::StatusOr<bool> FakeJobStore::PutDataset(const v1::DatasetInfo& info,
                                              const v1::store::DatasetContent& content) {
  if (info.dataset_id().empty()) return absl::InvalidArgumentError("dataset_id: must not be empty");
  absl::MutexLock lock(&mu_);
  return datasets_.emplace(DatasetKey(info.dataset_id(), info.tenant()), Dataset{info, content})
      .second;
}

absl::StatusOr<v1::DatasetInfo> FakeJobStore::GetDatasetInfo(const jobs::Scope& scope,
                                                             const std::string& id) {
  absl::MutexLock lock(&mu_);
  for (auto it = datasets_.lower_bound(DatasetKey(id, ""));
       it != datasets_.end() && HasIdPrefix(it->first, id); ++it) {
    if (scope.Admits(it->second.info.tenant())) return it->second.info;
  }
  return absl::NotFoundError(absl::StrCat("dataset '", id, "' not found"));
}

absl::StatusOr<v1::store::DatasetContent> FakeJobStore::GetDatasetContent(const std::string& id) {
  absl::MutexLock lock(&mu_);
  auto it = datasets_.lower_bound(DatasetKey(id, ""));
  if (it == datasets_.end() || !HasIdPrefix(it->first, id)) {
    return absl::NotFoundError(absl::StrCat("dataset '", id, "' not found"));
  }
  return it->second.content;
}

absl::StatusOr<std::vector<v1::DatasetInfo>> FakeJobStore::ListDatasets(
    const jobs::Scope& scope, const std::string& after_id, int32_t limit) {
  absl::MutexLock lock(&mu_);
  std::vector<v1::DatasetInfo> out;
  // Every copy of after_id sorts below after_id + '\1'.
  auto it = after_id.empty() ? datasets_.begin() : datasets_.upper_bound(after_id + "\x01");
  for (; it != datasets_.end() && (limit <= 0 || static_cast<int32_t>(out.size()) < limit); ++it) {
    if (scope.Admits(it->second.info.tenant())) out.push_back(it->second.info);
  }
  return out;
}

absl::Status FakeJobStore::DeleteDataset(const jobs::Scope& scope, const std::string& id) {
  absl::MutexLock lock(&mu_);
  std::vector<std::string> keys;
  for (auto it = datasets_.lower_bound(DatasetKey(id, ""));
       it != datasets_.end() && HasIdPrefix(it->first, id); ++it) {
    if (scope.Admits(it->second.info.tenant())) keys.push_back(it->first);
  }
  if (keys.empty()) return absl::NotFoundError(absl::StrCat("dataset '", id, "' not found"));
  for (const auto& [job_id, job] : jobs_) {
    if (job.spec().dataset_id() == id && scope.Admits(job.tenant()) &&
        (job.state() == v1::JOB_STATE_QUEUED || job.state() == v1::JOB_STATE_RUNNING)) {
      return absl::FailedPreconditionError(
          absl::StrCat("dataset '", id, "' is used by a queued or running job (e.g. ", job_id,
                       "); cancel it first"));
    }
  }
  for (const std::string& key : keys) datasets_.erase(key);
  return absl::OkStatus();
}

absl::Status FakeJobStore::PutJob(const v1::Job& job) {
  if (job.job_id().empty()) return absl::InvalidArgumentError("job_id: must not be empty");
  absl::MutexLock lock(&mu_);
  if (!job.request_id().empty()) {
    for (const auto& [id, other] : jobs_) {
      if (id != job.job_id() && other.tenant() == job.tenant() &&
          other.request_id() == job.request_id()) {
        return absl::AlreadyExistsError(absl::StrCat("request_id '", job.request_id(),
                                                     "' is already used by another job"));
      }
    }
  }
  jobs_[job.job_id()] = job;
  return absl::OkStatus();
}

absl::StatusOr<v1::Job> FakeJobStore::GetJob(const std::string& id) {
  absl::MutexLock lock(&mu_);
  auto it = jobs_.find(id);
  if (it == jobs_.end()) return absl::NotFoundError(absl::StrCat("job '", id, "' not found"));
  return it->second;
}

absl::StatusOr<std::optional<v1::Job>> FakeJobStore::FindJobByRequestId(
    const std::string& tenant, const std::string& request_id) {
  absl::MutexLock lock(&mu_);
  for (const auto& [id, job] : jobs_) {
    if (!request_id.empty() && job.tenant() == tenant && job.request_id() == request_id) {
      return std::optional<v1::Job>(job);
    }
  }
  return std::optional<v1::Job>();
}

absl::StatusOr<std::vector<v1::Job>> FakeJobStore::ListJobs(const jobs::Scope& scope,
                                                            v1::JobState state,
                                                            const std::string& dataset_id,
                                                            const std::string& after_id,
                                                            int32_t limit) {
  absl::MutexLock lock(&mu_);
  std::vector<v1::Job> out;
  for (auto it = jobs_.upper_bound(after_id);
       it != jobs_.end() && (limit <= 0 || static_cast<int32_t>(out.size()) < limit); ++it) {
    const v1::Job& job = it->second;
    if (state != v1::JOB_STATE_UNSPECIFIED && job.state() != state) continue;
    if (!dataset_id.empty() && job.spec().dataset_id() != dataset_id) continue;
    if (!scope.Admits(job.tenant())) continue;
    out.push_back(job);
  }
  return out;
}

absl::Status FakeJobStore::DeleteJob(const std::string& id) {
  absl::MutexLock lock(&mu_);
  if (jobs_.erase(id) == 0) return absl::NotFoundError(absl::StrCat("job '", id, "' not found"));
  events_.erase(id);
  results_.erase(id);
  return absl::OkStatus();
}

absl::Status FakeJobStore::AppendEvent(const v1::JobEvent& event) {
  absl::MutexLock lock(&mu_);
  if (!fail_append_event_.ok()) return std::exchange(fail_append_event_, absl::OkStatus());
  if (jobs_.count(event.job_id()) == 0) {
    return absl::NotFoundError(absl::StrCat("job '", event.job_id(), "' not found"));
  }
  std::vector<v1::JobEvent>& events = events_[event.job_id()];
  const int64_t last = events.empty() ? 0 : events.back().sequence();
  CRIRL_RETURN_IF_ERROR(jobs::CheckNextSequence(event, last));
  events.push_back(event);
  return absl::OkStatus();
}

absl::StatusOr<std::vector<v1::JobEvent>> FakeJobStore::ListEvents(const std::string& job_id,
                                                                   int64_t after_sequence) {
  absl::MutexLock lock(&mu_);
  if (jobs_.count(job_id) == 0) {
    return absl::NotFoundError(absl::StrCat("job '", job_id, "' not found"));
  }
  std::vector<v1::JobEvent> out;
  for (const v1::JobEvent& e : events_[job_id]) {
    if (e.sequence() > after_sequence) out.push_back(e);
  }
  return out;
}

absl::Status FakeJobStore::PutResult(const std::string& job_id,
                                     const v1::store::StoredResult& result) {
  absl::MutexLock lock(&mu_);
  if (!fail_put_result_.ok()) return std::exchange(fail_put_result_, absl::OkStatus());
  if (jobs_.count(job_id) == 0) {
    return absl::NotFoundError(absl::StrCat("job '", job_id, "' not found"));
  }
  results_[job_id] = result;
  return absl::OkStatus();
}

absl::StatusOr<v1::store::StoredResult> FakeJobStore::GetResult(const std::string& job_id) {
  absl::MutexLock lock(&mu_);
  auto it = results_.find(job_id);
  if (it == results_.end()) {
    return absl::NotFoundError(absl::StrCat("no result for job '", job_id, "'"));
  }
  return it->second;
}

// ------------------------------------------------ atomic job updates and leases
// The SqliteJobStore's semantics: leases in memory, the fence checked on
// token and expiry.

absl::Status FakeJobStore::AppendNextLocked(const v1::Job& job, const std::string& message,
                                            const std::string& summary_json) {
  if (!fail_append_event_.ok()) return std::exchange(fail_append_event_, absl::OkStatus());
  std::vector<v1::JobEvent>& events = events_[job.job_id()];
  const int64_t last = events.empty() ? 0 : events.back().sequence();
  events.push_back(jobs::MakeJobEvent(job, last + 1, message, summary_json));
  return absl::OkStatus();
}

absl::Status FakeJobStore::CreateJob(const v1::Job& job, const std::string& message) {
  if (job.job_id().empty()) return absl::InvalidArgumentError("job_id: must not be empty");
  absl::MutexLock lock(&mu_);
  for (const auto& [id, other] : jobs_) {
    if (id == job.job_id() ||
        (!job.request_id().empty() && other.request_id() == job.request_id())) {
      return absl::AlreadyExistsError(absl::StrCat("job '", job.job_id(), "' or request_id '",
                                                   job.request_id(), "' already exists"));
    }
  }
  if (!fail_append_event_.ok()) return std::exchange(fail_append_event_, absl::OkStatus());
  jobs_[job.job_id()] = job;
  events_[job.job_id()] = {jobs::MakeJobEvent(job, 1, message, "")};
  return absl::OkStatus();
}

absl::StatusOr<v1::Job> FakeJobStore::UpdateJob(const std::string& job_id,
                                                const jobs::JobUpdate& update) {
  absl::MutexLock lock(&mu_);
  auto it = jobs_.find(job_id);
  if (it == jobs_.end()) return absl::NotFoundError(absl::StrCat("job '", job_id, "' not found"));
  CRIRL_RETURN_IF_ERROR(leases_.CheckFence(job_id, it->second.state() == v1::JOB_STATE_RUNNING,
                                           update.fence, update.lease_token));
  v1::Job job = it->second;
  std::string message = update.message;
  if (!update.mutate(&job, &message)) return job;
  if (update.result != nullptr && !fail_put_result_.ok()) {
    return std::exchange(fail_put_result_, absl::OkStatus());
  }
  if (absl::Status st = AppendNextLocked(job, message, update.summary_json); !st.ok()) return st;
  it->second = job;
  if (update.result != nullptr) results_[job_id] = *update.result;
  if (job.state() != v1::JOB_STATE_RUNNING) leases_.Release(job_id);
  return job;
}

absl::StatusOr<std::optional<jobs::ClaimedJob>> FakeJobStore::ClaimJob(
    const std::string& owner, absl::Duration ttl, const std::string& message) {
  absl::MutexLock lock(&mu_);
  for (auto& [id, job] : jobs_) {
    if (job.state() != v1::JOB_STATE_QUEUED) continue;
    v1::Job claimed = job;
    claimed.set_state(v1::JOB_STATE_RUNNING);
    claimed.set_attempts(claimed.attempts() + 1);
    const int64_t ns = absl::ToUnixNanos(absl::Now());
    claimed.mutable_start_time()->set_seconds(ns / 1000000000);
    claimed.mutable_start_time()->set_nanos(static_cast<int32_t>(ns % 1000000000));
    if (absl::Status st = AppendNextLocked(claimed, message, ""); !st.ok()) return st;
    job = claimed;
    return std::optional<jobs::ClaimedJob>(jobs::ClaimedJob{claimed, leases_.Grant(id, ttl)});
  }
  return std::optional<jobs::ClaimedJob>();
}

absl::StatusOr<bool> FakeJobStore::RenewLease(const jobs::Lease& lease, absl::Duration ttl) {
  absl::MutexLock lock(&mu_);
  CRIRL_RETURN_IF_ERROR(leases_.CheckLive(lease));
  leases_.Extend(lease.job_id, ttl);
  return jobs_[lease.job_id].cancel_requested();
}

absl::StatusOr<std::vector<jobs::Lease>> FakeJobStore::ListExpiredLeases(int32_t limit) {
  absl::MutexLock lock(&mu_);
  std::vector<jobs::Lease> out;
  for (const auto& [id, job] : jobs_) {
    if (static_cast<int32_t>(out.size()) >= limit) break;
    if (job.state() != v1::JOB_STATE_RUNNING) continue;
    if (std::optional<jobs::Lease> expired = leases_.Expired(id, absl::Now())) {
      out.push_back(*expired);
    }
  }
  return out;
}

absl::StatusOr<std::map<v1::JobState, int64_t>> FakeJobStore::CountJobs() {
  absl::MutexLock lock(&mu_);
  std::map<v1::JobState, int64_t> out;
  for (const auto& [id, job] : jobs_) ++out[job.state()];
  return out;
}

}  // namespace crirl::testutil
