// The PostgreSQL store's queries: migrations at Open, datasets (chunked),
// jobs, events, results, and the claim/lease queries that make replicas
// safe (JobStore, job_store.h). The schema and statements are in
// pg_schema.cc, the connection pool and row helpers in pg_connection.cc.
#include "server/jobs/pg_job_store.h"

#include <google/protobuf/io/coded_stream.h>
#include <google/protobuf/io/zero_copy_stream_impl_lite.h>

#include <algorithm>
#include <cstring>
#include <exception>
#include <functional>
#include <pqxx/pqxx>
#include <utility>

#include "absl/base/thread_annotations.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/clock.h"
#include "core/base/status_macros.h"
#include "proto/convert/content_id.h"
#include "server/jobs/pg_connection.h"
#include "server/jobs/pg_schema.h"

namespace crirl::jobs {

using pg_internal::AppendNextEvent;
using pg_internal::Bytes;
using pg_internal::ChunkReader;
using pg_internal::ChunkWriter;
using pg_internal::FromException;
using pg_internal::kMigrationLockKey;
using pg_internal::kMigrations;
using pg_internal::LockedJob;
using pg_internal::LockJob;
using pg_internal::Micros;
using pg_internal::Parse;
using pg_internal::WithConnection;
using pg_internal::WriteJobRow;

absl::Status PgJobStoreOptions::Validate() const {
  if (dsn.empty()) return absl::InvalidArgumentError("dsn: required");
  if (max_connections < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("max_connections: ", max_connections, " must be >= 1"));
  }
  if (lock_timeout < absl::Milliseconds(1) || idle_in_transaction_timeout < absl::Milliseconds(1)) {
    return absl::InvalidArgumentError(
        "lock_timeout, idle_in_transaction_timeout: must be >= 1ms");
  }
  return absl::OkStatus();
}

PgJobStore::PgJobStore(std::unique_ptr<PgConnectionPool> pool) : pool_(std::move(pool)) {}
PgJobStore::~PgJobStore() = default;

absl::StatusOr<std::unique_ptr<PgJobStore>> PgJobStore::Open(const PgJobStoreOptions& options) {
  CRIRL_RETURN_IF_ERROR(options.Validate());
  std::unique_ptr<PgJobStore> store(new PgJobStore(std::make_unique<PgConnectionPool>(options)));
  CRIRL_RETURN_IF_ERROR(WithConnection(store->pool_.get(), "migrate", [](pqxx::connection& c) -> absl::Status {
    pqxx::work txn(c);
    txn.exec0("SET LOCAL client_min_messages = warning");
    txn.exec_params("SELECT pg_advisory_xact_lock($1)", kMigrationLockKey);
    txn.exec0(
        "CREATE TABLE IF NOT EXISTS schema_migrations ("
        " version INTEGER PRIMARY KEY, applied TIMESTAMPTZ NOT NULL DEFAULT now())");
    const int version =
        txn.exec1("SELECT COALESCE(MAX(version), 0) FROM schema_migrations")[0].as<int>();
    if (version > kSchemaVersion) {
      return absl::FailedPreconditionError(
          absl::StrCat("database has schema version ", version, ", newer than the supported ",
                       kSchemaVersion, "; upgrade this server"));
    }
    for (int v = version + 1; v <= kSchemaVersion; ++v) {
      txn.exec0(kMigrations[v - 1]);
      txn.exec_params0("INSERT INTO schema_migrations (version) VALUES ($1)", v);
    }
    txn.commit();
    return absl::OkStatus();
  }));
  return store;
}

// ------------------------------------------------------------ datasets

