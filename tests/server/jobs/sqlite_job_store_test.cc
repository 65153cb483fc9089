// What only SqliteJobStore does: opening (in memory, unopenable paths),
// WAL and the schema version, refusing a newer schema, migrating a
// version-1 file, durability across closing and reopening a database file,
// and an unreadable row. The JobStore contract itself (datasets, jobs,
// events, results, concurrent use) runs on SQLite and PostgreSQL in
// job_store_contract_test.cc.
#include "server/jobs/sqlite_job_store.h"

#include <sqlite3.h>
#include <memory>
#include <string>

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
  auto list = (*store)->ListDatasets(Scope::All(), "", 10);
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
