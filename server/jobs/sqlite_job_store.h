// JobStore on an embedded SQLite database (one file, or ":memory:" for
// tests).
//
// Durability: WAL journal with synchronous = FULL, so every write that
// returned OK has been fsync'ed to the WAL and survives a process crash and
// a power loss (NORMAL would only survive a process crash: an acknowledged
// SubmitJob could vanish on power loss). Writes are small (job rows, events)
// and infrequent next to the CR-IRL work, so the extra fsync is cheap.
// Concurrent access from other processes waits up to 5 s on locks
// (busy_timeout) before failing with UNAVAILABLE.
//
// One writer: Open takes an exclusive flock on "<path>.lock" (holding the
// owner's pid) before touching the database, so a second server on the same
// store fails with FAILED_PRECONDITION naming that pid instead of recovering
// (re-queueing) the first one's running jobs. The lock dies with the
// process, also on SIGKILL.
//
// Schema (PRAGMA user_version = 2; version 1 is migrated, its rows belong to
// tenant ""): messages are stored as their deterministic protobuf
// serialisation, with the columns needed for lookups alongside:
//   datasets(tenant TEXT, id TEXT, info BLOB, content BLOB, created INTEGER
//            unix ms, PK(tenant, id))
//   jobs(id TEXT PK, tenant TEXT, request_id TEXT NULL, dataset_id TEXT,
//        state INTEGER, info BLOB, UNIQUE(tenant, request_id))
//   events(job_id TEXT, seq INTEGER, event BLOB, PK(job_id, seq))
//   results(job_id TEXT PK, result BLOB)
// A database written by a newer schema version is refused
// (FAILED_PRECONDITION) rather than misread.
//
// Errors: NOT_FOUND for missing rows, ALREADY_EXISTS for a request_id held
// by another job or a duplicate event sequence, FAILED_PRECONDITION for an
// out-of-order event or deleting a dataset that queued/running jobs use,
// UNAVAILABLE when the database is busy/locked, RESOURCE_EXHAUSTED when the
// disk is full, DATA_LOSS for unreadable rows, INTERNAL otherwise (each with
// SQLite's message). Thread-safe: one connection behind a mutex.
//
// Leases: the store has one process, so leases live in memory (a map from
// job id to token and expiry, guarded by the same mutex). A database opened
// by a new process holds no leases, so every job it finds RUNNING is listed
// by ListExpiredLeases: that is how a restart re-queues interrupted jobs.
#ifndef CRIRL_SERVER_JOBS_SQLITE_JOB_STORE_H_
#define CRIRL_SERVER_JOBS_SQLITE_JOB_STORE_H_

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "server/jobs/job_store.h"
#include "server/jobs/lease_table.h"

struct sqlite3;

namespace crirl::jobs {

class SqliteJobStore : public JobStore {
 public:
  struct OpenOptions {
    // Take the "<path>.lock" flock (ignored for ":memory:").
    bool exclusive = true;
    // Disk space set aside in "<path>.reserve" (files only; 0 = none). When
    // the disk fills up, the store releases it, so that job state changes,
    // deletes and checkpoints still have room, and refuses new datasets
    // until the reserve can be set aside again (after deletes, or once the
    // operator freed space). Without it a full disk wedged the store: even a
    // DeleteDataset could not commit.
    int64_t reserve_bytes = int64_t{4} << 20;
  };
  // Opens (creating if needed) the database at `path` and migrates the
  // schema. UNAVAILABLE if the file cannot be opened, FAILED_PRECONDITION
  // for an unknown (newer) schema version or a store another process holds.
  static absl::StatusOr<std::unique_ptr<SqliteJobStore>> Open(const std::string& path,
                                                              const OpenOptions& options);
  static absl::StatusOr<std::unique_ptr<SqliteJobStore>> Open(const std::string& path) {
    return Open(path, OpenOptions());
  }
  ~SqliteJobStore() override;
  SqliteJobStore(const SqliteJobStore&) = delete;
  SqliteJobStore& operator=(const SqliteJobStore&) = delete;

  // The schema version this build writes.
  static constexpr int kSchemaVersion = 2;

