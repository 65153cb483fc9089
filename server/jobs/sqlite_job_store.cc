// The SQLite store's queries: datasets, jobs, events, results, atomic
// updates and leases (JobStore, job_store.h). Opening the file, the WAL
// checkpointer and the disk reserve are in sqlite_store_file.cc.
#include "server/jobs/sqlite_job_store.h"

#include <fcntl.h>
#include <sqlite3.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <utility>

#include <spdlog/spdlog.h>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "core/base/status_macros.h"
#include "proto/convert/content_id.h"
#include "server/jobs/sqlite_statement.h"

namespace crirl::jobs {

using sqlite_internal::kBusyTimeoutMs;
using sqlite_internal::NowTimestamp;
using sqlite_internal::UnixMillis;

// One transaction around body: BEGIN, body, COMMIT (ROLLBACK on failure),
// tried once more after releasing the disk reserve on SQLITE_FULL.
template <typename Body>
absl::Status SqliteJobStore::TransactionLocked(Body body) {
  absl::Status st;
  for (int attempt = 0; attempt < 2; ++attempt) {
    {
      auto q = stmts_->begin.Use();
      st = q.Run();
    }
    if (st.ok()) {
      st = body();
      if (st.ok()) {
        auto q = stmts_->commit.Use();
        st = q.Run();
        if (st.ok()) return st;
      }
      // The body's error (or the failed COMMIT) is what the caller sees; a
      // failing ROLLBACK means the transaction is already gone.
      auto q = stmts_->rollback.Use();
      (void)q.Run();
    }
    // RESOURCE_EXHAUSTED is SQLITE_FULL: with the reserve released there is
    // room for this (small) transaction.
    if (!absl::IsResourceExhausted(st) || !ReleaseReserveLocked()) return st;
  }
  return st;
}

// ------------------------------------------------------------ datasets

absl::StatusOr<bool> SqliteJobStore::PutDataset(const v1::DatasetInfo& info,
                                                const v1::store::DatasetContent& content) {
  return PutSerializedDataset(info, convert::SerializeDeterministic(content));
}

absl::StatusOr<bool> SqliteJobStore::PutSerializedDataset(const v1::DatasetInfo& info,
                                                          std::string_view content_bytes) {
  if (info.dataset_id().empty()) {
    return absl::InvalidArgumentError("dataset_id: must not be empty");
  }
  v1::DatasetInfo stored = info;
  if (!stored.has_create_time()) *stored.mutable_create_time() = NowTimestamp();
  const std::string info_bytes = convert::SerializeDeterministic(stored);
  absl::MutexLock lock(&mu_);
  if (low_space_) TakeReserveLocked();  // the operator may have freed space
  if (low_space_) {
    // Content the tenant already holds needs no write.
    auto exists = stmts_->dataset_exists.Use();
    exists.Bind(1, stored.dataset_id()).BindScope(2, Scope::Tenant(stored.tenant()));
    CRIRL_ASSIGN_OR_RETURN(const bool held, exists.Step());
    if (held) return false;
    return absl::ResourceExhaustedError(absl::StrCat(
        "the store's disk is full (its ", reserve_bytes_ >> 20,
        " MiB reserve is in use): no new datasets until space is freed; delete datasets or "
        "jobs, or ask the operator to free disk space"));
  }
  auto q = stmts_->put_dataset.Use();
  q.Bind(1, stored.tenant())
      .Bind(2, stored.dataset_id())
      .BindBlob(3, info_bytes)
      .BindBlobView(4, content_bytes)
      .Bind(5, UnixMillis(stored.create_time()));
  if (absl::Status st = q.Run(); !st.ok()) {
    if (absl::IsResourceExhausted(st)) (void)ReleaseReserveLocked();
    return st;
  }
  return sqlite3_changes(db_) > 0;
}

absl::StatusOr<v1::DatasetInfo> SqliteJobStore::GetDatasetInfo(const Scope& scope,
                                                               const std::string& id) {
  absl::MutexLock lock(&mu_);
  auto q = stmts_->get_dataset_info.Use();
  q.Bind(1, id).BindScope(2, scope);
  return q.OneProto<v1::DatasetInfo>(0, absl::StrCat("dataset '", id, "' not found"));
}

absl::StatusOr<v1::store::DatasetContent> SqliteJobStore::GetDatasetContent(
    const std::string& id) {
  absl::MutexLock lock(&mu_);
  auto q = stmts_->get_dataset_content.Use();
  q.Bind(1, id);
  return q.OneProto<v1::store::DatasetContent>(0, absl::StrCat("dataset '", id, "' not found"));
}

absl::StatusOr<std::vector<v1::DatasetInfo>> SqliteJobStore::ListDatasets(
    const Scope& scope, const std::string& after_id, const std::string& after_tenant,
    int32_t limit) {
  absl::MutexLock lock(&mu_);
  auto q = stmts_->list_datasets.Use();
  q.Bind(1, after_id).BindScope(2, scope).Bind(4, int64_t{limit > 0 ? limit : -1});
  q.Bind(5, after_tenant);
  return q.Protos<v1::DatasetInfo>(0);
}

absl::Status SqliteJobStore::DeleteDataset(const Scope& scope, const std::string& id) {
  absl::MutexLock lock(&mu_);
  const absl::Status st = TransactionLocked([&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) -> absl::Status {
    {
      auto q = stmts_->dataset_exists.Use();
      q.Bind(1, id).BindScope(2, scope);
      CRIRL_ASSIGN_OR_RETURN(const bool row, q.Step());
      if (!row) return absl::NotFoundError(absl::StrCat("dataset '", id, "' not found"));
    }
    {
      auto q = stmts_->active_jobs_of_dataset.Use();
      q.Bind(1, id)
          .Bind(2, int64_t{v1::JOB_STATE_QUEUED})
          .Bind(3, int64_t{v1::JOB_STATE_RUNNING})
          .BindScope(4, scope);
      CRIRL_ASSIGN_OR_RETURN(const bool row, q.Step());
      if (row && q.Int(0) > 0) {
        return absl::FailedPreconditionError(
            absl::StrCat("dataset '", id, "' is used by ", q.Int(0),
                         " queued or running job(s) (e.g. ", q.Text(1),
                         "); cancel them first"));
      }
    }
    auto q = stmts_->delete_dataset.Use();
    q.Bind(1, id).BindScope(2, scope);
    return q.Run();
  });
  if (st.ok()) AfterDeleteLocked();
  return st;
}

// ------------------------------------------------------------ jobs

absl::Status SqliteJobStore::PutJob(const v1::Job& job) {
  if (job.job_id().empty()) return absl::InvalidArgumentError("job_id: must not be empty");
  absl::MutexLock lock(&mu_);
  return PutJobLocked(job);
}

absl::Status SqliteJobStore::WriteJobRowLocked(Statement& stmt, const v1::Job& job) {
  const std::string bytes = convert::SerializeDeterministic(job);
  auto q = stmt.Use();
  q.Bind(1, job.job_id()).Bind(2, job.tenant());
  if (job.request_id().empty()) {
    q.BindNull(3);
  } else {
    q.Bind(3, job.request_id());
  }
  q.Bind(4, job.spec().dataset_id()).Bind(5, int64_t{job.state()}).BindBlob(6, bytes);
  return q.Run();
}

absl::Status SqliteJobStore::PutJobLocked(const v1::Job& job) {
  const absl::Status st = WriteJobRowLocked(stmts_->put_job, job);
  if (absl::IsAlreadyExists(st)) {
    return absl::AlreadyExistsError(absl::StrCat("request_id '", job.request_id(),
                                                 "' is already used by another job"));
  }
  return st;
}

absl::StatusOr<v1::Job> SqliteJobStore::GetJob(const std::string& id) {
  absl::MutexLock lock(&mu_);
  return GetJobLocked(id);
}

absl::StatusOr<v1::Job> SqliteJobStore::GetJobLocked(const std::string& id) {
  auto q = stmts_->get_job.Use();
  q.Bind(1, id);
  return q.OneProto<v1::Job>(0, absl::StrCat("job '", id, "' not found"));
}

absl::StatusOr<std::optional<v1::Job>> SqliteJobStore::FindJobByRequestId(
    const std::string& tenant, const std::string& request_id) {
  if (request_id.empty()) return std::optional<v1::Job>();
  absl::MutexLock lock(&mu_);
  auto q = stmts_->find_job_by_request.Use();
  q.Bind(1, tenant).Bind(2, request_id);
  CRIRL_ASSIGN_OR_RETURN(const bool row, q.Step());
  if (!row) return std::optional<v1::Job>();
  CRIRL_ASSIGN_OR_RETURN(v1::Job job, q.Proto<v1::Job>(0));
  return std::optional<v1::Job>(std::move(job));
}

absl::StatusOr<std::vector<v1::Job>> SqliteJobStore::ListJobs(const Scope& scope,
                                                              v1::JobState state,
                                                              const std::string& dataset_id,
                                                              const std::string& after_id,
                                                              int32_t limit) {
  absl::MutexLock lock(&mu_);
  auto q = stmts_->list_jobs.Use();
  q.Bind(1, after_id)
      .Bind(2, int64_t{state})
      .Bind(3, dataset_id)
      .BindScope(4, scope)
      .Bind(6, int64_t{limit > 0 ? limit : -1});
  return q.Protos<v1::Job>(0);
}

absl::Status SqliteJobStore::JobExistsLocked(const std::string& id) {
  auto q = stmts_->job_exists.Use();
  q.Bind(1, id);
  CRIRL_ASSIGN_OR_RETURN(const bool row, q.Step());
  if (!row) return absl::NotFoundError(absl::StrCat("job '", id, "' not found"));
  return absl::OkStatus();
}

absl::Status SqliteJobStore::DeleteJob(const std::string& id) {
  absl::MutexLock lock(&mu_);
  const absl::Status st = TransactionLocked([&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) -> absl::Status {
    CRIRL_RETURN_IF_ERROR(JobExistsLocked(id));
    for (Statement* s : {&stmts_->delete_events, &stmts_->delete_result, &stmts_->delete_job}) {
      auto q = s->Use();
      q.Bind(1, id);
      CRIRL_RETURN_IF_ERROR(q.Run());
    }
    return absl::OkStatus();
  });
  if (st.ok()) AfterDeleteLocked();
  return st;
}

// ------------------------------------------------------------ events

absl::Status SqliteJobStore::AppendEvent(const v1::JobEvent& event) {
  absl::MutexLock lock(&mu_);
  return TransactionLocked([&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) -> absl::Status {
    CRIRL_RETURN_IF_ERROR(JobExistsLocked(event.job_id()));
    return AppendEventLocked(event);
  });
}

absl::StatusOr<int64_t> SqliteJobStore::LastSequenceLocked(const std::string& job_id) {
  auto q = stmts_->last_seq.Use();
  q.Bind(1, job_id);
  CRIRL_ASSIGN_OR_RETURN(const bool row, q.Step());
  return row ? q.Int(0) : 0;
}

absl::Status SqliteJobStore::AppendEventLocked(const v1::JobEvent& event) {
  const std::string bytes = convert::SerializeDeterministic(event);
  CRIRL_ASSIGN_OR_RETURN(const int64_t last, LastSequenceLocked(event.job_id()));
  CRIRL_RETURN_IF_ERROR(CheckNextSequence(event, last));
  auto q = stmts_->insert_event.Use();
  q.Bind(1, event.job_id()).Bind(2, event.sequence()).BindBlob(3, bytes);
  return q.Run();
}

absl::StatusOr<std::vector<v1::JobEvent>> SqliteJobStore::ListEvents(const std::string& job_id,
                                                                     int64_t after_sequence) {
  absl::MutexLock lock(&mu_);
  CRIRL_RETURN_IF_ERROR(JobExistsLocked(job_id));
  auto q = stmts_->list_events.Use();
  q.Bind(1, job_id).Bind(2, after_sequence);
  return q.Protos<v1::JobEvent>(0);
}

// ------------------------------------------------------------ results

absl::Status SqliteJobStore::PutResult(const std::string& job_id,
                                       const v1::store::StoredResult& result) {
  absl::MutexLock lock(&mu_);
  return TransactionLocked([&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) -> absl::Status {
    CRIRL_RETURN_IF_ERROR(JobExistsLocked(job_id));
    return PutResultLocked(job_id, result);
  });
}

absl::Status SqliteJobStore::PutResultLocked(const std::string& job_id,
                                             const v1::store::StoredResult& result) {
  const std::string bytes = convert::SerializeDeterministic(result);
  auto q = stmts_->put_result.Use();
  q.Bind(1, job_id).BindBlob(2, bytes);
  return q.Run();
}

absl::StatusOr<v1::store::StoredResult> SqliteJobStore::GetResult(const std::string& job_id) {
  absl::MutexLock lock(&mu_);
  auto q = stmts_->get_result.Use();
  q.Bind(1, job_id);
  return q.OneProto<v1::store::StoredResult>(0, absl::StrCat("no result for job '", job_id, "'"));
}

// ------------------------------------------------------------ atomic updates and leases

absl::Status SqliteJobStore::CreateJob(const v1::Job& job, const std::string& message) {
  if (job.job_id().empty()) return absl::InvalidArgumentError("job_id: must not be empty");
  absl::MutexLock lock(&mu_);
  return TransactionLocked([&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) -> absl::Status {
    const absl::Status st = WriteJobRowLocked(stmts_->insert_job, job);
    if (absl::IsAlreadyExists(st)) {
      return absl::AlreadyExistsError(absl::StrCat("job '", job.job_id(), "' or request_id '",
                                                   job.request_id(), "' already exists"));
    }
    CRIRL_RETURN_IF_ERROR(st);
    return AppendEventLocked(MakeJobEvent(job, 1, message, ""));
  });
}

absl::StatusOr<v1::Job> SqliteJobStore::UpdateJob(const std::string& job_id,
                                                  const JobUpdate& update) {
  absl::MutexLock lock(&mu_);
  v1::Job job;
  CRIRL_RETURN_IF_ERROR(TransactionLocked([&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) -> absl::Status {
    CRIRL_ASSIGN_OR_RETURN(job, GetJobLocked(job_id));
    CRIRL_RETURN_IF_ERROR(leases_.CheckFence(job_id, job.state() == v1::JOB_STATE_RUNNING,
                                             update.fence, update.lease_token));
    std::string message = update.message;
    if (!update.mutate(&job, &message)) return absl::OkStatus();
    CRIRL_RETURN_IF_ERROR(PutJobLocked(job));
    CRIRL_ASSIGN_OR_RETURN(const int64_t last, LastSequenceLocked(job_id));
    CRIRL_RETURN_IF_ERROR(
        AppendEventLocked(MakeJobEvent(job, last + 1, message, update.summary_json)));
    if (update.result != nullptr) CRIRL_RETURN_IF_ERROR(PutResultLocked(job_id, *update.result));
    return absl::OkStatus();
  }));
  // After the commit, so a rolled-back write keeps the lease.
  if (job.state() != v1::JOB_STATE_RUNNING) leases_.Release(job_id);
  return job;
}

absl::StatusOr<std::optional<ClaimedJob>> SqliteJobStore::ClaimJob(const std::string& owner,
                                                                   absl::Duration ttl,
                                                                   const std::string& message) {
  absl::MutexLock lock(&mu_);
  std::optional<ClaimedJob> claimed;
  CRIRL_RETURN_IF_ERROR(TransactionLocked([&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) -> absl::Status {
    auto q = stmts_->oldest_in_state.Use();
    q.Bind(1, int64_t{v1::JOB_STATE_QUEUED});
    CRIRL_ASSIGN_OR_RETURN(const bool row, q.Step());
    if (!row) return absl::OkStatus();
    CRIRL_ASSIGN_OR_RETURN(v1::Job job, q.Proto<v1::Job>(0));
    job.set_state(v1::JOB_STATE_RUNNING);
    *job.mutable_start_time() = NowTimestamp();
    job.set_attempts(job.attempts() + 1);
    CRIRL_RETURN_IF_ERROR(PutJobLocked(job));
    CRIRL_ASSIGN_OR_RETURN(const int64_t last, LastSequenceLocked(job.job_id()));
    CRIRL_RETURN_IF_ERROR(AppendEventLocked(MakeJobEvent(job, last + 1, message, "")));
    claimed = ClaimedJob{std::move(job), Lease{}};
    return absl::OkStatus();
  }));
  if (claimed.has_value()) claimed->lease = leases_.Grant(claimed->job.job_id(), ttl);
  return claimed;
}

absl::StatusOr<bool> SqliteJobStore::RenewLease(const Lease& lease, absl::Duration ttl) {
  absl::MutexLock lock(&mu_);
  CRIRL_RETURN_IF_ERROR(leases_.CheckLive(lease));
  CRIRL_ASSIGN_OR_RETURN(const v1::Job job, GetJobLocked(lease.job_id));
  leases_.Extend(lease.job_id, ttl);
  return job.cancel_requested();
}

absl::StatusOr<std::vector<Lease>> SqliteJobStore::ListExpiredLeases(int32_t limit) {
  absl::MutexLock lock(&mu_);
  auto q = stmts_->ids_in_state.Use();
  q.Bind(1, int64_t{v1::JOB_STATE_RUNNING});
  std::vector<Lease> out;
  const absl::Time now = absl::Now();
  while (static_cast<int32_t>(out.size()) < limit) {
    CRIRL_ASSIGN_OR_RETURN(const bool row, q.Step());
    if (!row) break;
    if (std::optional<Lease> expired = leases_.Expired(q.Text(0), now)) out.push_back(*expired);
  }
  return out;
}

absl::StatusOr<std::map<v1::JobState, int64_t>> SqliteJobStore::CountJobs() {
  absl::MutexLock lock(&mu_);
  auto q = stmts_->count_jobs.Use();
  std::map<v1::JobState, int64_t> out;
  while (true) {
    CRIRL_ASSIGN_OR_RETURN(const bool row, q.Step());
    if (!row) break;
    out[static_cast<v1::JobState>(q.Int(0))] = q.Int(1);
  }
  return out;
}

}  // namespace crirl::jobs
