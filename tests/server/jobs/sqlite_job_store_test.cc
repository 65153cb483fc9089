// What only SqliteJobStore does: opening (in memory, unopenable paths),
// WAL and the schema version, refusing a newer schema, migrating a
// version-1 file, durability across closing and reopening a database file,
// and an unreadable row. The JobStore contract itself (datasets, jobs,
// events, results, concurrent use) runs on SQLite and PostgreSQL in
// job_store_contract_test.cc.
#include "server/jobs/sqlite_job_store.h"

#include <sqlite3.h>
#include <sys/stat.h>

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>

#include "absl/status/status.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/server/jobs/store_test_util.h"
#include "tests/support/temp_dir.h"
#include "tests/support/status_matchers.h"

namespace crirl::jobs {
namespace {

using ::crirl::testutil::StatusIs;

using ::testing::ElementsAre;
using ::testing::HasSubstr;

using testutil::TempDir;
using namespace store_test;  // NOLINT

std::unique_ptr<SqliteJobStore> OpenOrDie(const std::string& path) {
  auto store = SqliteJobStore::Open(path);
  EXPECT_TRUE(store.ok()) << store.status();
  return store.ok() ? *std::move(store) : nullptr;
}

// ------------------------------------------------------------ open

TEST(SqliteJobStore, OpensInMemory) {
  auto store = SqliteJobStore::Open(":memory:");
  ASSERT_TRUE(store.ok()) << store.status();
  auto list = (*store)->ListDatasets(Scope::All(), "", "", 10);
  ASSERT_TRUE(list.ok()) << list.status();
  EXPECT_TRUE(list->empty());
}

TEST(SqliteJobStore, UnopenablePathIsUnavailable) {
  auto store = SqliteJobStore::Open("/nonexistent-crirl-dir/sub/jobs.db");
  EXPECT_THAT(store.status(), StatusIs(absl::StatusCode::kUnavailable)) << store.status();
}

TEST(SqliteJobStore, FileUsesWalAndRecordsTheSchemaVersion) {
  TempDir dir;
  const std::string path = dir.File("jobs.db");
  OpenOrDie(path).reset();
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  auto pragma = [&](const char* sql) {
    sqlite3_stmt* stmt = nullptr;
    EXPECT_EQ(sqlite3_prepare_v2(db, sql, -1, &stmt, nullptr), SQLITE_OK);
    EXPECT_EQ(sqlite3_step(stmt), SQLITE_ROW);
    std::string value(reinterpret_cast<const char*>(sqlite3_column_text(stmt, 0)));
    sqlite3_finalize(stmt);
    return value;
  };
  EXPECT_EQ(pragma("PRAGMA journal_mode"), "wal");
  EXPECT_EQ(pragma("PRAGMA user_version"), "2");
  sqlite3_close(db);
}

TEST(SqliteJobStore, NewerSchemaVersionIsRefused) {
  TempDir dir;
  const std::string path = dir.File("future.db");
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db, "PRAGMA user_version = 7", nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(db);
  auto store = SqliteJobStore::Open(path);
  EXPECT_THAT(store.status(), StatusIs(absl::StatusCode::kFailedPrecondition)) << store.status();
  EXPECT_THAT(std::string(store.status().message()), HasSubstr("schema version 7"));
}

// ------------------------------------------------------------ migration

// Tenancy itself is in job_store_contract_test.cc (both stores).

// A version-1 file (before tenants) is migrated in place: its rows belong
// to tenant "".
TEST(SqliteJobStore, VersionOneStoreIsMigratedToTenants) {
  TempDir dir;
  const std::string path = dir.File("v1.db");
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  const char* v1_schema = R"sql(
    CREATE TABLE datasets (id TEXT PRIMARY KEY NOT NULL, info BLOB NOT NULL,
                           content BLOB NOT NULL, created INTEGER NOT NULL);
    CREATE TABLE jobs (id TEXT PRIMARY KEY NOT NULL, request_id TEXT UNIQUE,
                       dataset_id TEXT NOT NULL, state INTEGER NOT NULL, info BLOB NOT NULL);
    CREATE TABLE events (job_id TEXT NOT NULL, seq INTEGER NOT NULL, event BLOB NOT NULL,
                         PRIMARY KEY (job_id, seq)) WITHOUT ROWID;
    CREATE TABLE results (job_id TEXT PRIMARY KEY NOT NULL, result BLOB NOT NULL);
    INSERT INTO jobs VALUES ('job-old', 'req-old', 'sha256:x', 3, x'');
    PRAGMA user_version = 1;
  )sql";
  ASSERT_EQ(sqlite3_exec(db, v1_schema, nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(db);
  auto store = OpenOrDie(path);
  ASSERT_NE(store, nullptr);
  auto found = store->FindJobByRequestId("", "req-old");
  ASSERT_TRUE(found.ok()) << found.status();
  EXPECT_TRUE(found->has_value());
  EXPECT_EQ(store->ListJobs(Scope::Tenant(""), v1::JOB_STATE_UNSPECIFIED, "", "", 0)->size(), 1u);
}

// ------------------------------------------------------------ durability

TEST(SqliteJobStore, DataSurvivesClosingAndReopening) {
  TempDir dir;
  const std::string path = dir.File("durable.db");
  const TaxiContent& taxi = Taxi();
  v1::store::StoredResult result;
  result.mutable_header()->set_job_id("job-1");
  result.add_table()->add_values(1.5);
  {
    auto store = OpenOrDie(path);
    ASSERT_TRUE(store->PutDataset(taxi.info, taxi.content).ok());
    ASSERT_TRUE(
        store->PutJob(MakeJob("job-1", taxi.info.dataset_id(), v1::JOB_STATE_SUCCEEDED, "r1"))
            .ok());
    ASSERT_TRUE(store->PutJob(MakeJob("job-2", taxi.info.dataset_id(), v1::JOB_STATE_QUEUED))
                    .ok());
    ASSERT_TRUE(store->AppendEvent(MakeEvent("job-1", 1, "bc")).ok());
    ASSERT_TRUE(store->AppendEvent(MakeEvent("job-1", 2, "done")).ok());
    ASSERT_TRUE(store->PutResult("job-1", result).ok());
  }
  auto store = OpenOrDie(path);
  auto content = store->GetDatasetContent(taxi.info.dataset_id());
  ASSERT_TRUE(content.ok()) << content.status();
  EXPECT_EQ(Bytes(*content), Bytes(taxi.content));
  auto created = store->PutDataset(taxi.info, taxi.content);
  ASSERT_TRUE(created.ok());
  EXPECT_FALSE(*created);
  auto job = store->FindJobByRequestId("", "r1");
  ASSERT_TRUE(job.ok() && job->has_value());
  EXPECT_EQ((*job)->job_id(), "job-1");
  auto queued = store->ListJobs(Scope::All(), v1::JOB_STATE_QUEUED, "", "", 0);
  ASSERT_TRUE(queued.ok());
  EXPECT_THAT(JobIds(*queued), ElementsAre("job-2"));
  auto events = store->ListEvents("job-1", 0);
  ASSERT_TRUE(events.ok());
  ASSERT_EQ(events->size(), 2u);
  EXPECT_EQ((*events)[1].phase(), "done");
  EXPECT_TRUE(store->AppendEvent(MakeEvent("job-1", 3, "after")).ok());
  auto got = store->GetResult("job-1");
  ASSERT_TRUE(got.ok());
  EXPECT_EQ(Bytes(*got), Bytes(result));
  // The schema survives too: the dataset is still protected by job-2.
  EXPECT_EQ(store->DeleteDataset(Scope::All(), taxi.info.dataset_id()).code(),
            absl::StatusCode::kFailedPrecondition);
}

// ------------------------------------------------------------ WAL

int64_t FileSize(const std::string& path) {
  struct stat st {};
  return stat(path.c_str(), &st) == 0 ? static_cast<int64_t>(st.st_size) : -1;
}

// A dataset content of about `bytes` bytes (1e5 one-step episodes' worth of
// finite steps per 600 kB): one commit that writes that many WAL frames.
v1::DatasetInfo LargeDataset(const std::string& id, int64_t bytes,
                             v1::store::DatasetContent* content) {
  v1::DatasetInfo info = SmallDataset(id, content);
  const int64_t steps = bytes / 6;
  for (int64_t i = 1; i < steps; ++i) {
    v1::FiniteStep* s = content->add_finite_steps();
    s->set_state(static_cast<int32_t>(1 + i % 2));
    s->set_action(static_cast<int32_t>(1 + i % 2));
  }
  info.set_num_steps(steps);
  return info;
}

// Waits (without a time budget of its own: the 60 s bound only keeps a broken
// checkpointer from hanging the suite) for the background checkpointer to
// have run `n` times.
SqliteJobStore::CheckpointStats AwaitCheckpoints(const SqliteJobStore& store, int64_t n) {
  for (int i = 0; i < 6000 && store.Checkpoints().checkpoints < n; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return store.Checkpoints();
}

// A store in a fresh directory that took a ~6 MB dataset in one commit
// (more than kCheckpointFrames (1000) 4 KiB frames), once the background
// checkpointer has run after it.
struct StoreWithLargeDataset {
  explicit StoreWithLargeDataset(const std::string& name)
      : path(dir.File(name)), store(OpenOrDie(path)) {
    info = LargeDataset("sha256:large", 6 << 20, &content);
    if (store == nullptr) return;
    put = store->PutDataset(info, content).status();
    stats = AwaitCheckpoints(*store, 1);
  }
  TempDir dir;
  const std::string path;
  std::unique_ptr<SqliteJobStore> store;
  v1::store::DatasetContent content;
  v1::DatasetInfo info;
  absl::Status put;
  SqliteJobStore::CheckpointStats stats;
};

TEST(SqliteJobStore, CheckpointerCopiesTheWalIntoTheDatabaseFileWhileOpen) {
  StoreWithLargeDataset s("wal.db");
  ASSERT_NE(s.store, nullptr);
  ASSERT_TRUE(s.put.ok()) << s.put;
  ASSERT_GE(s.stats.checkpoints, 1);
  EXPECT_TRUE(s.stats.last_error.ok()) << s.stats.last_error;
  EXPECT_GT(s.stats.wal_frames, SqliteJobStore::kCheckpointFrames);
  EXPECT_EQ(s.stats.copied_frames, s.stats.wal_frames);
  // The content is in the database file itself, not only in the WAL (it
  // stayed at 4 KiB before: the checkpoint connection had no WAL open).
  EXPECT_GT(FileSize(s.path), int64_t{5} << 20);
  // The next commit restarts the WAL and cuts it back to the size limit.
  ASSERT_TRUE(s.store->PutJob(MakeJob("job-1", s.info.dataset_id(), v1::JOB_STATE_QUEUED)).ok());
  EXPECT_LE(FileSize(s.path + "-wal"), SqliteJobStore::kWalSizeLimitBytes);
  auto got = s.store->GetDatasetContent(s.info.dataset_id());
  ASSERT_TRUE(got.ok()) << got.status();
  EXPECT_EQ(got->finite_steps_size(), s.content.finite_steps_size());
}

TEST(SqliteJobStore, WalStaysBoundedUnderManySmallCommits) {
  TempDir dir;
  const std::string path = dir.File("jobs.db");
  auto store = OpenOrDie(path);
  ASSERT_NE(store, nullptr);
  const TaxiContent& taxi = Taxi();
  ASSERT_TRUE(store->PutDataset(taxi.info, taxi.content).ok());
  // Job rows with events and results, as a running server writes them.
  v1::store::StoredResult result;
  for (int v = 0; v < 3006; ++v) result.add_table()->add_values(0.25 * v);
  int64_t max_wal = 0;
  for (int i = 0; i < 400; ++i) {
    const std::string id = "job-" + std::to_string(i);
    ASSERT_TRUE(store->PutJob(MakeJob(id, taxi.info.dataset_id(), v1::JOB_STATE_SUCCEEDED)).ok());
    ASSERT_TRUE(store->AppendEvent(MakeEvent(id, 1, "bc")).ok());
    ASSERT_TRUE(store->PutResult(id, result).ok());
    max_wal = std::max(max_wal, FileSize(path + "-wal"));
  }
  const SqliteJobStore::CheckpointStats stats = AwaitCheckpoints(*store, 1);
  EXPECT_GE(stats.checkpoints, 1);
  EXPECT_TRUE(stats.last_error.ok()) << stats.last_error;
  EXPECT_GT(stats.total_copied_frames + stats.inline_checkpoints, 0);
  // 400 results of 3006 doubles are ~10 MB of pages: without checkpoints the
  // WAL would hold them all (32 MB with a background checkpointer alone).
  EXPECT_LT(max_wal, int64_t{8} << 20)
      << "largest WAL seen: " << max_wal << " bytes; " << stats.checkpoints
      << " background and " << stats.inline_checkpoints << " inline checkpoints";
  EXPECT_GT(FileSize(path), int64_t{4} << 20);
}

TEST(SqliteJobStore, ADeletedDatasetGivesItsSpaceBackToTheFileSystem) {
  StoreWithLargeDataset s("shrink.db");
  ASSERT_NE(s.store, nullptr);
  ASSERT_TRUE(s.put.ok()) << s.put;
  const int64_t full = FileSize(s.path);
  EXPECT_GT(full, int64_t{5} << 20);
  ASSERT_TRUE(s.store->DeleteDataset(Scope::All(), s.info.dataset_id()).ok());
  // auto_vacuum = INCREMENTAL on a new file, a vacuum and a checkpoint after
  // the delete: the file is back to its tables' few pages.
  EXPECT_LT(FileSize(s.path), int64_t{256} << 10) << "was " << full << " bytes";
}

TEST(SqliteJobStore, UnreadableRowIsDataLoss) {
  TempDir dir;
  const std::string path = dir.File("corrupt.db");
  {
    auto store = OpenOrDie(path);
    ASSERT_TRUE(store->PutJob(MakeJob("job-1", "sha256:a", v1::JOB_STATE_QUEUED)).ok());
  }
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db, "UPDATE jobs SET info = x'ffffffff' WHERE id = 'job-1'", nullptr,
                         nullptr, nullptr),
            SQLITE_OK);
  sqlite3_close(db);
  auto store = OpenOrDie(path);
  EXPECT_THAT(store->GetJob("job-1").status(), StatusIs(absl::StatusCode::kDataLoss));
}

}  // namespace
}  // namespace crirl::jobs
