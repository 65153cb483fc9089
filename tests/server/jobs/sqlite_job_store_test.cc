// SqliteJobStore: schema and versioning, datasets, jobs (request_id
// uniqueness), events (ordered sequences), results, error codes, concurrent
// use, and durability across closing and reopening a database file.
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
#include "proto/convert/content_id.h"
#include "tests/support/taxi_fixture.h"
#include "tests/support/temp_dir.h"
#include "tests/support/status_matchers.h"

namespace crirl::jobs {
namespace {

using ::crirl::testutil::StatusIs;

using ::testing::ElementsAre;
using ::testing::HasSubstr;

using testutil::TempDir;

std::unique_ptr<SqliteJobStore> OpenOrDie(const std::string& path) {
  auto store = SqliteJobStore::Open(path);
  EXPECT_TRUE(store.ok()) << store.status();
  return store.ok() ? *std::move(store) : nullptr;
}

// Real Taxi demonstrations (thesis 5.2) as a canonical DatasetContent.
struct TaxiContent {
  v1::DatasetInfo info;
  v1::store::DatasetContent content;
};

const TaxiContent& Taxi() {
  static const TaxiContent* taxi = [] {
    testutil::BuiltDataset built = testutil::BuildContent(
        testutil::TaxiHeader(), testutil::ToChunks(testutil::SampleTaxi(20, 99), /*rewards=*/true,
                                                   testutil::Chunking::kOneChunk));
    return new TaxiContent{std::move(built.info), std::move(built.content)};
  }();
  return *taxi;
}

v1::DatasetInfo SmallDataset(const std::string& id, v1::store::DatasetContent* content) {
  v1::DatasetInfo info;
  info.set_dataset_id(id);
  info.mutable_header()->mutable_finite()->set_num_states(3);
  info.mutable_header()->mutable_finite()->set_num_actions(2);
  info.mutable_header()->set_gamma(0.9);
  info.set_num_steps(1);
  info.set_num_episodes(1);
  *content->mutable_header() = info.header();
  v1::FiniteStep* s = content->add_finite_steps();
  s->set_state(1);
  s->set_action(1);
  return info;
}

v1::Job MakeJob(const std::string& id, const std::string& dataset_id, v1::JobState state,
                const std::string& request_id = "") {
  v1::Job job;
  job.set_job_id(id);
  job.set_request_id(request_id);
  job.mutable_spec()->set_dataset_id(dataset_id);
  job.mutable_spec()->mutable_boltzmann()->set_eps(0.1);
  (*job.mutable_spec()->mutable_labels())["owner"] = "test";
  job.set_state(state);
  return job;
}

v1::JobEvent MakeEvent(const std::string& job_id, int64_t sequence, const std::string& phase) {
  v1::JobEvent e;
  e.set_job_id(job_id);
  e.set_sequence(sequence);
  e.set_phase(phase);
  e.set_state(v1::JOB_STATE_RUNNING);
  return e;
}

std::string Bytes(const google::protobuf::MessageLite& m) {
  return convert::SerializeDeterministic(m);
}

std::vector<std::string> JobIds(const std::vector<v1::Job>& jobs) {
  std::vector<std::string> ids;
  for (const v1::Job& j : jobs) ids.push_back(j.job_id());
  return ids;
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

// ------------------------------------------------------------ datasets

TEST(SqliteJobStore, PutDatasetIsIdempotentByContentId) {
  auto store = OpenOrDie(":memory:");
  const TaxiContent& taxi = Taxi();
  auto created = store->PutDataset(taxi.info, taxi.content);
  ASSERT_TRUE(created.ok()) << created.status();
  EXPECT_TRUE(*created);
  auto again = store->PutDataset(taxi.info, taxi.content);
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_FALSE(*again);

  auto info = store->GetDatasetInfo(Scope::All(), taxi.info.dataset_id());
  ASSERT_TRUE(info.ok()) << info.status();
  EXPECT_EQ(info->dataset_id(), taxi.info.dataset_id());
  EXPECT_EQ(info->num_steps(), taxi.info.num_steps());
  EXPECT_TRUE(info->has_create_time());
  EXPECT_GT(info->create_time().seconds(), 0);
  auto content = store->GetDatasetContent(taxi.info.dataset_id());
  ASSERT_TRUE(content.ok()) << content.status();
  EXPECT_EQ(Bytes(*content), Bytes(taxi.content));
  EXPECT_EQ(*convert::ContentId(Bytes(*content)), taxi.info.dataset_id());
}

TEST(SqliteJobStore, MissingDatasetIsNotFound) {
  auto store = OpenOrDie(":memory:");
  EXPECT_THAT(store->GetDatasetInfo(Scope::All(), "sha256:00").status(), StatusIs(absl::StatusCode::kNotFound));
  EXPECT_THAT(store->GetDatasetContent("sha256:00").status(), StatusIs(absl::StatusCode::kNotFound));
  EXPECT_THAT(store->DeleteDataset(Scope::All(), "sha256:00"), StatusIs(absl::StatusCode::kNotFound));
}

TEST(SqliteJobStore, EmptyIdsAreInvalid) {
  auto store = OpenOrDie(":memory:");
  v1::store::DatasetContent content;
  EXPECT_EQ(store->PutDataset(v1::DatasetInfo(), content).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(store->PutJob(v1::Job()), StatusIs(absl::StatusCode::kInvalidArgument));
}

TEST(SqliteJobStore, ListDatasetsPagesInIdOrder) {
  auto store = OpenOrDie(":memory:");
  for (const char* id : {"sha256:c", "sha256:a", "sha256:b", "sha256:d"}) {
    v1::store::DatasetContent content;
    ASSERT_TRUE(store->PutDataset(SmallDataset(id, &content), content).ok());
  }
  auto first = store->ListDatasets(Scope::All(), "", 3);
  ASSERT_TRUE(first.ok()) << first.status();
  ASSERT_EQ(first->size(), 3u);
  EXPECT_EQ((*first)[0].dataset_id(), "sha256:a");
  EXPECT_EQ((*first)[2].dataset_id(), "sha256:c");
  auto rest = store->ListDatasets(Scope::All(), (*first)[2].dataset_id(), 3);
  ASSERT_TRUE(rest.ok());
  ASSERT_EQ(rest->size(), 1u);
  EXPECT_EQ((*rest)[0].dataset_id(), "sha256:d");
  auto all = store->ListDatasets(Scope::All(), "", 0);
  ASSERT_TRUE(all.ok());
  EXPECT_EQ(all->size(), 4u);
}

TEST(SqliteJobStore, DeleteDatasetRefusedWhileQueuedOrRunningJobsUseIt) {
  auto store = OpenOrDie(":memory:");
  v1::store::DatasetContent content;
  const v1::DatasetInfo info = SmallDataset("sha256:d1", &content);
  ASSERT_TRUE(store->PutDataset(info, content).ok());
  ASSERT_TRUE(store->PutJob(MakeJob("job-1", "sha256:d1", v1::JOB_STATE_QUEUED)).ok());
  absl::Status st = store->DeleteDataset(Scope::All(), "sha256:d1");
  EXPECT_THAT(st, StatusIs(absl::StatusCode::kFailedPrecondition)) << st;
  EXPECT_THAT(std::string(st.message()), HasSubstr("job-1"));

  ASSERT_TRUE(store->PutJob(MakeJob("job-1", "sha256:d1", v1::JOB_STATE_RUNNING)).ok());
  EXPECT_THAT(store->DeleteDataset(Scope::All(), "sha256:d1"), StatusIs(absl::StatusCode::kFailedPrecondition));

  ASSERT_TRUE(store->PutJob(MakeJob("job-1", "sha256:d1", v1::JOB_STATE_SUCCEEDED)).ok());
  ASSERT_TRUE(store->PutJob(MakeJob("job-2", "sha256:d1", v1::JOB_STATE_CANCELLED)).ok());
  ASSERT_TRUE(store->DeleteDataset(Scope::All(), "sha256:d1").ok());
  EXPECT_THAT(store->GetDatasetInfo(Scope::All(), "sha256:d1").status(), StatusIs(absl::StatusCode::kNotFound));
}

// ------------------------------------------------------------ jobs

TEST(SqliteJobStore, PutJobInsertsAndReplaces) {
  auto store = OpenOrDie(":memory:");
  v1::Job job = MakeJob("job-1", "sha256:x", v1::JOB_STATE_QUEUED, "req-1");
  ASSERT_TRUE(store->PutJob(job).ok());
  auto got = store->GetJob("job-1");
  ASSERT_TRUE(got.ok()) << got.status();
  EXPECT_EQ(Bytes(*got), Bytes(job));

  job.set_state(v1::JOB_STATE_RUNNING);
  job.set_phase("eco_q");
  job.set_progress(0.2);
  ASSERT_TRUE(store->PutJob(job).ok());
  got = store->GetJob("job-1");
  ASSERT_TRUE(got.ok());
  EXPECT_EQ(got->state(), v1::JOB_STATE_RUNNING);
  EXPECT_EQ(got->phase(), "eco_q");
  EXPECT_THAT(store->GetJob("job-2").status(), StatusIs(absl::StatusCode::kNotFound));
}

TEST(SqliteJobStore, RequestIdIsUniqueAcrossJobs) {
  auto store = OpenOrDie(":memory:");
  ASSERT_TRUE(store->PutJob(MakeJob("job-1", "sha256:x", v1::JOB_STATE_QUEUED, "req")).ok());
  const absl::Status st = store->PutJob(MakeJob("job-2", "sha256:y", v1::JOB_STATE_QUEUED, "req"));
  EXPECT_THAT(st, StatusIs(absl::StatusCode::kAlreadyExists)) << st;
  // The holder is untouched and the other job was not written.
  auto holder = store->FindJobByRequestId("", "req");
  ASSERT_TRUE(holder.ok()) << holder.status();
  ASSERT_TRUE(holder->has_value());
  EXPECT_EQ((*holder)->job_id(), "job-1");
  EXPECT_THAT(store->GetJob("job-2").status(), StatusIs(absl::StatusCode::kNotFound));
  // Jobs without a request_id never conflict.
  EXPECT_TRUE(store->PutJob(MakeJob("job-3", "sha256:x", v1::JOB_STATE_QUEUED)).ok());
  EXPECT_TRUE(store->PutJob(MakeJob("job-4", "sha256:x", v1::JOB_STATE_QUEUED)).ok());
  auto none = store->FindJobByRequestId("", "other");
  ASSERT_TRUE(none.ok());
  EXPECT_FALSE(none->has_value());
  auto empty = store->FindJobByRequestId("", "");
  ASSERT_TRUE(empty.ok());
  EXPECT_FALSE(empty->has_value());
}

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

TEST(SqliteJobStore, ListJobsFiltersAndPages) {
  auto store = OpenOrDie(":memory:");
  ASSERT_TRUE(store->PutJob(MakeJob("job-3", "sha256:a", v1::JOB_STATE_QUEUED)).ok());
  ASSERT_TRUE(store->PutJob(MakeJob("job-1", "sha256:a", v1::JOB_STATE_SUCCEEDED)).ok());
  ASSERT_TRUE(store->PutJob(MakeJob("job-2", "sha256:b", v1::JOB_STATE_QUEUED)).ok());
  ASSERT_TRUE(store->PutJob(MakeJob("job-4", "sha256:b", v1::JOB_STATE_RUNNING)).ok());

  auto all = store->ListJobs(Scope::All(), v1::JOB_STATE_UNSPECIFIED, "", "", 0);
  ASSERT_TRUE(all.ok()) << all.status();
  EXPECT_THAT(JobIds(*all), ElementsAre("job-1", "job-2", "job-3", "job-4"));
  auto queued = store->ListJobs(Scope::All(), v1::JOB_STATE_QUEUED, "", "", 10);
  ASSERT_TRUE(queued.ok());
  EXPECT_THAT(JobIds(*queued), ElementsAre("job-2", "job-3"));
  auto of_b = store->ListJobs(Scope::All(), v1::JOB_STATE_UNSPECIFIED, "sha256:b", "", 10);
  ASSERT_TRUE(of_b.ok());
  EXPECT_THAT(JobIds(*of_b), ElementsAre("job-2", "job-4"));
  auto queued_a = store->ListJobs(Scope::All(), v1::JOB_STATE_QUEUED, "sha256:a", "", 10);
  ASSERT_TRUE(queued_a.ok());
  EXPECT_THAT(JobIds(*queued_a), ElementsAre("job-3"));
  auto page = store->ListJobs(Scope::All(), v1::JOB_STATE_UNSPECIFIED, "", "job-1", 2);
  ASSERT_TRUE(page.ok());
  EXPECT_THAT(JobIds(*page), ElementsAre("job-2", "job-3"));
}

TEST(SqliteJobStore, DeleteJobRemovesEventsAndResult) {
  auto store = OpenOrDie(":memory:");
  ASSERT_TRUE(store->PutJob(MakeJob("job-1", "sha256:a", v1::JOB_STATE_SUCCEEDED, "r")).ok());
  ASSERT_TRUE(store->AppendEvent(MakeEvent("job-1", 1, "bc")).ok());
  v1::store::StoredResult result;
  result.mutable_header()->set_job_id("job-1");
  ASSERT_TRUE(store->PutResult("job-1", result).ok());
  ASSERT_TRUE(store->DeleteJob("job-1").ok());
  EXPECT_THAT(store->GetJob("job-1").status(), StatusIs(absl::StatusCode::kNotFound));
  EXPECT_THAT(store->GetResult("job-1").status(), StatusIs(absl::StatusCode::kNotFound));
  EXPECT_THAT(store->ListEvents("job-1", 0).status(), StatusIs(absl::StatusCode::kNotFound));
  EXPECT_THAT(store->DeleteJob("job-1"), StatusIs(absl::StatusCode::kNotFound));
  // The request_id is free again, and a new job of the same id starts a new log.
  ASSERT_TRUE(store->PutJob(MakeJob("job-1", "sha256:a", v1::JOB_STATE_QUEUED, "r")).ok());
  EXPECT_TRUE(store->AppendEvent(MakeEvent("job-1", 1, "")).ok());
}

// ------------------------------------------------------------ events

TEST(SqliteJobStore, EventsAreOrderedBySequence) {
  auto store = OpenOrDie(":memory:");
  ASSERT_TRUE(store->PutJob(MakeJob("job-1", "sha256:a", v1::JOB_STATE_RUNNING)).ok());
  const std::vector<std::string> phases = {"bc", "occupancy", "eco_q", "eco_r"};
  for (size_t i = 0; i < phases.size(); ++i) {
    ASSERT_TRUE(store->AppendEvent(MakeEvent("job-1", static_cast<int64_t>(i + 1), phases[i])).ok());
  }
  auto all = store->ListEvents("job-1", 0);
  ASSERT_TRUE(all.ok()) << all.status();
  ASSERT_EQ(all->size(), 4u);
  for (size_t i = 0; i < phases.size(); ++i) {
    EXPECT_EQ((*all)[i].sequence(), static_cast<int64_t>(i + 1));
    EXPECT_EQ((*all)[i].phase(), phases[i]);
  }
  auto after = store->ListEvents("job-1", 2);
  ASSERT_TRUE(after.ok());
  ASSERT_EQ(after->size(), 2u);
  EXPECT_EQ((*after)[0].phase(), "eco_q");
  auto none = store->ListEvents("job-1", 4);
  ASSERT_TRUE(none.ok());
  EXPECT_TRUE(none->empty());
}

TEST(SqliteJobStore, EventSequenceErrors) {
  auto store = OpenOrDie(":memory:");
  EXPECT_THAT(store->AppendEvent(MakeEvent("job-x", 1, "")), StatusIs(absl::StatusCode::kNotFound));
  EXPECT_THAT(store->ListEvents("job-x", 0).status(), StatusIs(absl::StatusCode::kNotFound));
  ASSERT_TRUE(store->PutJob(MakeJob("job-1", "sha256:a", v1::JOB_STATE_RUNNING)).ok());
  EXPECT_EQ(store->AppendEvent(MakeEvent("job-1", 2, "")).code(),
            absl::StatusCode::kFailedPrecondition);
  ASSERT_TRUE(store->AppendEvent(MakeEvent("job-1", 1, "")).ok());
  EXPECT_EQ(store->AppendEvent(MakeEvent("job-1", 1, "")).code(),
            absl::StatusCode::kAlreadyExists);
  EXPECT_EQ(store->AppendEvent(MakeEvent("job-1", 0, "")).code(),
            absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(store->AppendEvent(MakeEvent("job-1", 3, "")).code(),
            absl::StatusCode::kFailedPrecondition);
  EXPECT_TRUE(store->AppendEvent(MakeEvent("job-1", 2, "")).ok());
}

// ------------------------------------------------------------ results

TEST(SqliteJobStore, ResultsRoundTripAndReplace) {
  auto store = OpenOrDie(":memory:");
  v1::store::StoredResult result;
  result.mutable_header()->set_job_id("job-1");
  result.mutable_header()->set_num_states(501);
  for (int s = 0; s < 501; ++s) {
    v1::FeatureRow* row = result.add_table();
    for (int a = 0; a < 6; ++a) row->add_values(s * 0.5 - a);
  }
  EXPECT_THAT(store->PutResult("job-1", result), StatusIs(absl::StatusCode::kNotFound));
  ASSERT_TRUE(store->PutJob(MakeJob("job-1", "sha256:a", v1::JOB_STATE_SUCCEEDED)).ok());
  EXPECT_THAT(store->GetResult("job-1").status(), StatusIs(absl::StatusCode::kNotFound));
  ASSERT_TRUE(store->PutResult("job-1", result).ok());
  auto got = store->GetResult("job-1");
  ASSERT_TRUE(got.ok()) << got.status();
  EXPECT_EQ(Bytes(*got), Bytes(result));
  result.mutable_header()->set_num_actions(6);
  ASSERT_TRUE(store->PutResult("job-1", result).ok());
  got = store->GetResult("job-1");
  ASSERT_TRUE(got.ok());
  EXPECT_EQ(got->header().num_actions(), 6);
}

// ------------------------------------------------------------ concurrency

TEST(SqliteJobStore, ConcurrentWritersAndReaders) {
  TempDir dir;
  auto store = OpenOrDie(dir.File("concurrent.db"));
  constexpr int kThreads = 4;
  constexpr int kEvents = 25;
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      const std::string id = absl::StrCat("job-", t);
      ASSERT_TRUE(store->PutJob(MakeJob(id, "sha256:a", v1::JOB_STATE_RUNNING,
                                        absl::StrCat("req-", t)))
                      .ok());
      for (int i = 1; i <= kEvents; ++i) {
        ASSERT_TRUE(store->AppendEvent(MakeEvent(id, i, "select")).ok());
        ASSERT_TRUE(store->ListJobs(Scope::All(), v1::JOB_STATE_RUNNING, "", "", 0).ok());
      }
    });
  }
  for (std::thread& t : threads) t.join();
  for (int t = 0; t < kThreads; ++t) {
    auto events = store->ListEvents(absl::StrCat("job-", t), 0);
    ASSERT_TRUE(events.ok()) << events.status();
    EXPECT_EQ(events->size(), static_cast<size_t>(kEvents));
  }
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
