// SqliteJobStore specifics: opening, WAL and schema versioning, durability
// across closing and reopening a database file, unreadable rows. The
// behaviour every JobStore shares is in job_store_contract_test.cc.
#include "server/jobs/sqlite_job_store.h"

#include <sqlite3.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/envs/taxi.h"
#include "core/envs/taxi_expert.h"
#include "core/finite_mdp.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "proto/convert/convert.h"
#include "tests/server/jobs/store_test_util.h"

namespace crirl::jobs {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using namespace store_test;  // NOLINT

// A fresh directory under the test temp dir, removed at the end.
class TempDir {
 public:
  TempDir() {
    static int counter = 0;
    path_ = std::filesystem::path(::testing::TempDir()) /
            absl::StrCat("crirl_store_test_", getpid(), "_", counter++);
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() { std::filesystem::remove_all(path_); }
  std::string File(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

std::unique_ptr<SqliteJobStore> OpenOrDie(const std::string& path) {
  auto store = SqliteJobStore::Open(path);
  EXPECT_TRUE(store.ok()) << store.status();
  return store.ok() ? *std::move(store) : nullptr;
}

// ------------------------------------------------------------ open

TEST(SqliteJobStore, OpensInMemory) {
  auto store = SqliteJobStore::Open(":memory:");
  ASSERT_TRUE(store.ok()) << store.status();
  auto list = (*store)->ListDatasets("", 10);
  ASSERT_TRUE(list.ok()) << list.status();
  EXPECT_TRUE(list->empty());
}

TEST(SqliteJobStore, UnopenablePathIsUnavailable) {
  auto store = SqliteJobStore::Open("/nonexistent-crirl-dir/sub/jobs.db");
  EXPECT_EQ(store.status().code(), absl::StatusCode::kUnavailable) << store.status();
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
  EXPECT_EQ(pragma("PRAGMA user_version"), "1");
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
  EXPECT_EQ(store.status().code(), absl::StatusCode::kFailedPrecondition) << store.status();
  EXPECT_THAT(std::string(store.status().message()), HasSubstr("schema version 7"));
}

// ------------------------------------------------------------ datasets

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
  auto job = store->FindJobByRequestId("r1");
  ASSERT_TRUE(job.ok() && job->has_value());
  EXPECT_EQ((*job)->job_id(), "job-1");
  auto queued = store->ListJobs(v1::JOB_STATE_QUEUED, "", "", 0);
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
  EXPECT_EQ(store->DeleteDataset(taxi.info.dataset_id()).code(),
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
  EXPECT_EQ(store->GetJob("job-1").status().code(), absl::StatusCode::kDataLoss);
}

}  // namespace
}  // namespace crirl::jobs
