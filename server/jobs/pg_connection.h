// The PostgreSQL store's private helpers, shared by pg_job_store.cc (the
// queries) and pg_connection.cc: the error mapping, protobuf rows, dataset
// chunk streams, the job-row helpers and the connection pool. Private to
// server/jobs: nothing outside includes it.
#ifndef CRIRL_SERVER_JOBS_PG_CONNECTION_H_
#define CRIRL_SERVER_JOBS_PG_CONNECTION_H_

#include <google/protobuf/io/zero_copy_stream_impl_lite.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <exception>
#include <functional>
#include <memory>
#include <optional>
#include <pqxx/pqxx>
#include <string>
#include <utility>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "server/jobs/pg_job_store.h"
#include "server/jobs/pg_schema.h"

namespace crirl::jobs {
namespace pg_internal {

// By what the caller should do next (retry, fix the request, free space,
// report a bug); see the header.
absl::Status FromSqlState(const std::string& state, const std::string& message);

absl::Status FromException(const char* what);

inline pqxx::binarystring Bytes(const std::string& s) { return pqxx::binarystring(s); }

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

inline int64_t Micros(absl::Duration d) { return absl::ToInt64Microseconds(d); }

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

absl::StatusOr<std::optional<LockedJob>> LockJob(pqxx::work& txn, const std::string& id);

// Runs `statement` (put_job or insert_job) on the job's row: (id, tenant,
// request_id, dataset_id, state, attempts, info). A unique violation reaches
// the caller as ALREADY_EXISTS; the callers word the message.
void WriteJobRow(pqxx::work& txn, const char* statement, const v1::Job& job);

// Appends the next event of a job whose row the transaction has locked (so
// sequences never race).
void AppendNextEvent(pqxx::work& txn, const v1::Job& job, const std::string& message,
                     const std::string& summary_json);

}  // namespace pg_internal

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
      for (size_t i = 0; i < pg_internal::kNumStatements; ++i) {
        c->prepare(pg_internal::kStatements[i].name, pg_internal::kStatements[i].sql);
      }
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

namespace pg_internal {

// Runs `body` on a pooled connection; converts libpqxx exceptions. An
// exception leaves the transaction (a local of `body`) rolled back; a broken
// connection reports !is_open() and is dropped by Release.
absl::Status WithConnection(PgConnectionPool* pool, const char* what,
                            const std::function<absl::Status(pqxx::connection&)>& body);

}  // namespace pg_internal
}  // namespace crirl::jobs

#endif  // CRIRL_SERVER_JOBS_PG_CONNECTION_H_
