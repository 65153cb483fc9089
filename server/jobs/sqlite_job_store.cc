// Over 500 lines by choice: one class behind the JobStore interface, with
// its schema, migrations and prepared statements next to the queries that
// use them.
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

namespace crirl::jobs {
namespace {

constexpr int kBusyTimeoutMs = 5000;

// Chooses the code by what the caller should do next: retry (busy, I/O),
// fix the request (constraint), free space, or report a bug.
absl::Status SqliteError(sqlite3* db, int rc, const std::string& context) {
  const std::string message =
      absl::StrCat(context, ": ", db != nullptr ? sqlite3_errmsg(db) : sqlite3_errstr(rc),
                   " (sqlite code ", rc, ")");
  switch (rc & 0xff) {
    case SQLITE_CONSTRAINT:
      if (rc == SQLITE_CONSTRAINT_UNIQUE || rc == SQLITE_CONSTRAINT_PRIMARYKEY) {
        return absl::AlreadyExistsError(message);
      }
      return absl::InternalError(message);
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
    case SQLITE_IOERR:
    case SQLITE_CANTOPEN:
    case SQLITE_PROTOCOL:
      return absl::UnavailableError(message);
    case SQLITE_FULL:
      return absl::ResourceExhaustedError(message);
    case SQLITE_CORRUPT:
    case SQLITE_NOTADB:
      return absl::DataLossError(message);
    case SQLITE_READONLY:
    case SQLITE_PERM:
    case SQLITE_AUTH:
      return absl::PermissionDeniedError(message);
    default:
      return absl::InternalError(message);
  }
}

int64_t UnixMillis(const google::protobuf::Timestamp& t) {
  return t.seconds() * 1000 + t.nanos() / 1000000;
}

google::protobuf::Timestamp NowTimestamp() {
  const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                      std::chrono::system_clock::now().time_since_epoch())
                      .count();
  google::protobuf::Timestamp t;
  t.set_seconds(ns / 1000000000);
  t.set_nanos(static_cast<int32_t>(ns % 1000000000));
  return t;
}

}  // namespace

