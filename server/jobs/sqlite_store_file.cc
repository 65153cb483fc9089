// The SQLite store's file: Open (schema, migrations, pragmas, the lock
// file), the WAL checkpointer, transactions and the disk reserve that
// lets DeleteDataset free space on a full disk. The queries are in
// sqlite_job_store.cc.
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

absl::StatusOr<std::unique_ptr<SqliteJobStore>> SqliteJobStore::Open(const std::string& path,
                                                                     const OpenOptions& options) {
  std::unique_ptr<SqliteJobStore> store(new SqliteJobStore());
  CRIRL_RETURN_IF_ERROR(store->Init(path, options));
  return store;
}

SqliteJobStore::~SqliteJobStore() {
  if (checkpointer_.joinable()) {
    {
      absl::MutexLock lock(&checkpoint_mu_);
      checkpoint_stop_ = true;
    }
    checkpoint_cv_.Signal();
    checkpointer_.join();
  }
  // The last connection to close checkpoints what is left.
  if (checkpoint_db_ != nullptr) sqlite3_close_v2(checkpoint_db_);
  absl::MutexLock lock(&mu_);
  stmts_.reset();  // finalize before closing
  if (db_ != nullptr) sqlite3_close_v2(db_);
  if (lock_fd_ >= 0) close(lock_fd_);  // releases the flock
}

int SqliteJobStore::OnWalCommit(void* store, sqlite3* db, const char* /*name*/, int frames) {
  // Runs in the committing thread, under mu_, after the commit: every
  // commit on db_ is made under mu_ (db_ is guarded by it).
  auto* self = static_cast<SqliteJobStore*>(store);
  self->mu_.AssertHeld();
  const int added = frames >= self->wal_frames_seen_ ? frames - self->wal_frames_seen_ : frames;
  self->wal_frames_seen_ = frames;
  if (frames >= kWalHardFrames && added < kCheckpointFrames) {
    // Small commits came faster than the checkpointer copies them: fold
    // the WAL here, before this commit returns (back-pressure), so that it
    // stays under kWalHardFrames plus one commit. A single large commit (an
    // upload) is left to the checkpointer, off its RPC's path.
    if (self->FoldWalLocked() == SQLITE_OK) self->wal_frames_seen_ = 0;
    absl::MutexLock lock(&self->checkpoint_mu_);
    ++self->stats_.inline_checkpoints;
    return SQLITE_OK;
  }
  if (frames >= kCheckpointFrames) {
    absl::MutexLock lock(&self->checkpoint_mu_);
    self->checkpoint_wanted_ = true;
    self->checkpoint_cv_.Signal();
  }
  return SQLITE_OK;
}

void SqliteJobStore::CheckpointLoop() {
  while (true) {
    {
      absl::MutexLock lock(&checkpoint_mu_);
      while (!checkpoint_wanted_ && !checkpoint_stop_) checkpoint_cv_.Wait(&checkpoint_mu_);
      if (checkpoint_stop_) return;
      checkpoint_wanted_ = false;
    }
    CheckpointOnce();
  }
}