namespace {

// PutDataset's transaction: the info row (skipped, false, when the tenant
// already holds the id), then `write` fills the chunk rows (false if the
// content could not be serialised).
absl::StatusOr<bool> PutDatasetRows(PgConnectionPool* pool, const v1::DatasetInfo& info,
                                    const std::function<int64_t()>& size,
                                    const std::function<bool(ChunkWriter*)>& write) {
  if (info.dataset_id().empty()) {
    return absl::InvalidArgumentError("dataset_id: must not be empty");
  }
  v1::DatasetInfo stored = info;
  if (!stored.has_create_time()) {
    const int64_t ns = absl::ToUnixNanos(absl::Now());
    stored.mutable_create_time()->set_seconds(ns / 1000000000);
    stored.mutable_create_time()->set_nanos(static_cast<int32_t>(ns % 1000000000));
  }
  bool created = false;
  CRIRL_RETURN_IF_ERROR(WithConnection(pool, "put dataset", [&](pqxx::connection& c) -> absl::Status {
    pqxx::work txn(c);
    // Waits for a concurrent upload of the same id to commit, then skips.
    const pqxx::result r =
        txn.exec_prepared("put_dataset", stored.tenant(), stored.dataset_id(),
                          Bytes(convert::SerializeDeterministic(stored)), size());
    if (r.affected_rows() == 0) return absl::OkStatus();
    ChunkWriter writer(&txn, stored.tenant(), stored.dataset_id());
    const bool serialized = write(&writer);
    const int32_t chunks = writer.Finish();
    if (!serialized) return absl::InternalError("cannot serialise the dataset content");
    txn.exec_prepared0("set_chunks", stored.tenant(), stored.dataset_id(), chunks);
    txn.commit();
    created = true;
    return absl::OkStatus();
  }));
  return created;
}

}  // namespace

absl::StatusOr<bool> PgJobStore::PutDataset(const v1::DatasetInfo& info,
                                            const v1::store::DatasetContent& content) {
  return PutDatasetRows(
      pool_.get(), info,
      [&] { return static_cast<int64_t>(content.ByteSizeLong()); },  // also caches sizes
      [&](ChunkWriter* writer) {
        google::protobuf::io::CopyingOutputStreamAdaptor adaptor(writer, 1 << 16);
        google::protobuf::io::CodedOutputStream coded(&adaptor);
        coded.SetSerializationDeterministic(true);
        return content.SerializeToCodedStream(&coded);
        // the coded stream hands its last bytes to the adaptor on destruction
      });
}

absl::StatusOr<bool> PgJobStore::PutSerializedDataset(const v1::DatasetInfo& info,
                                                      std::string_view content_bytes) {
  return PutDatasetRows(
      pool_.get(), info, [&] { return static_cast<int64_t>(content_bytes.size()); },
      [&](ChunkWriter* writer) {
        for (size_t at = 0; at < content_bytes.size();) {
          const size_t n = std::min<size_t>(content_bytes.size() - at, size_t{1} << 30);
          if (!writer->Write(content_bytes.data() + at, static_cast<int>(n))) return false;
          at += n;
        }
        return true;
      });
}

absl::StatusOr<v1::DatasetInfo> PgJobStore::GetDatasetInfo(const Scope& scope,
                                                            const std::string& id) {
  v1::DatasetInfo info;
  CRIRL_RETURN_IF_ERROR(WithConnection(pool_.get(), "get dataset", [&](pqxx::connection& c) -> absl::Status {
    pqxx::work txn(c);
    const pqxx::result r = txn.exec_prepared("get_dataset_info", id, scope.all(), scope.tenant());
    if (r.empty()) return absl::NotFoundError(absl::StrCat("dataset '", id, "' not found"));
    CRIRL_ASSIGN_OR_RETURN(info, Parse<v1::DatasetInfo>(r[0][0]));
    return absl::OkStatus();
  }));
  return info;
}

