// Durable storage of datasets, jobs, job events and results, behind an
// interface with two implementations: the embedded SQLite store
// (sqlite_job_store.h, one process) and the PostgreSQL store
// (pg_job_store.h, N replicas on one database). Transport-free: messages are
// the protobuf types of proto/crirl/v1 (no gRPC).
//
// The second half of the interface ("Atomic job updates and leases") is what
// lets several replicas share one store: the store itself is the queue
// (ClaimJob), a claimed job is held under a lease that its replica renews
// (RenewLease) and that expires when the replica dies or loses the database
// (ListExpiredLeases), and every write of a running job is fenced by its
// lease token, so a replica whose lease expired cannot overwrite the work of
// the replica that took the job over.
#ifndef CRIRL_SERVER_JOBS_JOB_STORE_H_
#define CRIRL_SERVER_JOBS_JOB_STORE_H_

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "crirl/v1/crirl.pb.h"
#include "crirl/v1/store.pb.h"

namespace crirl::jobs {

// A claim on a RUNNING job: `token` is unique per claim (a new claim of the
// same job gets a new token), so it fences writes of an older claim.
struct Lease {
  std::string job_id;
  int64_t token = 0;
};

// What a fenced write requires of the stored job.
enum class Fence {
  kNone,          // nothing: cancel, delete, submit
  kLeaseHeld,     // RUNNING under `lease_token`, lease not expired
  kLeaseExpired,  // RUNNING under `lease_token` (0: under no lease), lease expired
};

// One atomic read-modify-write of a job row (JobStore::UpdateJob).
struct JobUpdate {
  // Called on the stored job, locked for the transaction, with `message`
  // holding update.message (mutate may replace it: the message can depend
  // on the row); returns false to leave the job (and the event log)
  // unchanged. Must not call the store.
  std::function<bool(v1::Job* job, std::string* message)> mutate;
  // The event appended when mutate returns true (state, phase and progress
  // are taken from the updated job; sequence = last + 1).
  std::string message;
  std::string summary_json;
  // Stored in the same transaction when set (borrowed).
  const v1::store::StoredResult* result = nullptr;
  Fence fence = Fence::kNone;
  int64_t lease_token = 0;
};

struct ClaimedJob {
  v1::Job job;  // RUNNING, attempts incremented, start_time set
  Lease lease;
};

// The event a store appends for `job` (time = now).
v1::JobEvent MakeJobEvent(const v1::Job& job, int64_t sequence, const std::string& message,
                          const std::string& summary_json);

// The sequence rule of every store's AppendEvent, given the job's last
// stored sequence (0 before the first event): OK for last + 1,
// ALREADY_EXISTS for last (a retried append), FAILED_PRECONDITION otherwise.
absl::Status CheckNextSequence(const v1::JobEvent& event, int64_t last);

// Which tenant's rows a call sees. A tenant scope sees the rows whose
// `tenant` field equals it; All() (the admin role, and the job runner) sees
// every tenant's. tenant() is the caller's own tenant in both cases: new
// rows are written under it and request ids are looked up in it. Rows
// written before tenants existed have tenant "" (the tenant of a server
// without --auth_tokens_file).
class Scope {
 public:
  static Scope Tenant(std::string tenant) { return Scope(std::move(tenant), false); }
  static Scope All(std::string own_tenant = "") { return Scope(std::move(own_tenant), true); }
  bool all() const { return all_; }
  const std::string& tenant() const { return tenant_; }
  bool Admits(const std::string& row_tenant) const { return all_ || row_tenant == tenant_; }

 private:
  Scope(std::string tenant, bool all) : tenant_(std::move(tenant)), all_(all) {}
  std::string tenant_;
  bool all_;
};

// Tenancy contract (every implementation): datasets are keyed by
// (tenant, dataset_id), so two tenants uploading the same content hold two
// rows with the same content id; jobs carry job.tenant() and request_ids are
// unique per tenant. A row outside the scope is NOT_FOUND, exactly as if it
// did not exist.
class JobStore {
 public:
  virtual ~JobStore() = default;