// A prepared statement, reused across calls. Use() hands out a cursor that
// resets the statement and clears its bindings when it goes out of scope, so
// no call leaves a statement half-stepped (which would hold a read lock).
class SqliteJobStore::Statement {
 public:
  Statement() = default;
  ~Statement() { sqlite3_finalize(stmt_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  absl::Status Prepare(sqlite3* db, const char* sql) {
    db_ = db;
    sql_ = sql;
    const int rc = sqlite3_prepare_v3(db, sql, -1, SQLITE_PREPARE_PERSISTENT, &stmt_, nullptr);
    if (rc != SQLITE_OK) return SqliteError(db, rc, absl::StrCat("prepare '", sql, "'"));
    return absl::OkStatus();
  }

  class Cursor {
   public:
    explicit Cursor(Statement* s) : s_(s) {}
    ~Cursor() {
      sqlite3_reset(s_->stmt_);
      sqlite3_clear_bindings(s_->stmt_);
    }
    Cursor(const Cursor&) = delete;
    Cursor& operator=(const Cursor&) = delete;

    Cursor& Bind(int i, const std::string& text) {
      Check(sqlite3_bind_text(s_->stmt_, i, text.data(), static_cast<int>(text.size()),
                              SQLITE_TRANSIENT));
      return *this;
    }
    Cursor& BindBlob(int i, const std::string& bytes) {
      Check(sqlite3_bind_blob(s_->stmt_, i, bytes.data(), static_cast<int>(bytes.size()),
                              SQLITE_TRANSIENT));
      return *this;
    }
    // `bytes` must outlive the statement's use (no copy).
    Cursor& BindBlobView(int i, std::string_view bytes) {
      Check(sqlite3_bind_blob64(s_->stmt_, i, bytes.data(), bytes.size(), SQLITE_STATIC));
      return *this;
    }
    Cursor& BindNull(int i) {
      Check(sqlite3_bind_null(s_->stmt_, i));
      return *this;
    }
    Cursor& Bind(int i, int64_t value) {
      Check(sqlite3_bind_int64(s_->stmt_, i, value));
      return *this;
    }
    // A scoped statement's pair (?i = all, ?i+1 = tenant).
    Cursor& BindScope(int i, const Scope& scope) {
      return Bind(i, int64_t{scope.all()}).Bind(i + 1, scope.tenant());
    }
    // True if a row is available, false when done.
    absl::StatusOr<bool> Step() {
      if (!bind_status_.ok()) return bind_status_;
      const int rc = sqlite3_step(s_->stmt_);
      if (rc == SQLITE_ROW) return true;
      if (rc == SQLITE_DONE) return false;
      return SqliteError(s_->db_, rc, s_->sql_);
    }
    // Steps a statement that returns no rows.
    absl::Status Run() {
      CRIRL_ASSIGN_OR_RETURN(const bool row, Step());
      (void)row;
      return absl::OkStatus();
    }
    int64_t Int(int col) const { return sqlite3_column_int64(s_->stmt_, col); }
    std::string Text(int col) const {
      const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(s_->stmt_, col));
      return p == nullptr ? std::string() : std::string(p, sqlite3_column_bytes(s_->stmt_, col));
    }
    template <typename Message>
    absl::StatusOr<Message> Proto(int col) const {
      Message m;
      const void* p = sqlite3_column_blob(s_->stmt_, col);
      const int n = sqlite3_column_bytes(s_->stmt_, col);
      if (n > 0 && !m.ParseFromArray(p, n)) {
        return absl::DataLossError(
            absl::StrCat("cannot parse a stored ", Message::descriptor()->name(), " row"));
      }
      return m;
    }
    // Every remaining row's column `col`, parsed.
    template <typename Message>
    absl::StatusOr<std::vector<Message>> Protos(int col) {
      std::vector<Message> out;
      while (true) {
        CRIRL_ASSIGN_OR_RETURN(const bool row, Step());
        if (!row) return out;
        CRIRL_ASSIGN_OR_RETURN(Message m, Proto<Message>(col));
        out.push_back(std::move(m));
      }
    }

   private:
    void Check(int rc) {
      if (rc != SQLITE_OK && bind_status_.ok()) {
        bind_status_ = SqliteError(s_->db_, rc, absl::StrCat("bind for '", s_->sql_, "'"));
      }
    }
    Statement* s_;
    absl::Status bind_status_;
  };

  Cursor Use() { return Cursor(this); }

 private:
  sqlite3* db_ = nullptr;
  const char* sql_ = "";
  sqlite3_stmt* stmt_ = nullptr;
};

struct SqliteJobStore::Statements {
  Statement begin, commit, rollback;
  Statement put_dataset, get_dataset_info, get_dataset_content, list_datasets, dataset_exists,
      active_jobs_of_dataset, delete_dataset;
  Statement put_job, get_job, find_job_by_request, list_jobs, job_exists, delete_job;
  Statement last_seq, insert_event, list_events, delete_events;
  Statement put_result, get_result, delete_result;
  Statement insert_job, oldest_in_state, ids_in_state, count_jobs;
};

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
  // Runs in the committing thread, under mu_, after the commit.
  auto* self = static_cast<SqliteJobStore*>(store);
  const int added = frames >= self->wal_frames_seen_ ? frames - self->wal_frames_seen_ : frames;
  self->wal_frames_seen_ = frames;
  if (frames >= kWalHardFrames && added < kCheckpointFrames) {
    // Small commits came faster than the checkpointer copies them: fold
    // the WAL here, before this commit returns (back-pressure), so that it
    // stays under kWalHardFrames plus one commit. A single large commit (an
    // upload) is left to the checkpointer, off its RPC's path.
    const int rc =
        sqlite3_wal_checkpoint_v2(db, nullptr, SQLITE_CHECKPOINT_RESTART, nullptr, nullptr);
    if (rc == SQLITE_OK) self->wal_frames_seen_ = 0;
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
  (void)sqlite3_wal_checkpoint_v2(db_, nullptr, SQLITE_CHECKPOINT_RESTART, nullptr, nullptr);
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
  (void)sqlite3_wal_checkpoint_v2(db_, nullptr, SQLITE_CHECKPOINT_RESTART, nullptr, nullptr);
  if (low_space_) TakeReserveLocked();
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
  CRIRL_ASSIGN_OR_RETURN(const bool row, q.Step());
  if (!row) return absl::NotFoundError(absl::StrCat("dataset '", id, "' not found"));
  return q.Proto<v1::DatasetInfo>(0);
}

absl::StatusOr<v1::store::DatasetContent> SqliteJobStore::GetDatasetContent(
    const std::string& id) {
  absl::MutexLock lock(&mu_);
  auto q = stmts_->get_dataset_content.Use();
  q.Bind(1, id);
  CRIRL_ASSIGN_OR_RETURN(const bool row, q.Step());
  if (!row) return absl::NotFoundError(absl::StrCat("dataset '", id, "' not found"));
  return q.Proto<v1::store::DatasetContent>(0);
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
  const absl::Status st = TransactionLocked([&]() -> absl::Status {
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
  CRIRL_ASSIGN_OR_RETURN(const bool row, q.Step());
  if (!row) return absl::NotFoundError(absl::StrCat("job '", id, "' not found"));
  return q.Proto<v1::Job>(0);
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
  const absl::Status st = TransactionLocked([&]() -> absl::Status {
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
  return TransactionLocked([&]() -> absl::Status {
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
  return TransactionLocked([&]() -> absl::Status {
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
  CRIRL_ASSIGN_OR_RETURN(const bool row, q.Step());
  if (!row) return absl::NotFoundError(absl::StrCat("no result for job '", job_id, "'"));
  return q.Proto<v1::store::StoredResult>(0);
}

// ------------------------------------------------------------ atomic updates and leases

absl::Status SqliteJobStore::CreateJob(const v1::Job& job, const std::string& message) {
  if (job.job_id().empty()) return absl::InvalidArgumentError("job_id: must not be empty");
  absl::MutexLock lock(&mu_);
  return TransactionLocked([&]() -> absl::Status {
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
  CRIRL_RETURN_IF_ERROR(TransactionLocked([&]() -> absl::Status {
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
  CRIRL_RETURN_IF_ERROR(TransactionLocked([&]() -> absl::Status {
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
