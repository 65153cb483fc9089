#include "server/jobs/pg_connection.h"

#include <new>

#include "absl/strings/match.h"
#include "core/base/status_macros.h"
#include "proto/convert/content_id.h"

namespace crirl::jobs::pg_internal {

absl::Status FromSqlState(const std::string& state, const std::string& message) {
  if (state == "23505") return absl::AlreadyExistsError(message);
  if (state == "40001" || state == "40P01" || absl::StartsWith(state, "08") ||
      state == "55P03" || state == "25P03" || state == "57014" ||
      state == "57P01" || state == "57P02" || state == "57P03") {
    return absl::UnavailableError(message);
  }
  if (state == "53100" || state == "53200" || state == "53300" || state == "53400") {
    return absl::ResourceExhaustedError(message);
  }
  if (absl::StartsWith(state, "28") || state == "42501") {
    return absl::PermissionDeniedError(message);
  }
  return absl::InternalError(message);
}

absl::Status FromException(const char* what) {
  try {
    throw;
  } catch (const pqxx::broken_connection& e) {
    return absl::UnavailableError(absl::StrCat(what, ": connection to PostgreSQL lost: ", e.what()));
  } catch (const pqxx::in_doubt_error& e) {
    return absl::UnavailableError(absl::StrCat(what, ": commit in doubt: ", e.what()));
  } catch (const pqxx::sql_error& e) {
    return FromSqlState(e.sqlstate(), absl::StrCat(what, ": ", e.what(), " (sqlstate ",
                                                   e.sqlstate(), ")"));
  } catch (const pqxx::transaction_rollback& e) {
    return absl::UnavailableError(absl::StrCat(what, ": ", e.what()));
  } catch (const std::bad_alloc&) {
    return absl::ResourceExhaustedError(absl::StrCat(what, ": out of memory"));
  } catch (const std::exception& e) {
    return absl::InternalError(absl::StrCat(what, ": ", e.what()));
  }
}

absl::StatusOr<std::optional<LockedJob>> LockJob(pqxx::work& txn, const std::string& id) {
  const pqxx::result r = txn.exec_prepared("lock_job", id);
  if (r.empty()) return std::optional<LockedJob>();
  LockedJob locked;
  CRIRL_ASSIGN_OR_RETURN(locked.job, Parse<v1::Job>(r[0][0]));
  locked.lease_token = r[0][1].as<int64_t>();
  locked.lease_expired = r[0][2].as<bool>();
  return std::optional<LockedJob>(std::move(locked));
}

void WriteJobRow(pqxx::work& txn, const char* statement, const v1::Job& job) {
  txn.exec_prepared0(statement, job.job_id(), job.tenant(), job.request_id(),
                     job.spec().dataset_id(), int64_t{job.state()}, int64_t{job.attempts()},
                     Bytes(convert::SerializeDeterministic(job)));
}

void AppendNextEvent(pqxx::work& txn, const v1::Job& job, const std::string& message,
                     const std::string& summary_json) {
  const int64_t last = txn.exec_prepared1("last_seq", job.job_id())[0].as<int64_t>();
  const v1::JobEvent event = MakeJobEvent(job, last + 1, message, summary_json);
  txn.exec_prepared0("insert_event", job.job_id(), event.sequence(),
                     Bytes(convert::SerializeDeterministic(event)));
}


absl::Status WithConnection(PgConnectionPool* pool, const char* what,
                            const std::function<absl::Status(pqxx::connection&)>& body) {
  std::unique_ptr<pqxx::connection> c;
  absl::Status st;
  try {
    c = pool->Acquire();
    st = body(*c);
  } catch (...) {
    st = FromException(what);
  }
  pool->Release(std::move(c));
  return st;
}

}  // namespace crirl::jobs::pg_internal