absl::StatusOr<v1::store::DatasetContent> PgJobStore::GetDatasetContent(const std::string& id) {
  v1::store::DatasetContent content;
  CRIRL_RETURN_IF_ERROR(
      WithConnection(pool_.get(), "get dataset content", [&](pqxx::connection& c) -> absl::Status {
        pqxx::work txn(c);
        // Every tenant's copy holds the same bytes (the id is their sha-256).
        const pqxx::result r = txn.exec_prepared("get_dataset_info", id, true, "");
        if (r.empty()) return absl::NotFoundError(absl::StrCat("dataset '", id, "' not found"));
        ChunkReader reader(&txn, r[0][2].as<std::string>(), id, r[0][1].as<int32_t>());
        google::protobuf::io::CopyingInputStreamAdaptor adaptor(&reader, 1 << 16);
        const bool parsed = content.ParseFromZeroCopyStream(&adaptor);
        if (reader.error()) std::rethrow_exception(reader.error());
        if (!parsed || reader.missing()) {
          return absl::DataLossError(
              absl::StrCat("cannot parse the stored content of dataset '", id, "'"));
        }
        return absl::OkStatus();
      }));
  return content;
}

absl::StatusOr<std::vector<v1::DatasetInfo>> PgJobStore::ListDatasets(
    const Scope& scope, const std::string& after_id, const std::string& after_tenant,
    int32_t limit) {
  std::vector<v1::DatasetInfo> out;
  CRIRL_RETURN_IF_ERROR(WithConnection(pool_.get(), "list datasets", [&](pqxx::connection& c) -> absl::Status {
    pqxx::work txn(c);
    const pqxx::result r = txn.exec_prepared("list_datasets", after_id, scope.all(), scope.tenant(),
                                             int64_t{limit > 0 ? limit : INT32_MAX}, after_tenant);
    for (const pqxx::row& row : r) {
      CRIRL_ASSIGN_OR_RETURN(v1::DatasetInfo info, Parse<v1::DatasetInfo>(row[0]));
      out.push_back(std::move(info));
    }
    return absl::OkStatus();
  }));
  return out;
}

absl::Status PgJobStore::DeleteDataset(const Scope& scope, const std::string& id) {
  return WithConnection(pool_.get(), "delete dataset", [&](pqxx::connection& c) -> absl::Status {
    pqxx::work txn(c);
    if (txn.exec_prepared("lock_dataset", id, scope.all(), scope.tenant()).empty()) {
      return absl::NotFoundError(absl::StrCat("dataset '", id, "' not found"));
    }
    const pqxx::row active =
        txn.exec_prepared1("active_jobs_of_dataset", id, int64_t{v1::JOB_STATE_QUEUED},
                           int64_t{v1::JOB_STATE_RUNNING}, scope.all(), scope.tenant());
    if (active[0].as<int64_t>() > 0) {
      return absl::FailedPreconditionError(absl::StrCat(
          "dataset '", id, "' is used by ", active[0].as<int64_t>(),
          " queued or running job(s) (e.g. ", active[1].as<std::string>(), "); cancel them first"));
    }
    txn.exec_prepared0("delete_dataset", id, scope.all(), scope.tenant());
    txn.commit();
    return absl::OkStatus();
  });
}

// ------------------------------------------------------------ jobs

absl::Status PgJobStore::PutJob(const v1::Job& job) {
  if (job.job_id().empty()) return absl::InvalidArgumentError("job_id: must not be empty");
  absl::Status st = WithConnection(pool_.get(), "put job", [&](pqxx::connection& c) -> absl::Status {
    pqxx::work txn(c);
    WriteJobRow(txn, "put_job", job);
    txn.commit();
    return absl::OkStatus();
  });
  if (absl::IsAlreadyExists(st)) {
    return absl::AlreadyExistsError(
        absl::StrCat("request_id '", job.request_id(), "' is already used by another job"));
  }
  return st;
}

absl::StatusOr<v1::Job> PgJobStore::GetJob(const std::string& id) {
  v1::Job job;
  CRIRL_RETURN_IF_ERROR(WithConnection(pool_.get(), "get job", [&](pqxx::connection& c) -> absl::Status {
    pqxx::work txn(c);
    const pqxx::result r = txn.exec_prepared("get_job", id);
    if (r.empty()) return absl::NotFoundError(absl::StrCat("job '", id, "' not found"));
    CRIRL_ASSIGN_OR_RETURN(job, Parse<v1::Job>(r[0][0]));
    return absl::OkStatus();
  }));
  return job;
}

