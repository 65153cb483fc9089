// The JobStore contract, run against both stores: SQLite (a file in a temp
// dir) and PostgreSQL (a fresh database on the server of the CTest fixture
// `postgres`; skipped with the reason when there is none). Datasets (also
// a multi-chunk one), jobs and request_id uniqueness, events, results, and
// the operations that let replicas share a store: atomic CreateJob /
// UpdateJob, ClaimJob (oldest first, never the same job twice, also under
// concurrent claims), lease renewal carrying cancel requests, expiry, and
// the fence that keeps a replica whose lease expired from overwriting the
// replica that took the job over.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "proto/convert/content_id.h"
#include "server/jobs/job_store.h"
#include "server/jobs/pg_job_store.h"
#include "server/jobs/sqlite_job_store.h"
#include "tests/server/jobs/store_test_util.h"
#include "tests/support/pg_test_database.h"

#include <pqxx/pqxx>

namespace crirl::jobs {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using namespace store_test;  // NOLINT

enum class StoreKind { kSqlite, kPostgres };

class JobStoreContract : public ::testing::TestWithParam<StoreKind> {
 protected:
  void SetUp() override {
    const std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    if (GetParam() == StoreKind::kSqlite) {
      static int counter = 0;
      dir_ = std::filesystem::path(::testing::TempDir()) /
             absl::StrCat("crirl_contract_", getpid(), "_", counter++);
      std::filesystem::remove_all(dir_);
      std::filesystem::create_directories(dir_);
      auto store = SqliteJobStore::Open((dir_ / "store.db").string());
      ASSERT_TRUE(store.ok()) << store.status();
      store_ = *std::move(store);
      return;
    }
    const testutil::PgTestDatabase db = testutil::NewPgTestDatabase(name);
    if (!db.skip.empty()) GTEST_SKIP() << db.skip;
    dsn_ = db.dsn;
    PgJobStoreOptions options;
    options.dsn = db.dsn;
    auto store = PgJobStore::Open(options);
    ASSERT_TRUE(store.ok()) << store.status();
    store_ = *std::move(store);
  }
  void TearDown() override {
    store_.reset();
    if (!dir_.empty()) std::filesystem::remove_all(dir_);
  }
  JobStore* Store() { return store_.get(); }
  const std::string& dsn() const { return dsn_; }