  // What the checkpoints have done (files only; all zero for ":memory:").
  // `checkpoints` counts the background checkpointer's runs: `wal_frames`
  // is the WAL's length in frames at the last one and `copied_frames` how
  // many of them were in the database file when it returned (summed over
  // all runs in `total_copied_frames`); `last_error` is the last run's
  // status. `inline_checkpoints` counts the commits that folded the WAL
  // themselves because it had reached kWalHardFrames.
  struct CheckpointStats {
    int64_t checkpoints = 0;
    int64_t wal_frames = 0;
    int64_t copied_frames = 0;
    int64_t total_copied_frames = 0;
    int64_t inline_checkpoints = 0;
    absl::Status last_error;
  };
  CheckpointStats Checkpoints() const;
  // The WAL is copied into the database file off the commit path: a commit
  // that leaves kCheckpointFrames or more frames in the WAL (SQLite's own
  // autocheckpoint threshold) wakes a checkpointer thread, which
  // checkpoints through its own connection (PASSIVE: it never blocks the
  // writer), instead of the commit doing it before it returns (for a large
  // upload, as long as the commit itself). Files only; ":memory:" has no WAL.
  static constexpr int kCheckpointFrames = 1000;
  // Past this many frames (6 MiB of 4 KiB pages) a commit of fewer than
  // kCheckpointFrames frames checkpoints (RESTART) before it returns.
  static constexpr int kWalHardFrames = 1536;
  // The WAL file is truncated back to this size when SQLite restarts it
  // after a complete checkpoint (PRAGMA journal_size_limit), so a burst of
  // writes (a large upload) does not leave a large file behind.
  static constexpr int64_t kWalSizeLimitBytes = int64_t{4} << 20;

  // PutSerializedDataset binds the bytes without copying them (SQLite still
  // builds its record once).
  // Every JobStore method, with the interface's contract (job_store.h).
  CRIRL_JOB_STORE_OVERRIDES;

 private:
  class Statement;
  struct Statements;
  SqliteJobStore() = default;
  absl::Status Init(const std::string& path, const OpenOptions& options);
  absl::Status LockLocked(const std::string& path) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  absl::Status ExecLocked(const char* sql) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  absl::Status JobExistsLocked(const std::string& id) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  absl::StatusOr<v1::Job> GetJobLocked(const std::string& id) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  absl::Status PutJobLocked(const v1::Job& job) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // Runs `stmt` (put_job or insert_job) on the job's row: (id, tenant,
  // request_id or NULL, dataset_id, state, info). ALREADY_EXISTS as SQLite
  // says it; the callers word the message.
  absl::Status WriteJobRowLocked(Statement& stmt, const v1::Job& job)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  absl::Status AppendEventLocked(const v1::JobEvent& event) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  absl::StatusOr<int64_t> LastSequenceLocked(const std::string& job_id)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  absl::Status PutResultLocked(const std::string& job_id, const v1::store::StoredResult& result)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // Runs `body` inside BEGIN IMMEDIATE ... COMMIT (ROLLBACK on error). A
  // transaction refused by a full disk runs once more after the reserve is
  // released (ReleaseReserveLocked).
  template <typename Body>
  absl::Status TransactionLocked(Body body) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // The disk is full: releases the reserve (true if it was held) and
  // enters low-space mode, logged once.
  bool ReleaseReserveLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // Sets the reserve aside (posix_fallocate); leaves low-space mode when it
  // succeeds.
  void TakeReserveLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // After a delete: returns the freed pages to the file system (incremental
  // vacuum; new stores are created with auto_vacuum = INCREMENTAL), folds
  // the WAL, and in low-space mode tries to take the reserve again.
  void AfterDeleteLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // A RESTART checkpoint through db_, retried for up to a second while the
  // checkpointer thread's PASSIVE step holds the checkpoint lock; SQLite's
  // result code.
  int FoldWalLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  static int OnWalCommit(void* store, sqlite3* db, const char* name, int frames);
  void CheckpointLoop();
  // One PASSIVE checkpoint through checkpoint_db_, recorded in stats_.
  void CheckpointOnce();
  mutable absl::Mutex checkpoint_mu_;
  absl::CondVar checkpoint_cv_;
  bool checkpoint_wanted_ ABSL_GUARDED_BY(checkpoint_mu_) = false;
  bool checkpoint_stop_ ABSL_GUARDED_BY(checkpoint_mu_) = false;
  CheckpointStats stats_ ABSL_GUARDED_BY(checkpoint_mu_);
  sqlite3* checkpoint_db_ = nullptr;  // checkpointer_'s own connection
  // The WAL's length at the last commit (OnWalCommit, which runs under mu_).
  int wal_frames_seen_ ABSL_GUARDED_BY(mu_) = 0;
  std::thread checkpointer_;

  absl::Mutex mu_;
  sqlite3* db_ ABSL_GUARDED_BY(mu_) = nullptr;
  std::unique_ptr<Statements> stmts_ ABSL_GUARDED_BY(mu_);

  LeaseTable leases_ ABSL_GUARDED_BY(mu_);
  std::string path_ ABSL_GUARDED_BY(mu_);
  int64_t reserve_bytes_ ABSL_GUARDED_BY(mu_) = 0;
  bool reserve_held_ ABSL_GUARDED_BY(mu_) = false;
  bool low_space_ ABSL_GUARDED_BY(mu_) = false;
  int lock_fd_ ABSL_GUARDED_BY(mu_) = -1;
};

}  // namespace crirl::jobs

#endif  // CRIRL_SERVER_JOBS_SQLITE_JOB_STORE_H_