void SqliteJobStore::CheckpointOnce() {
  // Two steps. PASSIVE copies what it can without waiting for the writer:
  // the bulk of the frames (a large upload's) never blocks a commit. Then,
  // under the store's mutex (so no statement of ours is open and the
  // writer lock is free at once), RESTART copies the few frames committed
  // meanwhile and makes the next commit start the WAL over (writing into the
  // file's first pages again; journal_size_limit cuts a larger file back to
  // kWalSizeLimitBytes). The file itself stays: on a full disk those pages
  // are where a DeleteDataset's commit goes, so space can be freed. Without that step a writer that
  // commits while the checkpoint runs keeps the WAL from ever restarting:
  // under steady writes it grew with every commit (32 MB for 400 job rows
  // in the test), and SQLite's own busy wait for the writer lock lost every
  // race to back-to-back commits.
  int wal_frames = -1;
  int copied_frames = -1;
  int rc = sqlite3_wal_checkpoint_v2(checkpoint_db_, nullptr, SQLITE_CHECKPOINT_PASSIVE,
                                     &wal_frames, &copied_frames);
  if ((rc & 0xff) == SQLITE_FULL) {
    // The database file cannot grow to take the WAL's pages: release the
    // reserve (which folds the WAL itself).
    absl::MutexLock lock(&mu_);
    if (ReleaseReserveLocked()) rc = SQLITE_OK;
  } else if (rc == SQLITE_OK && wal_frames >= 0) {
    absl::MutexLock lock(&mu_);
    rc = sqlite3_wal_checkpoint_v2(checkpoint_db_, nullptr, SQLITE_CHECKPOINT_RESTART,
                                   nullptr, nullptr);
    if ((rc & 0xff) == SQLITE_FULL && ReleaseReserveLocked()) rc = SQLITE_OK;
    // BUSY: another process reads the store (the sqlite3 shell, a backup);
    // what was copied stays copied and the next wake-up tries again.
    if (rc == SQLITE_BUSY) rc = SQLITE_OK;
  }
  absl::Status st;
  if (rc != SQLITE_OK) {
    st = SqliteError(checkpoint_db_, rc, "checkpoint");
  } else if (wal_frames < 0) {
    // SQLite reports -1 when the connection has no WAL open: the checkpoint
    // did nothing (Init's first read on this connection prevents it).
    st = absl::InternalError("checkpoint: the checkpoint connection has no WAL open");
  }
  absl::MutexLock lock(&checkpoint_mu_);
  ++stats_.checkpoints;
  stats_.wal_frames = std::max(wal_frames, 0);
  stats_.copied_frames = std::max(copied_frames, 0);
  stats_.total_copied_frames += std::max(copied_frames, 0);
  stats_.last_error = st;
}

SqliteJobStore::CheckpointStats SqliteJobStore::Checkpoints() const {
  absl::MutexLock lock(&checkpoint_mu_);
  return stats_;
}