absl::StatusOr<std::optional<v1::Job>> PgJobStore::FindJobByRequestId(
    const std::string& tenant, const std::string& request_id) {
  std::optional<v1::Job> job;
  if (request_id.empty()) return job;
  CRIRL_RETURN_IF_ERROR(WithConnection(pool_.get(), "find job", [&](pqxx::connection& c) -> absl::Status {
    pqxx::work txn(c);
    const pqxx::result r = txn.exec_prepared("find_job_by_request", tenant, request_id);
    if (r.empty()) return absl::OkStatus();
    CRIRL_ASSIGN_OR_RETURN(job, Parse<v1::Job>(r[0][0]));
    return absl::OkStatus();
  }));
  return job;
}

absl::StatusOr<std::vector<v1::Job>> PgJobStore::ListJobs(const Scope& scope, v1::JobState state,
                                                          const std::string& dataset_id,
                                                          const std::string& after_id,
                                                          int32_t limit) {
  std::vector<v1::Job> out;
  CRIRL_RETURN_IF_ERROR(WithConnection(pool_.get(), "list jobs", [&](pqxx::connection& c) -> absl::Status {
    pqxx::work txn(c);
    const pqxx::result r =
        txn.exec_prepared("list_jobs", after_id, int64_t{state}, dataset_id, scope.all(),
                          scope.tenant(), int64_t{limit > 0 ? limit : INT32_MAX});
    for (const pqxx::row& row : r) {
      CRIRL_ASSIGN_OR_RETURN(v1::Job job, Parse<v1::Job>(row[0]));
      out.push_back(std::move(job));
    }
    return absl::OkStatus();
  }));
  return out;
}

absl::Status PgJobStore::DeleteJob(const std::string& id) {
  return WithConnection(pool_.get(), "delete job", [&](pqxx::connection& c) -> absl::Status {
    pqxx::work txn(c);
    // Events and the result go with the row (ON DELETE CASCADE).
    if (txn.exec_prepared("delete_job", id).affected_rows() == 0) {
      return absl::NotFoundError(absl::StrCat("job '", id, "' not found"));
    }
    txn.commit();
    return absl::OkStatus();
  });
}

// ------------------------------------------------------------ events

absl::Status PgJobStore::AppendEvent(const v1::JobEvent& event) {
  return WithConnection(pool_.get(), "append event", [&](pqxx::connection& c) -> absl::Status {
    pqxx::work txn(c);
    CRIRL_ASSIGN_OR_RETURN(const std::optional<LockedJob> locked, LockJob(txn, event.job_id()));
    if (!locked.has_value()) {
      return absl::NotFoundError(absl::StrCat("job '", event.job_id(), "' not found"));
    }
    const int64_t last = txn.exec_prepared1("last_seq", event.job_id())[0].as<int64_t>();
    CRIRL_RETURN_IF_ERROR(CheckNextSequence(event, last));
    txn.exec_prepared0("insert_event", event.job_id(), event.sequence(),
                       Bytes(convert::SerializeDeterministic(event)));
    txn.commit();
    return absl::OkStatus();
  });
}

absl::StatusOr<std::vector<v1::JobEvent>> PgJobStore::ListEvents(const std::string& job_id,
                                                                 int64_t after_sequence) {
  std::vector<v1::JobEvent> out;
  CRIRL_RETURN_IF_ERROR(WithConnection(pool_.get(), "list events", [&](pqxx::connection& c) -> absl::Status {
    pqxx::work txn(c);
    if (txn.exec_prepared("get_job", job_id).empty()) {
      return absl::NotFoundError(absl::StrCat("job '", job_id, "' not found"));
    }
    const pqxx::result r = txn.exec_prepared("list_events", job_id, after_sequence);
    for (const pqxx::row& row : r) {
      CRIRL_ASSIGN_OR_RETURN(v1::JobEvent event, Parse<v1::JobEvent>(row[0]));
      out.push_back(std::move(event));
    }
    return absl::OkStatus();
  }));
  return out;
}