  // Datasets are immutable and keyed by (info.tenant(), content id).
  // Returns true if stored, false if this tenant already held a dataset
  // with this id (nothing written). Fills info.create_time (now) when it is
  // unset.
  virtual absl::StatusOr<bool> PutDataset(const v1::DatasetInfo& info,
                                          const v1::store::DatasetContent& content) = 0;
  // PutDataset of content already serialised (deterministically: the bytes
  // convert::DatasetBuilder::FinishBytes returns), so that an upload is not
  // held as a message and a second serialised copy. The default parses the
  // bytes and calls PutDataset (DataLoss if they do not parse).
  virtual absl::StatusOr<bool> PutSerializedDataset(const v1::DatasetInfo& info,
                                                    std::string_view content_bytes);
  // With Scope::All() and several tenants' copies: the first by tenant.
  virtual absl::StatusOr<v1::DatasetInfo> GetDatasetInfo(const Scope& scope,
                                                         const std::string& id) = 0;
  // Content is addressed by its sha-256, so every tenant's copy is the same
  // bytes: unscoped (the job runner reads it; handlers check the scope with
  // GetDatasetInfo first).
  virtual absl::StatusOr<v1::store::DatasetContent> GetDatasetContent(const std::string& id) = 0;
  // Datasets ordered by (id, tenant), strictly after (after_id,
  // after_tenant) ("", "" = from the start): a page that ends inside one id's
  // copies (Scope::All(), several tenants) resumes at the next copy. limit
  // <= 0 means no limit.
  virtual absl::StatusOr<std::vector<v1::DatasetInfo>> ListDatasets(
      const Scope& scope, const std::string& after_id, const std::string& after_tenant,
      int32_t limit) = 0;
  // Deletes the scope's copies (Scope::All(): every tenant's). NotFound if
  // none; FAILED_PRECONDITION while a queued/running job in the scope uses it.
  virtual absl::Status DeleteDataset(const Scope& scope, const std::string& id) = 0;

  // Inserts or replaces the job (keyed by job_id). request_id, when not
  // empty, is unique within job.tenant(): AlreadyExists if another job of
  // the tenant holds it.
  virtual absl::Status PutJob(const v1::Job& job) = 0;
  // Job ids are globally unique: unscoped (the job manager checks
  // job.tenant() against the caller's scope).
  virtual absl::StatusOr<v1::Job> GetJob(const std::string& id) = 0;
  // The tenant's job holding request_id (request ids are per tenant).
  virtual absl::StatusOr<std::optional<v1::Job>> FindJobByRequestId(
      const std::string& tenant, const std::string& request_id) = 0;
  // Jobs in the scope ordered by job_id, strictly after `after_id`; state
  // UNSPECIFIED and empty dataset_id match all; limit <= 0 means no limit.
  virtual absl::StatusOr<std::vector<v1::Job>> ListJobs(const Scope& scope, v1::JobState state,
                                                        const std::string& dataset_id,
                                                        const std::string& after_id,
                                                        int32_t limit) = 0;
  // Deletes the job, its events and its result. NotFound if absent.
  virtual absl::Status DeleteJob(const std::string& id) = 0;

  // Events of a job, sequence numbers strictly increasing from 1
  // (CheckNextSequence). NotFound for an unknown job.
  virtual absl::Status AppendEvent(const v1::JobEvent& event) = 0;
  virtual absl::StatusOr<std::vector<v1::JobEvent>> ListEvents(const std::string& job_id,
                                                               int64_t after_sequence) = 0;

  // NotFound for an unknown job. Replaces an earlier result.
  virtual absl::Status PutResult(const std::string& job_id,
                                 const v1::store::StoredResult& result) = 0;
  virtual absl::StatusOr<v1::store::StoredResult> GetResult(const std::string& job_id) = 0;

  // ------------------------------------------------ atomic job updates and leases

