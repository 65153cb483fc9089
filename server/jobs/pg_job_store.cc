// Over 500 lines by choice: one class behind the JobStore interface for
// PostgreSQL, with its schema, migrations, prepared statements and the
// claim/lease queries that make replicas safe, next to each other (as in
// sqlite_job_store.cc).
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

namespace crirl::jobs {
namespace {

// Transaction-scoped advisory lock key serialising migrations ("crirl").
constexpr int64_t kMigrationLockKey = 0x637269726c;

// Migration N (1-based) is kMigrations[N - 1]; never edit a released one,
// append a new one and raise kSchemaVersion.
constexpr const char* kMigrations[] = {
    R"sql(
      CREATE TABLE datasets (
        id TEXT PRIMARY KEY,
        tenant TEXT NOT NULL DEFAULT '',
        info BYTEA NOT NULL,
        size_bytes BIGINT NOT NULL,
        num_chunks INTEGER NOT NULL,
        created TIMESTAMPTZ NOT NULL DEFAULT now()
      );
      CREATE TABLE dataset_chunks (
        dataset_id TEXT NOT NULL REFERENCES datasets (id) ON DELETE CASCADE,
        idx INTEGER NOT NULL,
        data BYTEA NOT NULL,
        PRIMARY KEY (dataset_id, idx)
      );
      CREATE TABLE jobs (
        id TEXT PRIMARY KEY,
        tenant TEXT NOT NULL DEFAULT '',
        request_id TEXT UNIQUE,
        dataset_id TEXT NOT NULL,
        state INTEGER NOT NULL,
        attempts INTEGER NOT NULL DEFAULT 0,
        info BYTEA NOT NULL,
        lease_owner TEXT,
        lease_token BIGINT,
        lease_expires TIMESTAMPTZ
      );
      CREATE INDEX jobs_by_state ON jobs (state, id);
      CREATE INDEX jobs_by_dataset ON jobs (dataset_id, state);
      CREATE TABLE events (
        job_id TEXT NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
        seq BIGINT NOT NULL,
        event BYTEA NOT NULL,
        PRIMARY KEY (job_id, seq)
      );
      CREATE TABLE results (
        job_id TEXT PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
        result BYTEA NOT NULL
      );
      CREATE SEQUENCE lease_tokens;
    )sql",
    // 2: tenants. Datasets are keyed by (tenant, id) (each tenant's upload
    // is its own row and chunks, as in the SQLite store) and request ids are
    // unique per tenant; existing rows belong to tenant ''.
    R"sql(
      ALTER TABLE dataset_chunks DROP CONSTRAINT dataset_chunks_dataset_id_fkey;
      ALTER TABLE dataset_chunks DROP CONSTRAINT dataset_chunks_pkey;
      ALTER TABLE dataset_chunks ADD COLUMN tenant TEXT NOT NULL DEFAULT '';
      ALTER TABLE dataset_chunks ADD PRIMARY KEY (tenant, dataset_id, idx);
      ALTER TABLE datasets DROP CONSTRAINT datasets_pkey;
      ALTER TABLE datasets ADD PRIMARY KEY (tenant, id);
      ALTER TABLE dataset_chunks ADD FOREIGN KEY (tenant, dataset_id)
        REFERENCES datasets (tenant, id) ON DELETE CASCADE;
      CREATE INDEX datasets_by_id ON datasets (id, tenant);
      ALTER TABLE jobs DROP CONSTRAINT jobs_request_id_key;
      ALTER TABLE jobs ADD CONSTRAINT jobs_tenant_request_id_key UNIQUE (tenant, request_id);
      CREATE INDEX jobs_by_tenant ON jobs (tenant, id);
    )sql",
};
static_assert(sizeof(kMigrations) / sizeof(kMigrations[0]) == PgJobStore::kSchemaVersion);