absl::Status SqliteJobStore::LockLocked(const std::string& path) {
  const std::string lock_path = path + ".lock";
  lock_fd_ = open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (lock_fd_ < 0) {
    return absl::UnavailableError(
        absl::StrCat("cannot open lock file '", lock_path, "': ", std::strerror(errno)));
  }
  if (flock(lock_fd_, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    char buf[32] = {0};
    const ssize_t n = pread(lock_fd_, buf, sizeof(buf) - 1, 0);
    std::string holder = n > 0 ? std::string(buf, static_cast<size_t>(n)) : std::string("?");
    while (!holder.empty() && (holder.back() == '\n' || holder.back() == ' ')) holder.pop_back();
    close(lock_fd_);
    lock_fd_ = -1;
    if (err == EWOULDBLOCK) {
      return absl::FailedPreconditionError(absl::StrCat(
          "store '", path, "' is in use by another crirl_server (pid ", holder,
          ", lock file '", lock_path, "'); one server per SQLite store"));
    }
    return absl::UnavailableError(
        absl::StrCat("cannot lock '", lock_path, "': ", std::strerror(err)));
  }
  // The holder's pid, for the message of the next server that tries.
  const std::string pid = absl::StrCat(getpid(), "\n");
  if (ftruncate(lock_fd_, 0) != 0 || pwrite(lock_fd_, pid.data(), pid.size(), 0) < 0) {
    return absl::UnavailableError(
        absl::StrCat("cannot write lock file '", lock_path, "': ", std::strerror(errno)));
  }
  return absl::OkStatus();
}

absl::Status SqliteJobStore::ExecLocked(const char* sql) {
  char* error = nullptr;
  const int rc = sqlite3_exec(db_, sql, nullptr, nullptr, &error);
  if (rc != SQLITE_OK) {
    absl::Status st = SqliteError(db_, rc, sql);
    sqlite3_free(error);
    return st;
  }
  return absl::OkStatus();
}

bool SqliteJobStore::ReleaseReserveLocked() {
  if (!low_space_) {
    spdlog::error(
        "store {}: the disk is full; released the {} MiB reserve so that job updates, deletes "
        "and checkpoints go on; new datasets are refused until space is freed (delete datasets "
        "or jobs, or free disk space)",
        path_, reserve_bytes_ >> 20);
  }
  low_space_ = true;
  if (!reserve_held_) return false;
  reserve_held_ = false;
  (void)unlink((path_ + ".reserve").c_str());
  // Now the WAL can be folded into a database file that may need to grow.
  (void)FoldWalLocked();
  return true;
}

void SqliteJobStore::TakeReserveLocked() {
  if (reserve_bytes_ <= 0 || reserve_held_) return;
  const std::string reserve = path_ + ".reserve";
  const int fd = open(reserve.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0600);
  if (fd < 0) return;
  const int err = posix_fallocate(fd, 0, static_cast<off_t>(reserve_bytes_));
  close(fd);
  if (err != 0) {
    (void)unlink(reserve.c_str());  // keep no partial reserve
    if (!low_space_) {
      spdlog::warn("store {}: cannot set aside the {} MiB reserve ({}); new datasets are refused "
                   "until there is space",
                   path_, reserve_bytes_ >> 20, std::strerror(err));
    }
    low_space_ = true;
    return;
  }
  reserve_held_ = true;
  if (low_space_) {
    spdlog::info("store {}: the {} MiB reserve is set aside again; new datasets are accepted",
                 path_, reserve_bytes_ >> 20);
  }
  low_space_ = false;
}

void SqliteJobStore::AfterDeleteLocked() {
  if (path_.empty()) return;  // ":memory:"
  (void)ExecLocked("PRAGMA incremental_vacuum");
  (void)FoldWalLocked();
  if (low_space_) TakeReserveLocked();
}

int SqliteJobStore::FoldWalLocked() {
  // BUSY: the checkpointer thread is inside its PASSIVE step (SQLite does
  // not wait for another checkpoint); that takes milliseconds, and with mu_
  // held it cannot start another one.
  int rc = SQLITE_BUSY;
  for (int attempt = 0; attempt < 200 && rc == SQLITE_BUSY; ++attempt) {
    if (attempt > 0) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    rc = sqlite3_wal_checkpoint_v2(db_, nullptr, SQLITE_CHECKPOINT_RESTART, nullptr, nullptr);
  }
  return rc;
}

absl::Status SqliteJobStore::Init(const std::string& path, const OpenOptions& options) {
  absl::MutexLock lock(&mu_);
  // The lock comes before the database is touched: a second server must not
  // even run the migration, let alone recover the first one's jobs.
  const bool in_memory = path == ":memory:" || path.empty();
  if (options.exclusive && !in_memory) CRIRL_RETURN_IF_ERROR(LockLocked(path));
  if (!in_memory) {
    path_ = path;
    reserve_bytes_ = options.reserve_bytes;
  }
  const int rc = sqlite3_open_v2(path.c_str(), &db_,
                                 SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX,
                                 nullptr);
  if (rc != SQLITE_OK) {
    absl::Status st = SqliteError(db_, rc, absl::StrCat("open '", path, "'"));
    if ((rc & 0xff) == SQLITE_CANTOPEN) st = absl::UnavailableError(st.message());
    sqlite3_close_v2(db_);
    db_ = nullptr;
    return st;
  }
  sqlite3_extended_result_codes(db_, 1);
  sqlite3_busy_timeout(db_, kBusyTimeoutMs);
  if (!in_memory) {
    // A new (empty) file: deleted rows give their pages back to the file
    // system (AfterDeleteLocked), so the file grows only with the data kept.
    // It has to be set before anything is written, WAL mode included;
    // stores created before this keep auto_vacuum = NONE (changing it needs
    // a VACUUM, i.e. twice the space).
    Statement pages;
    CRIRL_RETURN_IF_ERROR(pages.Prepare(db_, "PRAGMA page_count"));
    auto q = pages.Use();
    CRIRL_ASSIGN_OR_RETURN(const bool row, q.Step());
    if (row && q.Int(0) == 0) CRIRL_RETURN_IF_ERROR(ExecLocked("PRAGMA auto_vacuum=INCREMENTAL"));
  }
  // ":memory:" stays in journal_mode "memory"; files switch to WAL (readers
  // never block the writer, and a commit is one append + fsync).
  CRIRL_RETURN_IF_ERROR(ExecLocked("PRAGMA journal_mode=WAL"));
  CRIRL_RETURN_IF_ERROR(ExecLocked("PRAGMA synchronous=FULL"));
  CRIRL_RETURN_IF_ERROR(ExecLocked(
      absl::StrCat("PRAGMA journal_size_limit=", kWalSizeLimitBytes).c_str()));
  if (!in_memory &&
      sqlite3_open_v2(path.c_str(), &checkpoint_db_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_NOMUTEX,
                      nullptr) == SQLITE_OK) {
    sqlite3_busy_timeout(checkpoint_db_, kBusyTimeoutMs);
    // A connection opens the WAL at its first read; until then SQLite's
    // checkpoint returns OK and copies nothing (the WAL then grew without
    // bound while the server ran). One read here opens it for good.
    if (const int read_rc = sqlite3_exec(checkpoint_db_, "SELECT count(*) FROM sqlite_master",
                                         nullptr, nullptr, nullptr);
        read_rc != SQLITE_OK) {
      return SqliteError(checkpoint_db_, read_rc, "open the checkpoint connection");
    }
    sqlite3_wal_hook(db_, &SqliteJobStore::OnWalCommit, this);  // replaces the autocheckpoint
    checkpointer_ = std::thread([this] { CheckpointLoop(); });
  } else if (checkpoint_db_ != nullptr) {
    sqlite3_close_v2(checkpoint_db_);  // keep SQLite's autocheckpoint
    checkpoint_db_ = nullptr;
  }

  int64_t version = 0;
  {
    Statement get_version;
    CRIRL_RETURN_IF_ERROR(get_version.Prepare(db_, "PRAGMA user_version"));
    auto q = get_version.Use();
    CRIRL_ASSIGN_OR_RETURN(const bool row, q.Step());
    if (row) version = q.Int(0);
  }
  if (version > kSchemaVersion) {
    return absl::FailedPreconditionError(
        absl::StrCat("database '", path, "' has schema version ", version,
                     ", newer than the supported ", kSchemaVersion));
  }
  if (version < 1) {
    CRIRL_RETURN_IF_ERROR(ExecLocked(R"sql(
      BEGIN IMMEDIATE;
      CREATE TABLE IF NOT EXISTS datasets (
        id TEXT PRIMARY KEY NOT NULL,
        info BLOB NOT NULL,
        content BLOB NOT NULL,
        created INTEGER NOT NULL
      );
      CREATE TABLE IF NOT EXISTS jobs (
        id TEXT PRIMARY KEY NOT NULL,
        request_id TEXT UNIQUE,
        dataset_id TEXT NOT NULL,
        state INTEGER NOT NULL,
        info BLOB NOT NULL
      );
      CREATE INDEX IF NOT EXISTS jobs_by_dataset ON jobs (dataset_id, state);
      CREATE INDEX IF NOT EXISTS jobs_by_state ON jobs (state, id);
      CREATE TABLE IF NOT EXISTS events (
        job_id TEXT NOT NULL,
        seq INTEGER NOT NULL,
        event BLOB NOT NULL,
        PRIMARY KEY (job_id, seq)
      ) WITHOUT ROWID;
      CREATE TABLE IF NOT EXISTS results (
        job_id TEXT PRIMARY KEY NOT NULL,
        result BLOB NOT NULL
      );
      PRAGMA user_version = 1;
      COMMIT;
    )sql"));
  }
  if (version < 2) {
    // Version 2: tenants. Datasets are keyed by (tenant, id) and request
    // ids are unique per tenant; existing rows belong to tenant "".
    CRIRL_RETURN_IF_ERROR(ExecLocked(R"sql(
      BEGIN IMMEDIATE;
      CREATE TABLE datasets_v2 (
        tenant TEXT NOT NULL DEFAULT '',
        id TEXT NOT NULL,
        info BLOB NOT NULL,
        content BLOB NOT NULL,
        created INTEGER NOT NULL,
        PRIMARY KEY (tenant, id)
      );
      INSERT INTO datasets_v2 (tenant, id, info, content, created)
        SELECT '', id, info, content, created FROM datasets;
      DROP TABLE datasets;
      ALTER TABLE datasets_v2 RENAME TO datasets;
      CREATE INDEX datasets_by_id ON datasets (id, tenant);
      CREATE TABLE jobs_v2 (
        id TEXT PRIMARY KEY NOT NULL,
        tenant TEXT NOT NULL DEFAULT '',
        request_id TEXT,
        dataset_id TEXT NOT NULL,
        state INTEGER NOT NULL,
        info BLOB NOT NULL,
        UNIQUE (tenant, request_id)
      );
      INSERT INTO jobs_v2 (id, tenant, request_id, dataset_id, state, info)
        SELECT id, '', request_id, dataset_id, state, info FROM jobs;
      DROP TABLE jobs;
      ALTER TABLE jobs_v2 RENAME TO jobs;
      CREATE INDEX jobs_by_dataset ON jobs (dataset_id, state);
      CREATE INDEX jobs_by_state ON jobs (state, id);
      CREATE INDEX jobs_by_tenant ON jobs (tenant, id);
      PRAGMA user_version = 2;
      COMMIT;
    )sql"));
  }

  stmts_ = std::make_unique<Statements>();
  Statements& s = *stmts_;
  const std::pair<Statement*, const char*> all[] = {
      {&s.begin, "BEGIN IMMEDIATE"},
      {&s.commit, "COMMIT"},
      {&s.rollback, "ROLLBACK"},
      // Scoped statements take (?all, ?tenant) and match every row when
      // ?all = 1.
      {&s.put_dataset,
       "INSERT OR IGNORE INTO datasets (tenant, id, info, content, created) "
       "VALUES (?1, ?2, ?3, ?4, ?5)"},
      {&s.get_dataset_info,
       "SELECT info FROM datasets WHERE id = ?1 AND (?2 = 1 OR tenant = ?3) "
       "ORDER BY tenant LIMIT 1"},
      {&s.get_dataset_content, "SELECT content FROM datasets WHERE id = ?1 LIMIT 1"},
      {&s.list_datasets,
       "SELECT info FROM datasets WHERE (id, tenant) > (?1, ?5) AND (?2 = 1 OR tenant = ?3) "
       "ORDER BY id, tenant LIMIT ?4"},
      {&s.dataset_exists,
       "SELECT 1 FROM datasets WHERE id = ?1 AND (?2 = 1 OR tenant = ?3) LIMIT 1"},
      {&s.active_jobs_of_dataset,
       "SELECT COUNT(*), MIN(id) FROM jobs WHERE dataset_id = ?1 AND state IN (?2, ?3) "
       "AND (?4 = 1 OR tenant = ?5)"},
      {&s.delete_dataset, "DELETE FROM datasets WHERE id = ?1 AND (?2 = 1 OR tenant = ?3)"},
      {&s.put_job,
       "INSERT INTO jobs (id, tenant, request_id, dataset_id, state, info) "
       "VALUES (?1, ?2, ?3, ?4, ?5, ?6) "
       "ON CONFLICT (id) DO UPDATE SET tenant = excluded.tenant, "
       "request_id = excluded.request_id, dataset_id = excluded.dataset_id, "
       "state = excluded.state, info = excluded.info"},
      {&s.get_job, "SELECT info FROM jobs WHERE id = ?1"},
      {&s.find_job_by_request, "SELECT info FROM jobs WHERE tenant = ?1 AND request_id = ?2"},
      {&s.list_jobs,
       "SELECT info FROM jobs WHERE id > ?1 AND (?2 = 0 OR state = ?2) "
       "AND (?3 = '' OR dataset_id = ?3) AND (?4 = 1 OR tenant = ?5) ORDER BY id LIMIT ?6"},
      {&s.job_exists, "SELECT 1 FROM jobs WHERE id = ?1"},
      {&s.delete_job, "DELETE FROM jobs WHERE id = ?1"},
      {&s.last_seq, "SELECT COALESCE(MAX(seq), 0) FROM events WHERE job_id = ?1"},
      {&s.insert_event, "INSERT INTO events (job_id, seq, event) VALUES (?1, ?2, ?3)"},
      {&s.list_events, "SELECT event FROM events WHERE job_id = ?1 AND seq > ?2 ORDER BY seq"},
      {&s.delete_events, "DELETE FROM events WHERE job_id = ?1"},
      {&s.put_result,
       "INSERT INTO results (job_id, result) VALUES (?1, ?2) "
       "ON CONFLICT (job_id) DO UPDATE SET result = excluded.result"},
      {&s.get_result, "SELECT result FROM results WHERE job_id = ?1"},
      {&s.delete_result, "DELETE FROM results WHERE job_id = ?1"},
      {&s.insert_job,
       "INSERT INTO jobs (id, tenant, request_id, dataset_id, state, info) "
       "VALUES (?1, ?2, ?3, ?4, ?5, ?6)"},
      {&s.oldest_in_state, "SELECT info FROM jobs WHERE state = ?1 ORDER BY id LIMIT 1"},
      {&s.ids_in_state, "SELECT id FROM jobs WHERE state = ?1 ORDER BY id"},
      {&s.count_jobs, "SELECT state, COUNT(*) FROM jobs GROUP BY state"},
  };
  for (const auto& [stmt, sql] : all) CRIRL_RETURN_IF_ERROR(stmt->Prepare(db_, sql));
  if (!path_.empty()) TakeReserveLocked();
  return absl::OkStatus();
}

}  // namespace crirl::jobs