// ------------------------------------------------------------ results

absl::Status PgJobStore::PutResult(const std::string& job_id,
                                   const v1::store::StoredResult& result) {
  return WithConnection(pool_.get(), "put result", [&](pqxx::connection& c) -> absl::Status {
    pqxx::work txn(c);
    if (txn.exec_prepared("get_job", job_id).empty()) {
      return absl::NotFoundError(absl::StrCat("job '", job_id, "' not found"));
    }
    txn.exec_prepared0("put_result", job_id, Bytes(convert::SerializeDeterministic(result)));
    txn.commit();
    return absl::OkStatus();
  });
}

absl::StatusOr<v1::store::StoredResult> PgJobStore::GetResult(const std::string& job_id) {
  v1::store::StoredResult result;
  CRIRL_RETURN_IF_ERROR(WithConnection(pool_.get(), "get result", [&](pqxx::connection& c) -> absl::Status {
    pqxx::work txn(c);
    const pqxx::result r = txn.exec_prepared("get_result", job_id);
    if (r.empty()) return absl::NotFoundError(absl::StrCat("no result for job '", job_id, "'"));
    CRIRL_ASSIGN_OR_RETURN(result, Parse<v1::store::StoredResult>(r[0][0]));
    return absl::OkStatus();
  }));
  return result;
}

// ------------------------------------------------------------ atomic updates and leases

absl::Status PgJobStore::CreateJob(const v1::Job& job, const std::string& message) {
  if (job.job_id().empty()) return absl::InvalidArgumentError("job_id: must not be empty");
  absl::Status st = WithConnection(pool_.get(), "create job", [&](pqxx::connection& c) -> absl::Status {
    pqxx::work txn(c);
    WriteJobRow(txn, "insert_job", job);
    const v1::JobEvent event = MakeJobEvent(job, 1, message, "");
    txn.exec_prepared0("insert_event", job.job_id(), int64_t{1},
                       Bytes(convert::SerializeDeterministic(event)));
    txn.commit();
    return absl::OkStatus();
  });
  if (absl::IsAlreadyExists(st)) {
    return absl::AlreadyExistsError(absl::StrCat("job '", job.job_id(), "' or request_id '",
                                                 job.request_id(), "' already exists"));
  }
  return st;
}

absl::StatusOr<v1::Job> PgJobStore::UpdateJob(const std::string& job_id,
                                              const JobUpdate& update) {
  v1::Job job;
  CRIRL_RETURN_IF_ERROR(WithConnection(pool_.get(), "update job", [&](pqxx::connection& c) -> absl::Status {
    pqxx::work txn(c);
    CRIRL_ASSIGN_OR_RETURN(std::optional<LockedJob> locked, LockJob(txn, job_id));
    if (!locked.has_value()) return absl::NotFoundError(absl::StrCat("job '", job_id, "' not found"));
    job = std::move(locked->job);
    if (update.fence != Fence::kNone) {
      const bool running = job.state() == v1::JOB_STATE_RUNNING;
      const bool ok = running && locked->lease_token == update.lease_token &&
                      (update.fence == Fence::kLeaseHeld ? !locked->lease_expired
                                                         : locked->lease_expired);
      if (!ok) {
        return absl::FailedPreconditionError(absl::StrCat(
            "lease ", update.lease_token, " of job '", job_id, "' lost (",
            running ? (locked->lease_token == update.lease_token ? "expired" : "claimed again")
                    : "job no longer running",
            ")"));
      }
    }
    std::string message = update.message;
    if (!update.mutate(&job, &message)) return absl::OkStatus();
    const bool keep_lease = job.state() == v1::JOB_STATE_RUNNING;
    txn.exec_prepared0("write_job", job_id, int64_t{job.state()}, int64_t{job.attempts()},
                       Bytes(convert::SerializeDeterministic(job)), keep_lease);
    AppendNextEvent(txn, job, message, update.summary_json);
    if (update.result != nullptr) {
      txn.exec_prepared0("put_result", job_id,
                         Bytes(convert::SerializeDeterministic(*update.result)));
    }
    txn.commit();
    return absl::OkStatus();
  }));
  return job;
}