 private:
  std::filesystem::path dir_;
  std::string dsn_;  // PostgreSQL only
  std::unique_ptr<JobStore> store_;
};

INSTANTIATE_TEST_SUITE_P(Stores, JobStoreContract,
                         ::testing::Values(StoreKind::kSqlite, StoreKind::kPostgres),
                         [](const ::testing::TestParamInfo<StoreKind>& info) {
                           return info.param == StoreKind::kSqlite ? "Sqlite" : "Postgres";
                         });

// A job as Submit creates it.
v1::Job Queued(const std::string& id, const std::string& request_id = "") {
  return MakeJob(id, "sha256:a", v1::JOB_STATE_QUEUED, request_id);
}

// Creates Queued("job-1") and claims it for `owner` under a lease of `ttl`.
void CreateAndClaim(JobStore* store, const std::string& owner, absl::Duration ttl,
                    Lease* lease) {
  ASSERT_TRUE(store->CreateJob(Queued("job-1"), "queued").ok());
  auto claimed = store->ClaimJob(owner, ttl, "started");
  ASSERT_TRUE(claimed.ok() && claimed->has_value());
  *lease = (*claimed)->lease;
}

// A JobUpdate that ends the job SUCCEEDED with `result`, fenced by `token`.
JobUpdate Succeed(int64_t token, const v1::store::StoredResult* result) {
  JobUpdate update;
  update.mutate = [](v1::Job* j, std::string*) {
    j->set_state(v1::JOB_STATE_SUCCEEDED);
    j->set_progress(1.0);
    return true;
  };
  update.message = "succeeded";
  update.result = result;
  update.fence = Fence::kLeaseHeld;
  update.lease_token = token;
  return update;
}

JobUpdate Requeue(const Lease& expired) {
  JobUpdate update;
  update.mutate = [](v1::Job* j, std::string*) {
    j->set_state(v1::JOB_STATE_QUEUED);
    return true;
  };
  update.message = "re-queued";
  update.fence = Fence::kLeaseExpired;
  update.lease_token = expired.token;
  return update;
}

// ------------------------------------------------------------ shared behaviour

// Tenancy (job_store.h): datasets keyed by (tenant, id), each tenant's copy
// its own row; request ids unique per tenant (PutJob and CreateJob); rows
// outside the scope NOT_FOUND; Scope::All() sees every tenant's.
TEST_P(JobStoreContract, TenantsHoldTheirOwnCopiesAndRequestIds) {
  JobStore* store = Store();
  const TaxiContent& taxi = Taxi();
  v1::DatasetInfo a = taxi.info, b = taxi.info;
  a.set_tenant("a");
  b.set_tenant("b");
  const std::string& id = taxi.info.dataset_id();
  ASSERT_TRUE(*store->PutDataset(a, taxi.content));
  ASSERT_TRUE(*store->PutDataset(b, taxi.content)) << "b's upload is b's own row";
  EXPECT_FALSE(*store->PutDataset(a, taxi.content)) << "a already holds it";
  EXPECT_EQ(store->GetDatasetInfo(Scope::Tenant("a"), id)->tenant(), "a");
  EXPECT_EQ(store->GetDatasetInfo(Scope::Tenant("b"), id)->tenant(), "b");
  EXPECT_EQ(store->GetDatasetInfo(Scope::Tenant("c"), id).status().code(),
            absl::StatusCode::kNotFound);
  EXPECT_EQ(store->GetDatasetInfo(Scope::All(), id)->tenant(), "a") << "first by tenant";
  EXPECT_EQ(store->ListDatasets(Scope::Tenant("b"), "", "", 0)->size(), 1u);
  EXPECT_EQ(store->ListDatasets(Scope::Tenant("c"), "", "", 0)->size(), 0u);
  EXPECT_EQ(store->ListDatasets(Scope::All(), "", "", 0)->size(), 2u);

  // Request ids: the same one in two tenants, refused twice in one.
  v1::Job ja = Queued("job-a1", "req"), jb = Queued("job-b1", "req");
  ja.mutable_spec()->set_dataset_id(id);
  jb.mutable_spec()->set_dataset_id(id);
  ja.set_tenant("a");
  jb.set_tenant("b");
  ASSERT_TRUE(store->CreateJob(ja, "queued").ok());
  ASSERT_TRUE(store->CreateJob(jb, "queued").ok()) << "the same request id in another tenant";
  v1::Job ja2 = Queued("job-a2", "req");
  ja2.set_tenant("a");
  EXPECT_EQ(store->CreateJob(ja2, "queued").code(), absl::StatusCode::kAlreadyExists);
  EXPECT_EQ(store->PutJob(ja2).code(), absl::StatusCode::kAlreadyExists);
  EXPECT_EQ((*store->FindJobByRequestId("a", "req"))->job_id(), "job-a1");
  EXPECT_EQ((*store->FindJobByRequestId("b", "req"))->job_id(), "job-b1");
  EXPECT_FALSE(store->FindJobByRequestId("", "req")->has_value());
  EXPECT_EQ(store->ListJobs(Scope::Tenant("a"), v1::JOB_STATE_UNSPECIFIED, "", "", 0)->size(), 1u);
  EXPECT_EQ(store->ListJobs(Scope::All(), v1::JOB_STATE_UNSPECIFIED, "", "", 0)->size(), 2u);
  EXPECT_EQ(store->GetJob("job-b1")->tenant(), "b");

  // Deleting: another tenant's copy is NOT_FOUND; a's queued job holds a's
  // copy; b's copy stays when a's goes.
  EXPECT_EQ(store->DeleteDataset(Scope::Tenant("c"), id).code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(store->DeleteDataset(Scope::Tenant("a"), id).code(),
            absl::StatusCode::kFailedPrecondition);
  JobUpdate cancel;
  cancel.mutate = [](v1::Job* j, std::string*) {
    j->set_state(v1::JOB_STATE_CANCELLED);
    return true;
  };
  cancel.message = "cancelled";
  ASSERT_TRUE(store->UpdateJob("job-a1", cancel).ok());
  ASSERT_TRUE(store->DeleteDataset(Scope::Tenant("a"), id).ok());
  EXPECT_EQ(store->GetDatasetInfo(Scope::Tenant("a"), id).status().code(),
            absl::StatusCode::kNotFound);
  EXPECT_TRUE(store->GetDatasetInfo(Scope::Tenant("b"), id).ok()) << "b's copy stays";
  auto content = store->GetDatasetContent(id);
  ASSERT_TRUE(content.ok()) << content.status();
  EXPECT_EQ(content->header().finite().num_states(), taxi.content.header().finite().num_states());
  EXPECT_EQ(store->DeleteDataset(Scope::Tenant("b"), id).code(),
            absl::StatusCode::kFailedPrecondition)
      << "b's queued job uses b's copy";
}


TEST_P(JobStoreContract, PutDatasetIsIdempotentByContentId) {
  JobStore* store = Store();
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

// The upload's path: the content as the builder's serialised bytes.
TEST_P(JobStoreContract, PutSerializedDatasetStoresTheSameBytes) {
  JobStore* store = Store();
  const TaxiContent& taxi = Taxi();
  const std::string bytes = Bytes(taxi.content);
  auto created = store->PutSerializedDataset(taxi.info, bytes);
  ASSERT_TRUE(created.ok()) << created.status();
  EXPECT_TRUE(*created);
  auto again = store->PutDataset(taxi.info, taxi.content);
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_FALSE(*again) << "the same id, whichever way it came";
  auto content = store->GetDatasetContent(taxi.info.dataset_id());
  ASSERT_TRUE(content.ok()) << content.status();
  EXPECT_EQ(Bytes(*content), bytes);
  auto info = store->GetDatasetInfo(Scope::All(), taxi.info.dataset_id());
  ASSERT_TRUE(info.ok()) << info.status();
  EXPECT_EQ(info->size_bytes(), taxi.info.size_bytes());
}

TEST_P(JobStoreContract, MissingDatasetIsNotFound) {
  JobStore* store = Store();
  EXPECT_EQ(store->GetDatasetInfo(Scope::All(), "sha256:00").status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(store->GetDatasetContent("sha256:00").status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(store->DeleteDataset(Scope::All(), "sha256:00").code(), absl::StatusCode::kNotFound);
}

TEST_P(JobStoreContract, EmptyIdsAreInvalid) {
  JobStore* store = Store();
  v1::store::DatasetContent content;
  EXPECT_EQ(store->PutDataset(v1::DatasetInfo(), content).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(store->PutJob(v1::Job()).code(), absl::StatusCode::kInvalidArgument);
}

TEST_P(JobStoreContract, ListDatasetsPagesInIdOrder) {
  JobStore* store = Store();
  for (const char* id : {"sha256:c", "sha256:a", "sha256:b", "sha256:d"}) {
    v1::store::DatasetContent content;
    ASSERT_TRUE(store->PutDataset(SmallDataset(id, &content), content).ok());
  }
  auto first = store->ListDatasets(Scope::All(), "", "", 3);
  ASSERT_TRUE(first.ok()) << first.status();
  ASSERT_EQ(first->size(), 3u);
  EXPECT_EQ((*first)[0].dataset_id(), "sha256:a");
  EXPECT_EQ((*first)[2].dataset_id(), "sha256:c");
  auto rest =
      store->ListDatasets(Scope::All(), (*first)[2].dataset_id(), (*first)[2].tenant(), 3);
  ASSERT_TRUE(rest.ok());
  ASSERT_EQ(rest->size(), 1u);
  EXPECT_EQ((*rest)[0].dataset_id(), "sha256:d");
  auto all = store->ListDatasets(Scope::All(), "", "", 0);
  ASSERT_TRUE(all.ok());
  EXPECT_EQ(all->size(), 4u);
}

// Two tenants holding the same content are two rows with one id: pages of
// one row must reach both (the cursor was the id alone, and the second
// tenant's copy was skipped).
TEST_P(JobStoreContract, ListDatasetsPagesOfOneReachEveryTenantsCopyOfOneId) {
  JobStore* store = Store();
  v1::store::DatasetContent content;
  for (const char* tenant : {"b", "a", "c"}) {
    v1::DatasetInfo info = SmallDataset("sha256:same", &content);
    info.set_tenant(tenant);
    ASSERT_TRUE(store->PutDataset(info, content).ok());
  }
  v1::DatasetInfo other = SmallDataset("sha256:zz", &content);
  other.set_tenant("a");
  ASSERT_TRUE(store->PutDataset(other, content).ok());
  std::vector<std::string> seen;
  std::string after_id, after_tenant;
  for (int page = 0; page < 10; ++page) {
    auto rows = store->ListDatasets(Scope::All(), after_id, after_tenant, 1);
    ASSERT_TRUE(rows.ok()) << rows.status();
    if (rows->empty()) break;
    ASSERT_EQ(rows->size(), 1u);
    after_id = rows->front().dataset_id();
    after_tenant = rows->front().tenant();
    seen.push_back(after_id + "/" + after_tenant);
  }
  EXPECT_THAT(seen, ElementsAre("sha256:same/a", "sha256:same/b", "sha256:same/c", "sha256:zz/a"));
}

TEST_P(JobStoreContract, DeleteDatasetRefusedWhileQueuedOrRunningJobsUseIt) {
  JobStore* store = Store();
  v1::store::DatasetContent content;
  const v1::DatasetInfo info = SmallDataset("sha256:d1", &content);
  ASSERT_TRUE(store->PutDataset(info, content).ok());
  ASSERT_TRUE(store->PutJob(MakeJob("job-1", "sha256:d1", v1::JOB_STATE_QUEUED)).ok());
  absl::Status st = store->DeleteDataset(Scope::All(), "sha256:d1");
  EXPECT_EQ(st.code(), absl::StatusCode::kFailedPrecondition) << st;
  EXPECT_THAT(std::string(st.message()), HasSubstr("job-1"));

  ASSERT_TRUE(store->PutJob(MakeJob("job-1", "sha256:d1", v1::JOB_STATE_RUNNING)).ok());
  EXPECT_EQ(store->DeleteDataset(Scope::All(), "sha256:d1").code(), absl::StatusCode::kFailedPrecondition);

  ASSERT_TRUE(store->PutJob(MakeJob("job-1", "sha256:d1", v1::JOB_STATE_SUCCEEDED)).ok());
  ASSERT_TRUE(store->PutJob(MakeJob("job-2", "sha256:d1", v1::JOB_STATE_CANCELLED)).ok());
  ASSERT_TRUE(store->DeleteDataset(Scope::All(), "sha256:d1").ok());
  EXPECT_EQ(store->GetDatasetInfo(Scope::All(), "sha256:d1").status().code(), absl::StatusCode::kNotFound);
}

TEST_P(JobStoreContract, PutJobInsertsAndReplaces) {
  JobStore* store = Store();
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
  EXPECT_EQ(store->GetJob("job-2").status().code(), absl::StatusCode::kNotFound);
}

TEST_P(JobStoreContract, RequestIdIsUniqueAcrossJobs) {
  JobStore* store = Store();
  ASSERT_TRUE(store->PutJob(MakeJob("job-1", "sha256:x", v1::JOB_STATE_QUEUED, "req")).ok());
  const absl::Status st = store->PutJob(MakeJob("job-2", "sha256:y", v1::JOB_STATE_QUEUED, "req"));
  EXPECT_EQ(st.code(), absl::StatusCode::kAlreadyExists) << st;
  // The holder is untouched and the other job was not written.
  auto holder = store->FindJobByRequestId("", "req");
  ASSERT_TRUE(holder.ok()) << holder.status();
  ASSERT_TRUE(holder->has_value());
  EXPECT_EQ((*holder)->job_id(), "job-1");
  EXPECT_EQ(store->GetJob("job-2").status().code(), absl::StatusCode::kNotFound);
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

TEST_P(JobStoreContract, ListJobsFiltersAndPages) {
  JobStore* store = Store();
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

TEST_P(JobStoreContract, DeleteJobRemovesEventsAndResult) {
  JobStore* store = Store();
  ASSERT_TRUE(store->PutJob(MakeJob("job-1", "sha256:a", v1::JOB_STATE_SUCCEEDED, "r")).ok());
  ASSERT_TRUE(store->AppendEvent(MakeEvent("job-1", 1, "bc")).ok());
  v1::store::StoredResult result;
  result.mutable_header()->set_job_id("job-1");
  ASSERT_TRUE(store->PutResult("job-1", result).ok());
  ASSERT_TRUE(store->DeleteJob("job-1").ok());
  EXPECT_EQ(store->GetJob("job-1").status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(store->GetResult("job-1").status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(store->ListEvents("job-1", 0).status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(store->DeleteJob("job-1").code(), absl::StatusCode::kNotFound);
  // The request_id is free again, and a new job of the same id starts a new log.
  ASSERT_TRUE(store->PutJob(MakeJob("job-1", "sha256:a", v1::JOB_STATE_QUEUED, "r")).ok());
  EXPECT_TRUE(store->AppendEvent(MakeEvent("job-1", 1, "")).ok());
}

TEST_P(JobStoreContract, EventsAreOrderedBySequence) {
  JobStore* store = Store();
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

TEST_P(JobStoreContract, EventSequenceErrors) {
  JobStore* store = Store();
  EXPECT_EQ(store->AppendEvent(MakeEvent("job-x", 1, "")).code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(store->ListEvents("job-x", 0).status().code(), absl::StatusCode::kNotFound);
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

TEST_P(JobStoreContract, ResultsRoundTripAndReplace) {
  JobStore* store = Store();
  v1::store::StoredResult result;
  result.mutable_header()->set_job_id("job-1");
  result.mutable_header()->set_num_states(501);
  for (int s = 0; s < 501; ++s) {
    v1::FeatureRow* row = result.add_table();
    for (int a = 0; a < 6; ++a) row->add_values(s * 0.5 - a);
  }
  EXPECT_EQ(store->PutResult("job-1", result).code(), absl::StatusCode::kNotFound);
  ASSERT_TRUE(store->PutJob(MakeJob("job-1", "sha256:a", v1::JOB_STATE_SUCCEEDED)).ok());
  EXPECT_EQ(store->GetResult("job-1").status().code(), absl::StatusCode::kNotFound);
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

TEST_P(JobStoreContract, ConcurrentWritersAndReaders) {
  JobStore* store = Store();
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

TEST_P(JobStoreContract, LargeDatasetRoundTripsAcrossChunks) {
  JobStore* store = Store();
  v1::store::DatasetContent content;
  v1::DatasetInfo info = SmallDataset("sha256:big", &content);
  content.clear_finite_steps();
  // About 3.5 MiB serialised: more than three 1 MiB chunks of the
  // PostgreSQL store, and a last partial one.
  for (int i = 0; i < 300000; ++i) {
    v1::FiniteStep* s = content.add_finite_steps();
    s->set_episode(i / 100);
    s->set_t(i % 100);
    s->set_state(i % 3);
    s->set_action(i % 2);
    s->set_reward(0.25 * (i % 7));
  }
  ASSERT_GT(content.ByteSizeLong(), 3u << 20);
  auto created = store->PutDataset(info, content);
  ASSERT_TRUE(created.ok()) << created.status();
  EXPECT_TRUE(*created);
  auto got = store->GetDatasetContent("sha256:big");
  ASSERT_TRUE(got.ok()) << got.status();
  EXPECT_EQ(got->finite_steps_size(), 300000);
  EXPECT_EQ(Bytes(*got), Bytes(content));
  ASSERT_TRUE(store->DeleteDataset(Scope::All(), "sha256:big").ok());
  EXPECT_EQ(store->GetDatasetContent("sha256:big").status().code(), absl::StatusCode::kNotFound);
}

// ------------------------------------------------------------ atomic updates

TEST_P(JobStoreContract, CreateJobStoresTheJobAndItsFirstEventOrNothing) {
  JobStore* store = Store();
  ASSERT_TRUE(store->CreateJob(Queued("job-1", "req"), "queued").ok());
  auto events = store->ListEvents("job-1", 0);
  ASSERT_TRUE(events.ok()) << events.status();
  ASSERT_EQ(events->size(), 1u);
  EXPECT_EQ((*events)[0].sequence(), 1);
  EXPECT_EQ((*events)[0].state(), v1::JOB_STATE_QUEUED);
  EXPECT_EQ((*events)[0].message(), "queued");
  EXPECT_EQ(store->CreateJob(Queued("job-1"), "queued").code(), absl::StatusCode::kAlreadyExists);
  EXPECT_EQ(store->CreateJob(Queued("job-2", "req"), "queued").code(),
            absl::StatusCode::kAlreadyExists);
  EXPECT_EQ(store->GetJob("job-2").status().code(), absl::StatusCode::kNotFound);
  events = store->ListEvents("job-1", 0);
  ASSERT_TRUE(events.ok());
  EXPECT_EQ(events->size(), 1u) << "a refused create appends nothing";
}

TEST_P(JobStoreContract, UpdateJobWritesTheRowAndOneEventOrNothing) {
  JobStore* store = Store();
  ASSERT_TRUE(store->CreateJob(Queued("job-1"), "queued").ok());
  JobUpdate noop;
  noop.mutate = [](v1::Job*, std::string*) { return false; };
  auto same = store->UpdateJob("job-1", noop);
  ASSERT_TRUE(same.ok()) << same.status();
  EXPECT_EQ(same->state(), v1::JOB_STATE_QUEUED);

  JobUpdate cancel;
  cancel.message = "default";
  cancel.mutate = [](v1::Job* j, std::string* message) {
    EXPECT_EQ(*message, "default");
    *message = "chosen on the row: " + v1::JobState_Name(j->state());
    j->set_state(v1::JOB_STATE_CANCELLED);
    return true;
  };
  auto cancelled = store->UpdateJob("job-1", cancel);
  ASSERT_TRUE(cancelled.ok()) << cancelled.status();
  EXPECT_EQ(cancelled->state(), v1::JOB_STATE_CANCELLED);
  EXPECT_EQ(store->GetJob("job-1")->state(), v1::JOB_STATE_CANCELLED);
  auto events = store->ListEvents("job-1", 0);
  ASSERT_TRUE(events.ok());
  ASSERT_EQ(events->size(), 2u);
  EXPECT_EQ((*events)[1].sequence(), 2);
  EXPECT_EQ((*events)[1].state(), v1::JOB_STATE_CANCELLED);
  EXPECT_EQ((*events)[1].message(), "chosen on the row: JOB_STATE_QUEUED");
  EXPECT_EQ(store->UpdateJob("job-x", cancel).status().code(), absl::StatusCode::kNotFound);
}

TEST_P(JobStoreContract, CountJobsCountsEachState) {
  JobStore* store = Store();
  ASSERT_TRUE(store->PutJob(MakeJob("job-1", "sha256:a", v1::JOB_STATE_QUEUED)).ok());
  ASSERT_TRUE(store->PutJob(MakeJob("job-2", "sha256:a", v1::JOB_STATE_QUEUED)).ok());
  ASSERT_TRUE(store->PutJob(MakeJob("job-3", "sha256:a", v1::JOB_STATE_SUCCEEDED)).ok());
  auto counts = store->CountJobs();
  ASSERT_TRUE(counts.ok()) << counts.status();
  EXPECT_EQ(counts->size(), 2u);
  EXPECT_EQ((*counts)[v1::JOB_STATE_QUEUED], 2);
  EXPECT_EQ((*counts)[v1::JOB_STATE_SUCCEEDED], 1);
}

// ------------------------------------------------------------ claims and leases

TEST_P(JobStoreContract, ClaimTakesTheOldestQueuedJobAndStartsIt) {
  JobStore* store = Store();
  for (const char* id : {"job-2", "job-1", "job-3"}) {
    ASSERT_TRUE(store->CreateJob(Queued(id), "queued").ok());
  }
  ASSERT_TRUE(store->PutJob(MakeJob("job-0", "sha256:a", v1::JOB_STATE_SUCCEEDED)).ok());
  std::vector<std::string> order;
  std::set<int64_t> tokens;
  for (int i = 0; i < 3; ++i) {
    auto claimed = store->ClaimJob("replica-a", absl::Seconds(30), "started");
    ASSERT_TRUE(claimed.ok()) << claimed.status();
    ASSERT_TRUE(claimed->has_value());
    const ClaimedJob& c = **claimed;
    EXPECT_EQ(c.lease.job_id, c.job.job_id());
    EXPECT_EQ(c.job.state(), v1::JOB_STATE_RUNNING);
    EXPECT_EQ(c.job.attempts(), 1);
    EXPECT_TRUE(c.job.has_start_time());
    order.push_back(c.job.job_id());
    tokens.insert(c.lease.token);
    auto stored = store->GetJob(c.job.job_id());
    ASSERT_TRUE(stored.ok());
    EXPECT_EQ(stored->state(), v1::JOB_STATE_RUNNING);
    auto events = store->ListEvents(c.job.job_id(), 0);
    ASSERT_TRUE(events.ok());
    ASSERT_EQ(events->size(), 2u);
    EXPECT_EQ((*events)[1].state(), v1::JOB_STATE_RUNNING);
    EXPECT_EQ((*events)[1].message(), "started");
  }
  EXPECT_THAT(order, ElementsAre("job-1", "job-2", "job-3"));
  EXPECT_EQ(tokens.size(), 3u) << "every claim has its own token";
  auto none = store->ClaimJob("replica-a", absl::Seconds(30), "started");
  ASSERT_TRUE(none.ok()) << none.status();
  EXPECT_FALSE(none->has_value());
}

TEST_P(JobStoreContract, ConcurrentClaimsNeverShareAJob) {
  JobStore* store = Store();
  constexpr int kJobs = 40;
  for (int i = 0; i < kJobs; ++i) {
    ASSERT_TRUE(store->CreateJob(Queued(absl::StrCat("job-", 100 + i)), "queued").ok());
  }
  absl::Mutex mu;
  std::vector<std::string> claimed_ids;
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      while (true) {
        auto claimed = store->ClaimJob(absl::StrCat("replica-", t), absl::Seconds(30), "started");
        ASSERT_TRUE(claimed.ok()) << claimed.status();
        if (!claimed->has_value()) return;
        absl::MutexLock lock(&mu);
        claimed_ids.push_back((*claimed)->job.job_id());
      }
    });
  }
  for (std::thread& t : threads) t.join();
  EXPECT_EQ(claimed_ids.size(), static_cast<size_t>(kJobs));
  EXPECT_EQ(std::set<std::string>(claimed_ids.begin(), claimed_ids.end()).size(),
            static_cast<size_t>(kJobs));
  auto counts = store->CountJobs();
  ASSERT_TRUE(counts.ok());
  EXPECT_EQ((*counts)[v1::JOB_STATE_RUNNING], kJobs);
}

TEST_P(JobStoreContract, RenewalCarriesCancelRequestsUntilTheLeaseIsLost) {
  JobStore* store = Store();
  Lease lease;
  ASSERT_NO_FATAL_FAILURE(CreateAndClaim(store, "replica-a", absl::Seconds(30), &lease));
  auto renewed = store->RenewLease(lease, absl::Seconds(30));
  ASSERT_TRUE(renewed.ok()) << renewed.status();
  EXPECT_FALSE(*renewed);
  JobUpdate cancel;
  cancel.mutate = [](v1::Job* j, std::string*) {
    j->set_cancel_requested(true);
    return true;
  };
  ASSERT_TRUE(store->UpdateJob("job-1", cancel).ok());
  renewed = store->RenewLease(lease, absl::Seconds(30));
  ASSERT_TRUE(renewed.ok()) << renewed.status();
  EXPECT_TRUE(*renewed) << "the cancel reaches the lease holder";
  EXPECT_EQ(store->RenewLease(Lease{"job-1", lease.token + 1000}, absl::Seconds(30)).status().code(),
            absl::StatusCode::kFailedPrecondition);

  // A lease left to expire cannot be renewed.
  ASSERT_TRUE(store->CreateJob(Queued("job-2"), "queued").ok());
  auto short_claim = store->ClaimJob("replica-a", absl::Milliseconds(50), "started");
  ASSERT_TRUE(short_claim.ok() && short_claim->has_value());
  absl::SleepFor(absl::Milliseconds(200));
  EXPECT_EQ(store->RenewLease((*short_claim)->lease, absl::Seconds(30)).status().code(),
            absl::StatusCode::kFailedPrecondition);
}

TEST_P(JobStoreContract, RunningJobsWithoutALiveLeaseAreListedAsExpired) {
  JobStore* store = Store();
  // What a crashed replica leaves: RUNNING with no lease this store knows.
  ASSERT_TRUE(store->PutJob(MakeJob("job-1", "sha256:a", v1::JOB_STATE_RUNNING)).ok());
  ASSERT_TRUE(store->CreateJob(Queued("job-2"), "queued").ok());
  ASSERT_TRUE(store->CreateJob(Queued("job-3"), "queued").ok());
  auto live = store->ClaimJob("replica-a", absl::Seconds(30), "started");
  ASSERT_TRUE(live.ok() && live->has_value());
  auto dying = store->ClaimJob("replica-b", absl::Milliseconds(50), "started");
  ASSERT_TRUE(dying.ok() && dying->has_value());
  absl::SleepFor(absl::Milliseconds(200));
  auto expired = store->ListExpiredLeases(10);
  ASSERT_TRUE(expired.ok()) << expired.status();
  ASSERT_EQ(expired->size(), 2u);
  EXPECT_EQ((*expired)[0].job_id, "job-1");
  EXPECT_EQ((*expired)[0].token, 0);
  EXPECT_EQ((*expired)[1].job_id, "job-3");
  EXPECT_EQ((*expired)[1].token, (*dying)->lease.token);
  // The expiry fence refuses a live lease.
  const absl::Status refused = store->UpdateJob("job-2", Requeue((*live)->lease)).status();
  EXPECT_EQ(refused.code(), absl::StatusCode::kFailedPrecondition) << refused;
  EXPECT_EQ(store->GetJob("job-2")->state(), v1::JOB_STATE_RUNNING);
  for (const Lease& lease : *expired) ASSERT_TRUE(store->UpdateJob(lease.job_id, Requeue(lease)).ok());
  auto none = store->ListExpiredLeases(10);
  ASSERT_TRUE(none.ok());
  EXPECT_TRUE(none->empty());
}

// A partition: replica A's lease expires while it still computes; B takes
// the job over and finishes it. A's late writes must all be refused.
TEST_P(JobStoreContract, AReplicaWhoseLeaseExpiredCannotOverwriteTheTakeover) {
  JobStore* store = Store();
  Lease lease_a;
  ASSERT_NO_FATAL_FAILURE(CreateAndClaim(store, "replica-a", absl::Milliseconds(50), &lease_a));
  absl::SleepFor(absl::Milliseconds(200));

  auto expired = store->ListExpiredLeases(10);
  ASSERT_TRUE(expired.ok());
  ASSERT_EQ(expired->size(), 1u);
  ASSERT_TRUE(store->UpdateJob("job-1", Requeue((*expired)[0])).ok());
  auto b = store->ClaimJob("replica-b", absl::Seconds(30), "started");
  ASSERT_TRUE(b.ok() && b->has_value());
  const Lease lease_b = (*b)->lease;
  EXPECT_NE(lease_b.token, lease_a.token);
  EXPECT_EQ((*b)->job.attempts(), 2);

  v1::store::StoredResult result_a, result_b;
  result_a.mutable_header()->set_job_id("written by a");
  result_b.mutable_header()->set_job_id("written by b");
  JobUpdate progress_a;
  progress_a.mutate = [](v1::Job* j, std::string*) {
    j->set_phase("eco_q");
    return true;
  };
  progress_a.fence = Fence::kLeaseHeld;
  progress_a.lease_token = lease_a.token;
  EXPECT_EQ(store->UpdateJob("job-1", progress_a).status().code(),
            absl::StatusCode::kFailedPrecondition);
  const absl::Status late = store->UpdateJob("job-1", Succeed(lease_a.token, &result_a)).status();
  EXPECT_EQ(late.code(), absl::StatusCode::kFailedPrecondition) << late;
  EXPECT_THAT(std::string(late.message()), HasSubstr("lost"));
  EXPECT_EQ(store->GetResult("job-1").status().code(), absl::StatusCode::kNotFound);

  ASSERT_TRUE(store->UpdateJob("job-1", Succeed(lease_b.token, &result_b)).ok());
  // After the takeover finished, A is still refused and changes nothing.
  EXPECT_EQ(store->UpdateJob("job-1", Succeed(lease_a.token, &result_a)).status().code(),
            absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(store->RenewLease(lease_b, absl::Seconds(30)).status().code(),
            absl::StatusCode::kFailedPrecondition)
      << "a finished job holds no lease";
  auto result = store->GetResult("job-1");
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->header().job_id(), "written by b");
  auto events = store->ListEvents("job-1", 0);
  ASSERT_TRUE(events.ok());
  int succeeded = 0;
  for (const v1::JobEvent& e : *events) succeeded += e.state() == v1::JOB_STATE_SUCCEEDED;
  EXPECT_EQ(succeeded, 1);
  EXPECT_EQ(store->GetJob("job-1")->state(), v1::JOB_STATE_SUCCEEDED);
}

// PostgreSQL only: a replica frozen inside a transaction (SIGSTOP, a
// partition) holds the job's row lock. Other replicas' writes give up after
// lock_timeout (UNAVAILABLE, retried) instead of hanging, and the server
// ends the frozen session after idle_in_transaction_timeout, so the job can
// be taken over.
TEST_P(JobStoreContract, AFrozenTransactionCannotHoldAJobForever) {
  if (GetParam() != StoreKind::kPostgres) GTEST_SKIP() << "row locks across processes: PostgreSQL";
  PgJobStoreOptions options;
  options.dsn = dsn();
  options.lock_timeout = absl::Milliseconds(200);
  options.idle_in_transaction_timeout = absl::Milliseconds(500);
  auto opened = PgJobStore::Open(options);
  ASSERT_TRUE(opened.ok()) << opened.status();
  PgJobStore* store = opened->get();
  ASSERT_TRUE(store->CreateJob(Queued("job-1"), "queued").ok());

  pqxx::connection frozen(dsn());
  {
    pqxx::nontransaction session(frozen);
    session.exec("SET idle_in_transaction_session_timeout = 500");
  }
  auto txn = std::make_unique<pqxx::work>(frozen);
  txn->exec("SELECT 1 FROM jobs WHERE id = 'job-1' FOR UPDATE");
  JobUpdate cancel;
  cancel.mutate = [](v1::Job* j, std::string*) {
    j->set_state(v1::JOB_STATE_CANCELLED);
    return true;
  };
  const absl::Status blocked = store->UpdateJob("job-1", cancel).status();
  EXPECT_EQ(blocked.code(), absl::StatusCode::kUnavailable) << blocked;
  absl::SleepFor(absl::Milliseconds(1500));  // past the frozen session's idle timeout
  const absl::Status after = store->UpdateJob("job-1", cancel).status();
  EXPECT_TRUE(after.ok()) << after;
  EXPECT_EQ(store->GetJob("job-1")->state(), v1::JOB_STATE_CANCELLED);
  EXPECT_ANY_THROW(txn->commit()) << "the server ended the frozen session";
}

// A PostgreSQL database written by a server of schema version 1 (before
// tenants), as that release created it, is migrated in place on Open: its
// dataset (with its chunk) and its job belong to tenant "", the request id
// is found there, and a second tenant may reuse both the content and the
// request id.
TEST(PgJobStoreMigration, VersionOneDatabaseIsMigratedToTenants) {
  const testutil::PgTestDatabase db = testutil::NewPgTestDatabase("migrate_v1");
  if (!db.skip.empty()) GTEST_SKIP() << db.skip;
  const TaxiContent& taxi = Taxi();
  const std::string& id = taxi.info.dataset_id();
  {
    pqxx::connection c(db.dsn);
    pqxx::work txn(c);
    txn.exec0("SET LOCAL client_min_messages = warning");
    // Migration 1 exactly as released (server/jobs/pg_job_store.cc).
    txn.exec0(R"sql(
      CREATE TABLE schema_migrations (version INTEGER PRIMARY KEY,
                                      applied TIMESTAMPTZ NOT NULL DEFAULT now());
      CREATE TABLE datasets (id TEXT PRIMARY KEY, tenant TEXT NOT NULL DEFAULT '',
        info BYTEA NOT NULL, size_bytes BIGINT NOT NULL, num_chunks INTEGER NOT NULL,
        created TIMESTAMPTZ NOT NULL DEFAULT now());
      CREATE TABLE dataset_chunks (
        dataset_id TEXT NOT NULL REFERENCES datasets (id) ON DELETE CASCADE,
        idx INTEGER NOT NULL, data BYTEA NOT NULL, PRIMARY KEY (dataset_id, idx));
      CREATE TABLE jobs (id TEXT PRIMARY KEY, tenant TEXT NOT NULL DEFAULT '',
        request_id TEXT UNIQUE, dataset_id TEXT NOT NULL, state INTEGER NOT NULL,
        attempts INTEGER NOT NULL DEFAULT 0, info BYTEA NOT NULL, lease_owner TEXT,
        lease_token BIGINT, lease_expires TIMESTAMPTZ);
      CREATE INDEX jobs_by_state ON jobs (state, id);
      CREATE INDEX jobs_by_dataset ON jobs (dataset_id, state);
      CREATE TABLE events (job_id TEXT NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
        seq BIGINT NOT NULL, event BYTEA NOT NULL, PRIMARY KEY (job_id, seq));
      CREATE TABLE results (job_id TEXT PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
        result BYTEA NOT NULL);
      CREATE SEQUENCE lease_tokens;
      INSERT INTO schema_migrations (version) VALUES (1);
    )sql");
    const std::string content = convert::SerializeDeterministic(taxi.content);
    ASSERT_LT(static_cast<int64_t>(content.size()), PgJobStore::kChunkBytes);
    txn.exec_params0("INSERT INTO datasets (id, info, size_bytes, num_chunks) VALUES ($1, $2, $3, 1)",
                     id, pqxx::binarystring(convert::SerializeDeterministic(taxi.info)),
                     static_cast<int64_t>(content.size()));
    txn.exec_params0("INSERT INTO dataset_chunks (dataset_id, idx, data) VALUES ($1, 0, $2)", id,
                     pqxx::binarystring(content));
    v1::Job job = Queued("job-old", "req-old");
    job.mutable_spec()->set_dataset_id(id);
    txn.exec_params0(
        "INSERT INTO jobs (id, request_id, dataset_id, state, info) VALUES ($1, $2, $3, $4, $5)",
        job.job_id(), job.request_id(), id, int64_t{job.state()},
        pqxx::binarystring(convert::SerializeDeterministic(job)));
    txn.commit();
  }
  PgJobStoreOptions options;
  options.dsn = db.dsn;
  auto opened = PgJobStore::Open(options);
  ASSERT_TRUE(opened.ok()) << opened.status();
  PgJobStore* store = opened->get();
  {
    pqxx::connection c(db.dsn);
    pqxx::work txn(c);
    EXPECT_EQ(txn.exec1("SELECT MAX(version) FROM schema_migrations")[0].as<int>(),
              PgJobStore::kSchemaVersion);
  }
  EXPECT_EQ(store->GetDatasetInfo(Scope::Tenant(""), id)->dataset_id(), id);
  EXPECT_EQ(store->GetDatasetInfo(Scope::Tenant("a"), id).status().code(),
            absl::StatusCode::kNotFound);
  auto content = store->GetDatasetContent(id);
  ASSERT_TRUE(content.ok()) << content.status();
  EXPECT_EQ(convert::SerializeDeterministic(*content),
            convert::SerializeDeterministic(taxi.content));
  auto found = store->FindJobByRequestId("", "req-old");
  ASSERT_TRUE(found.ok() && found->has_value()) << found.status();
  EXPECT_EQ((*found)->job_id(), "job-old");
  // Tenant "a" uploads the same content and reuses the request id.
  v1::DatasetInfo a = taxi.info;
  a.set_tenant("a");
  EXPECT_TRUE(*store->PutDataset(a, taxi.content));
  v1::Job ja = Queued("job-a", "req-old");
  ja.set_tenant("a");
  EXPECT_TRUE(store->CreateJob(ja, "queued").ok());
  EXPECT_EQ(store->ListDatasets(Scope::All(), "", "", 0)->size(), 2u);
  // Opening again applies nothing more.
  EXPECT_TRUE(PgJobStore::Open(options).ok());
}

}  // namespace
}  // namespace crirl::jobs