  // Inserts a new job and its first event (sequence 1, `message`) in one
  // transaction. AlreadyExists if the id, or the request_id within
  // job.tenant(), is taken.
  virtual absl::Status CreateJob(const v1::Job& job, const std::string& message) = 0;
  // Reads the job with a row lock, applies update.mutate and, when it
  // returns true, writes the job, appends its event and stores the result,
  // all in one transaction. A job leaving RUNNING drops its lease. NotFound
  // for an unknown job; FailedPrecondition ("lease ... lost") when the fence
  // does not hold (nothing written). Returns the stored job.
  virtual absl::StatusOr<v1::Job> UpdateJob(const std::string& job_id,
                                            const JobUpdate& update) = 0;
  // Claims the oldest QUEUED job (by id) for `owner` under a new lease of
  // `ttl`: RUNNING, attempts + 1, start_time now, event `message`. Several
  // replicas claiming at once never get the same job. nullopt when nothing
  // is queued.
  virtual absl::StatusOr<std::optional<ClaimedJob>> ClaimJob(const std::string& owner,
                                                             absl::Duration ttl,
                                                             const std::string& message) = 0;
  // Extends a held lease to now + ttl and returns the job's
  // cancel_requested (how a cancel reaches the replica running the job).
  // FailedPrecondition when the lease is no longer held (expired, or the
  // job was re-queued or finished).
  virtual absl::StatusOr<bool> RenewLease(const Lease& lease, absl::Duration ttl) = 0;
  // RUNNING jobs whose lease has expired (or that have none), oldest first,
  // at most `limit`; re-queue them with UpdateJob and Fence::kLeaseExpired.
  virtual absl::StatusOr<std::vector<Lease>> ListExpiredLeases(int32_t limit) = 0;
  // Number of jobs in each state (states without jobs are absent).
  virtual absl::StatusOr<std::map<v1::JobState, int64_t>> CountJobs() = 0;
};

// The override of every JobStore method, for the class body of a store
// (SqliteJobStore, PgJobStore): the list is written once, next to the
// interface it must match, so a method added above is declared in every
// store by adding it here. The contract is the interface's; a store's header
// says only where it differs or what it adds.
#define CRIRL_JOB_STORE_OVERRIDES                                                          \
  absl::StatusOr<bool> PutDataset(const ::crirl::v1::DatasetInfo& info,                   \
                                  const ::crirl::v1::store::DatasetContent& content)       \
      override;                                                                            \
  absl::StatusOr<bool> PutSerializedDataset(const ::crirl::v1::DatasetInfo& info,          \
                                            std::string_view content_bytes) override;      \
  absl::StatusOr<::crirl::v1::DatasetInfo> GetDatasetInfo(const ::crirl::jobs::Scope& scope, \
                                                          const std::string& id) override; \
  absl::StatusOr<::crirl::v1::store::DatasetContent> GetDatasetContent(const std::string& id) \
      override;                                                                            \
  absl::StatusOr<std::vector<::crirl::v1::DatasetInfo>> ListDatasets(                      \
      const ::crirl::jobs::Scope& scope, const std::string& after_id,                      \
      const std::string& after_tenant, int32_t limit) override;                            \
  absl::Status DeleteDataset(const ::crirl::jobs::Scope& scope, const std::string& id)     \
      override;                                                                            \
  absl::Status PutJob(const ::crirl::v1::Job& job) override;                               \
  absl::StatusOr<::crirl::v1::Job> GetJob(const std::string& id) override;                 \
  absl::StatusOr<std::optional<::crirl::v1::Job>> FindJobByRequestId(                      \
      const std::string& tenant, const std::string& request_id) override;                  \
  absl::StatusOr<std::vector<::crirl::v1::Job>> ListJobs(                                  \
      const ::crirl::jobs::Scope& scope, ::crirl::v1::JobState state,                      \
      const std::string& dataset_id, const std::string& after_id, int32_t limit) override; \
  absl::Status DeleteJob(const std::string& id) override;                                  \
  absl::Status AppendEvent(const ::crirl::v1::JobEvent& event) override;                   \
  absl::StatusOr<std::vector<::crirl::v1::JobEvent>> ListEvents(const std::string& job_id, \
                                                                int64_t after_sequence)    \
      override;                                                                            \
  absl::Status PutResult(const std::string& job_id,                                        \
                         const ::crirl::v1::store::StoredResult& result) override;         \
  absl::StatusOr<::crirl::v1::store::StoredResult> GetResult(const std::string& job_id)    \
      override;                                                                            \
  absl::Status CreateJob(const ::crirl::v1::Job& job, const std::string& message) override; \
  absl::StatusOr<::crirl::v1::Job> UpdateJob(const std::string& job_id,                    \
                                             const ::crirl::jobs::JobUpdate& update)       \
      override;                                                                            \
  absl::StatusOr<std::optional<::crirl::jobs::ClaimedJob>> ClaimJob(                       \
      const std::string& owner, absl::Duration ttl, const std::string& message) override;  \
  absl::StatusOr<bool> RenewLease(const ::crirl::jobs::Lease& lease, absl::Duration ttl)   \
      override;                                                                            \
  absl::StatusOr<std::vector<::crirl::jobs::Lease>> ListExpiredLeases(int32_t limit)       \
      override;                                                                            \
  absl::StatusOr<std::map<::crirl::v1::JobState, int64_t>> CountJobs() override

}  // namespace crirl::jobs

#endif  // CRIRL_SERVER_JOBS_JOB_STORE_H_