// Prepared on every pooled connection.
// Scoped statements take ($all, $tenant) and match every tenant's rows when
// $all is true.
constexpr std::pair<const char*, const char*> kStatements[] = {
    {"put_dataset",
     "INSERT INTO datasets (tenant, id, info, size_bytes, num_chunks) VALUES ($1, $2, $3, $4, 0) "
     "ON CONFLICT (tenant, id) DO NOTHING"},
    {"set_chunks", "UPDATE datasets SET num_chunks = $3 WHERE tenant = $1 AND id = $2"},
    {"put_chunk",
     "INSERT INTO dataset_chunks (tenant, dataset_id, idx, data) VALUES ($1, $2, $3, $4)"},
    {"get_chunk",
     "SELECT data FROM dataset_chunks WHERE tenant = $1 AND dataset_id = $2 AND idx = $3"},
    {"get_dataset_info",
     "SELECT info, num_chunks, tenant FROM datasets WHERE id = $1 AND ($2 OR tenant = $3) "
     "ORDER BY tenant LIMIT 1"},
    {"list_datasets",
     "SELECT info FROM datasets WHERE (id, tenant) > ($1, $5) AND ($2 OR tenant = $3) "
     "ORDER BY id, tenant LIMIT $4"},
    {"lock_dataset",
     "SELECT 1 FROM datasets WHERE id = $1 AND ($2 OR tenant = $3) FOR UPDATE"},
    {"active_jobs_of_dataset",
     "SELECT COUNT(*), MIN(id) FROM jobs WHERE dataset_id = $1 AND state IN ($2, $3) "
     "AND ($4 OR tenant = $5)"},
    {"delete_dataset", "DELETE FROM datasets WHERE id = $1 AND ($2 OR tenant = $3)"},
    {"put_job",
     "INSERT INTO jobs (id, tenant, request_id, dataset_id, state, attempts, info) "
     "VALUES ($1, $2, NULLIF($3, ''), $4, $5, $6, $7) "
     "ON CONFLICT (id) DO UPDATE SET tenant = excluded.tenant, request_id = excluded.request_id, "
     "dataset_id = excluded.dataset_id, state = excluded.state, "
     "attempts = excluded.attempts, info = excluded.info"},
    {"insert_job",
     "INSERT INTO jobs (id, tenant, request_id, dataset_id, state, attempts, info) "
     "VALUES ($1, $2, NULLIF($3, ''), $4, $5, $6, $7)"},
    {"get_job", "SELECT info FROM jobs WHERE id = $1"},
    {"lock_job",
     "SELECT info, COALESCE(lease_token, 0), "
     "lease_expires IS NULL OR lease_expires <= clock_timestamp() "
     "FROM jobs WHERE id = $1 FOR UPDATE"},
    {"write_job",
     "UPDATE jobs SET state = $2, attempts = $3, info = $4, "
     "lease_owner = CASE WHEN $5 THEN lease_owner END, "
     "lease_token = CASE WHEN $5 THEN lease_token END, "
     "lease_expires = CASE WHEN $5 THEN lease_expires END WHERE id = $1"},
    {"find_job_by_request", "SELECT info FROM jobs WHERE tenant = $1 AND request_id = $2"},
    {"list_jobs",
     "SELECT info FROM jobs WHERE id > $1 AND ($2 = 0 OR state = $2) "
     "AND ($3 = '' OR dataset_id = $3) AND ($4 OR tenant = $5) ORDER BY id LIMIT $6"},
    {"delete_job", "DELETE FROM jobs WHERE id = $1"},
    {"last_seq", "SELECT COALESCE(MAX(seq), 0) FROM events WHERE job_id = $1"},
    {"insert_event", "INSERT INTO events (job_id, seq, event) VALUES ($1, $2, $3)"},
    {"list_events", "SELECT event FROM events WHERE job_id = $1 AND seq > $2 ORDER BY seq"},
    {"put_result",
     "INSERT INTO results (job_id, result) VALUES ($1, $2) "
     "ON CONFLICT (job_id) DO UPDATE SET result = excluded.result"},
    {"get_result", "SELECT result FROM results WHERE job_id = $1"},
    {"claim_next",
     "SELECT id, info FROM jobs WHERE state = $1 ORDER BY id LIMIT 1 FOR UPDATE SKIP LOCKED"},
    {"take_lease",
     "UPDATE jobs SET state = $2, attempts = $3, info = $4, lease_owner = $5, "
     "lease_token = nextval('lease_tokens'), "
     "lease_expires = clock_timestamp() + $6 * interval '1 microsecond' "
     "WHERE id = $1 RETURNING lease_token"},
    {"renew_lease",
     "UPDATE jobs SET lease_expires = clock_timestamp() + $3 * interval '1 microsecond' "
     "WHERE id = $1 AND lease_token = $2 AND state = $4 AND lease_expires > clock_timestamp() "
     "RETURNING info"},
    {"expired_leases",
     "SELECT id, COALESCE(lease_token, 0) FROM jobs WHERE state = $1 "
     "AND (lease_expires IS NULL OR lease_expires <= clock_timestamp()) ORDER BY id LIMIT $2"},
    {"count_jobs", "SELECT state, COUNT(*) FROM jobs GROUP BY state"},
};