absl::StatusOr<std::optional<ClaimedJob>> PgJobStore::ClaimJob(const std::string& owner,
                                                               absl::Duration ttl,
                                                               const std::string& message) {
  std::optional<ClaimedJob> claimed;
  CRIRL_RETURN_IF_ERROR(WithConnection(pool_.get(), "claim job", [&](pqxx::connection& c) -> absl::Status {
    pqxx::work txn(c);
    const pqxx::result r = txn.exec_prepared("claim_next", int64_t{v1::JOB_STATE_QUEUED});
    if (r.empty()) return absl::OkStatus();
    const std::string id = r[0][0].as<std::string>();
    CRIRL_ASSIGN_OR_RETURN(v1::Job job, Parse<v1::Job>(r[0][1]));
    job.set_state(v1::JOB_STATE_RUNNING);
    const int64_t ns = absl::ToUnixNanos(absl::Now());
    job.mutable_start_time()->set_seconds(ns / 1000000000);
    job.mutable_start_time()->set_nanos(static_cast<int32_t>(ns % 1000000000));
    job.set_attempts(job.attempts() + 1);
    const pqxx::row lease =
        txn.exec_prepared1("take_lease", id, int64_t{job.state()}, int64_t{job.attempts()},
                           Bytes(convert::SerializeDeterministic(job)), owner, Micros(ttl));
    AppendNextEvent(txn, job, message, "");
    txn.commit();
    claimed = ClaimedJob{std::move(job), Lease{id, lease[0].as<int64_t>()}};
    return absl::OkStatus();
  }));
  return claimed;
}

absl::StatusOr<bool> PgJobStore::RenewLease(const Lease& lease, absl::Duration ttl) {
  bool cancel = false;
  CRIRL_RETURN_IF_ERROR(WithConnection(pool_.get(), "renew lease", [&](pqxx::connection& c) -> absl::Status {
    pqxx::work txn(c);
    const pqxx::result r = txn.exec_prepared("renew_lease", lease.job_id, lease.token,
                                             Micros(ttl), int64_t{v1::JOB_STATE_RUNNING});
    if (r.empty()) {
      return absl::FailedPreconditionError(
          absl::StrCat("lease ", lease.token, " of job '", lease.job_id, "' lost"));
    }
    CRIRL_ASSIGN_OR_RETURN(const v1::Job job, Parse<v1::Job>(r[0][0]));
    txn.commit();
    cancel = job.cancel_requested();
    return absl::OkStatus();
  }));
  return cancel;
}

absl::StatusOr<std::vector<Lease>> PgJobStore::ListExpiredLeases(int32_t limit) {
  std::vector<Lease> out;
  CRIRL_RETURN_IF_ERROR(WithConnection(pool_.get(), "expired leases", [&](pqxx::connection& c) -> absl::Status {
    pqxx::work txn(c);
    const pqxx::result r =
        txn.exec_prepared("expired_leases", int64_t{v1::JOB_STATE_RUNNING}, int64_t{limit});
    for (const pqxx::row& row : r) out.push_back(Lease{row[0].as<std::string>(), row[1].as<int64_t>()});
    return absl::OkStatus();
  }));
  return out;
}

absl::StatusOr<std::map<v1::JobState, int64_t>> PgJobStore::CountJobs() {
  std::map<v1::JobState, int64_t> out;
  CRIRL_RETURN_IF_ERROR(WithConnection(pool_.get(), "count jobs", [&](pqxx::connection& c) -> absl::Status {
    pqxx::work txn(c);
    for (const pqxx::row& row : txn.exec_prepared("count_jobs")) {
      out[static_cast<v1::JobState>(row[0].as<int>())] = row[1].as<int64_t>();
    }
    return absl::OkStatus();
  }));
  return out;
}

}  // namespace crirl::jobs
