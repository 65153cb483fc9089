// JobStore on PostgreSQL (libpqxx), shared by N stateless crirl_server
// replicas.
//
// Queue and leases: ClaimJob takes the oldest QUEUED job with
// `SELECT ... FOR UPDATE SKIP LOCKED`, so concurrent claims on any number of
// replicas never get the same row and never wait for each other. A claim
// stores (lease_owner, lease_token from a sequence, lease_expires) on the
// job row; lease times use the database clock (clock_timestamp()), so the
// replicas' clocks do not matter. Every write of a running job checks the
// token and the expiry inside the same transaction (the row is locked
// FOR UPDATE), so a replica whose lease expired cannot overwrite the result
// of the replica that took the job over.
//
// Schema: versioned migrations in table schema_migrations, applied at Open
// under a transaction-scoped advisory lock (replicas starting together
// migrate once); a database with a newer version than this build knows is
// refused (FAILED_PRECONDITION). Version 1:
//   datasets(id PK, tenant, info BYTEA, size_bytes, num_chunks, created)
//   dataset_chunks(dataset_id FK CASCADE, idx, data BYTEA, PK(dataset_id, idx))
//   jobs(id PK, tenant, request_id UNIQUE NULL, dataset_id, state, attempts,
//        info BYTEA, lease_owner, lease_token, lease_expires)
//   events(job_id FK CASCADE, seq, event BYTEA, PK(job_id, seq))
//   results(job_id PK FK CASCADE, result BYTEA)
//   sequence lease_tokens
// Messages are stored as their deterministic protobuf serialisation.
//
// Dataset contents are streamed: PutDataset serialises the message straight
// into rows of kChunkBytes (1 MiB) and GetDatasetContent parses it from the
// rows one chunk at a time, so a 256 MiB dataset is held once (the message)
// plus about one chunk, not as several whole serialised copies.
//
// Errors: NOT_FOUND, ALREADY_EXISTS (unique violations), FAILED_PRECONDITION
// (lost lease, event order, dataset in use, newer schema), UNAVAILABLE
// (connection lost, server shutting down, serialisation failure or deadlock:
// retry), RESOURCE_EXHAUSTED (disk full, too many connections),
// PERMISSION_DENIED (authentication, privileges), DATA_LOSS (unparsable
// rows), INTERNAL otherwise, each with PostgreSQL's message.
//
// Thread-safe: a pool of up to `max_connections` connections; a call takes
// one for its transaction. A connection that breaks is dropped and replaced
// by the next call.
#ifndef CRIRL_SERVER_JOBS_PG_JOB_STORE_H_
#define CRIRL_SERVER_JOBS_PG_JOB_STORE_H_

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "server/jobs/job_store.h"

namespace crirl::jobs {

class PgConnectionPool;  // pg_connection.h

struct PgJobStoreOptions {
  // libpq connection string or URI, e.g. postgresql://crirl@db:5432/crirl.
  std::string dsn;
  // Connections in the pool (>= 1); size it to workers + concurrent RPCs.
  int32_t max_connections = 8;
  // Session settings of every connection. A statement waiting longer than
  // lock_timeout for a row lock fails (UNAVAILABLE, retried by the caller),
  // and PostgreSQL ends a session left idle inside a transaction for
  // idle_in_transaction_timeout: a frozen or partitioned replica cannot hold
  // a job's row lock, and so keep the other replicas from taking the job
  // over, for longer than that.
  absl::Duration lock_timeout = absl::Seconds(5);                 // > 0
  absl::Duration idle_in_transaction_timeout = absl::Seconds(5);  // > 0
  absl::Status Validate() const;
};

class PgJobStore : public JobStore {
 public:
  // Connects, applies missing migrations. UNAVAILABLE if the server cannot
  // be reached, FAILED_PRECONDITION for a newer schema.
  static absl::StatusOr<std::unique_ptr<PgJobStore>> Open(const PgJobStoreOptions& options);
  ~PgJobStore() override;
  PgJobStore(const PgJobStore&) = delete;
  PgJobStore& operator=(const PgJobStore&) = delete;

  static constexpr int kSchemaVersion = 2;
  static constexpr int64_t kChunkBytes = int64_t{1} << 20;

  // PutSerializedDataset writes the bytes straight into the chunk rows.
  // Every JobStore method, with the interface's contract (job_store.h).
  CRIRL_JOB_STORE_OVERRIDES;

 private:
  explicit PgJobStore(std::unique_ptr<PgConnectionPool> pool);
  std::unique_ptr<PgConnectionPool> pool_;
};

}  // namespace crirl::jobs

#endif  // CRIRL_SERVER_JOBS_PG_JOB_STORE_H_