// By what the caller should do next (retry, fix the request, free space,
// report a bug); see the header.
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

pqxx::binarystring Bytes(const std::string& s) { return pqxx::binarystring(s); }

template <typename Message>
absl::StatusOr<Message> Parse(const pqxx::field& field) {
  const pqxx::binarystring bytes(field);
  Message m;
  if (!m.ParseFromArray(bytes.data(), static_cast<int>(bytes.size()))) {
    return absl::DataLossError(
        absl::StrCat("cannot parse a stored ", Message::descriptor()->name(), " row"));
  }
  return m;
}

int64_t Micros(absl::Duration d) { return absl::ToInt64Microseconds(d); }

// Serialised bytes -> rows of kChunkBytes in dataset_chunks. Errors are kept
// (protobuf only sees `false`) and reported by Finish.
class ChunkWriter : public google::protobuf::io::CopyingOutputStream {
 public:
  ChunkWriter(pqxx::work* txn, std::string tenant, std::string dataset_id)
      : txn_(txn), tenant_(std::move(tenant)), dataset_id_(std::move(dataset_id)) {
    buffer_.reserve(PgJobStore::kChunkBytes);
  }
  bool Write(const void* data, int size) override {
    const char* p = static_cast<const char*>(data);
    while (size > 0) {
      const int n = static_cast<int>(
          std::min<int64_t>(size, PgJobStore::kChunkBytes - static_cast<int64_t>(buffer_.size())));
      buffer_.append(p, n);
      p += n;
      size -= n;
      if (static_cast<int64_t>(buffer_.size()) == PgJobStore::kChunkBytes && !Flush()) {
        return false;
      }
    }
    return true;
  }
  // Writes the last partial chunk; returns the number of chunks, rethrowing
  // a database error raised inside Write.
  int32_t Finish() {
    if (error_) std::rethrow_exception(error_);
    if (!buffer_.empty() && !Flush()) std::rethrow_exception(error_);
    return chunks_;
  }

 private:
  bool Flush() {
    try {
      txn_->exec_prepared0("put_chunk", tenant_, dataset_id_, chunks_,
                           pqxx::binarystring(buffer_.data(), buffer_.size()));
    } catch (...) {
      error_ = std::current_exception();
      return false;
    }
    ++chunks_;
    buffer_.clear();
    return true;
  }
  pqxx::work* txn_;
  const std::string tenant_;
  const std::string dataset_id_;
  std::string buffer_;
  int32_t chunks_ = 0;
  std::exception_ptr error_;
};

// Rows of dataset_chunks -> bytes, one chunk in memory at a time.
class ChunkReader : public google::protobuf::io::CopyingInputStream {
 public:
  ChunkReader(pqxx::work* txn, std::string tenant, std::string dataset_id, int32_t num_chunks)
      : txn_(txn),
        tenant_(std::move(tenant)),
        dataset_id_(std::move(dataset_id)),
        num_chunks_(num_chunks) {}
  int Read(void* buffer, int size) override {
    while (offset_ == chunk_.size()) {
      if (next_ == num_chunks_) return 0;  // end of stream
      try {
        const pqxx::result r = txn_->exec_prepared("get_chunk", tenant_, dataset_id_, next_);
        if (r.empty()) {
          missing_ = true;
          return -1;
        }
        const pqxx::binarystring bytes(r[0][0]);
        chunk_.assign(reinterpret_cast<const char*>(bytes.data()), bytes.size());
      } catch (...) {
        error_ = std::current_exception();
        return -1;
      }
      offset_ = 0;
      ++next_;
    }
    const size_t n = std::min(static_cast<size_t>(size), chunk_.size() - offset_);
    std::memcpy(buffer, chunk_.data() + offset_, n);
    offset_ += n;
    return static_cast<int>(n);
  }
  std::exception_ptr error() const { return error_; }
  bool missing() const { return missing_; }

