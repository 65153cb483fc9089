// The SQLite store's private parts, shared by its two files: the prepared
// statements (SqliteJobStore::Statement, ::Statements) and the error
// mapping. sqlite_store_file.cc opens the file (schema, migrations, WAL
// checkpoints, the disk reserve); sqlite_job_store.cc holds the queries.
// Private to server/jobs: nothing outside includes it.
#ifndef CRIRL_SERVER_JOBS_SQLITE_STATEMENT_H_
#define CRIRL_SERVER_JOBS_SQLITE_STATEMENT_H_

#include <sqlite3.h>

#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"
#include "google/protobuf/timestamp.pb.h"
#include "server/jobs/sqlite_job_store.h"

namespace crirl::jobs {
namespace sqlite_internal {

// How long a connection waits for another's lock before SQLITE_BUSY.
inline constexpr int kBusyTimeoutMs = 5000;

// Chooses the code by what the caller should do next: retry (busy, I/O),
// fix the request (constraint), free space, or report a bug.
absl::Status SqliteError(sqlite3* db, int rc, const std::string& context);

int64_t UnixMillis(const google::protobuf::Timestamp& t);

google::protobuf::Timestamp NowTimestamp();

}  // namespace sqlite_internal

// The statements below report errors through the one mapping.
using sqlite_internal::SqliteError;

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
    // The first row's column `col`, parsed; NotFound(`missing`) when the
    // statement returns no row (a lookup by key).
    template <typename Message>
    absl::StatusOr<Message> OneProto(int col, const std::string& missing) {
      CRIRL_ASSIGN_OR_RETURN(const bool row, Step());
      if (!row) return absl::NotFoundError(missing);
      return Proto<Message>(col);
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

}  // namespace crirl::jobs

#endif  // CRIRL_SERVER_JOBS_SQLITE_STATEMENT_H_