 private:
  pqxx::work* txn_;
  const std::string tenant_;
  const std::string dataset_id_;
  const int32_t num_chunks_;
  int32_t next_ = 0;
  std::string chunk_;
  size_t offset_ = 0;
  bool missing_ = false;
  std::exception_ptr error_;
};

// The stored job of a locked row, and what its lease says.
struct LockedJob {
  v1::Job job;
  int64_t lease_token = 0;
  bool lease_expired = true;
};

absl::StatusOr<std::optional<LockedJob>> LockJob(pqxx::work& txn, const std::string& id) {
  const pqxx::result r = txn.exec_prepared("lock_job", id);
  if (r.empty()) return std::optional<LockedJob>();
  LockedJob locked;
  CRIRL_ASSIGN_OR_RETURN(locked.job, Parse<v1::Job>(r[0][0]));
  locked.lease_token = r[0][1].as<int64_t>();
  locked.lease_expired = r[0][2].as<bool>();
  return std::optional<LockedJob>(std::move(locked));
}

// Runs `statement` (put_job or insert_job) on the job's row: (id, tenant,
// request_id, dataset_id, state, attempts, info). A unique violation reaches
// the caller as ALREADY_EXISTS; the callers word the message.
void WriteJobRow(pqxx::work& txn, const char* statement, const v1::Job& job) {
  txn.exec_prepared0(statement, job.job_id(), job.tenant(), job.request_id(),
                     job.spec().dataset_id(), int64_t{job.state()}, int64_t{job.attempts()},
                     Bytes(convert::SerializeDeterministic(job)));
}

// Appends the next event of a job whose row the transaction has locked (so
// sequences never race).
void AppendNextEvent(pqxx::work& txn, const v1::Job& job, const std::string& message,
                     const std::string& summary_json) {
  const int64_t last = txn.exec_prepared1("last_seq", job.job_id())[0].as<int64_t>();
  const v1::JobEvent event = MakeJobEvent(job, last + 1, message, summary_json);
  txn.exec_prepared0("insert_event", job.job_id(), event.sequence(),
                     Bytes(convert::SerializeDeterministic(event)));
}

}  // namespace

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

// ------------------------------------------------------------ pool

class PgConnectionPool {
 public:
  explicit PgConnectionPool(PgJobStoreOptions options) : options_(std::move(options)) {}

  // A connection with every statement prepared; throws what libpqxx throws.
  std::unique_ptr<pqxx::connection> Acquire() {
    {
      absl::MutexLock lock(&mu_);
      auto available = [this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
        return !idle_.empty() || open_ < options_.max_connections;
      };
      mu_.Await(absl::Condition(&available));
      if (!idle_.empty()) {
        std::unique_ptr<pqxx::connection> c = std::move(idle_.back());
        idle_.pop_back();
        return c;
      }
      ++open_;
    }
    try {
      auto c = std::make_unique<pqxx::connection>(options_.dsn);
      {
        pqxx::nontransaction session(*c);
        session.exec(absl::StrCat(
            "SET lock_timeout = ", absl::ToInt64Milliseconds(options_.lock_timeout),
            "; SET idle_in_transaction_session_timeout = ",
            absl::ToInt64Milliseconds(options_.idle_in_transaction_timeout)));
      }
      for (const auto& [name, sql] : kStatements) c->prepare(name, sql);
      return c;
    } catch (...) {
      absl::MutexLock lock(&mu_);
      --open_;
      throw;
    }
  }

  void Release(std::unique_ptr<pqxx::connection> c) {
    absl::MutexLock lock(&mu_);
    if (c != nullptr && c->is_open()) {
      idle_.push_back(std::move(c));
    } else {
      --open_;  // broken: the next Acquire opens a fresh one
    }
  }

  const PgJobStoreOptions& options() const { return options_; }

 private:
  const PgJobStoreOptions options_;
  absl::Mutex mu_;
  std::vector<std::unique_ptr<pqxx::connection>> idle_ ABSL_GUARDED_BY(mu_);
  int32_t open_ ABSL_GUARDED_BY(mu_) = 0;
};

PgJobStore::PgJobStore(std::unique_ptr<PgConnectionPool> pool) : pool_(std::move(pool)) {}
PgJobStore::~PgJobStore() = default;

namespace {

// Runs `body` on a pooled connection; converts libpqxx exceptions. An
// exception leaves the transaction (a local of `body`) rolled back; a broken
// connection reports !is_open() and is dropped by Release.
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

}  // namespace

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
