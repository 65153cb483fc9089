// JobManager on real Taxi data (thesis 5.2): jobs run to SUCCEEDED with a
// stored 501-row reward table, events arrive in phase order, validation and
// idempotency, the queue limit, cancellation of queued and running jobs,
// failures with their status code, shutdown back to QUEUED and recovery on
// restart from a database file.
//
// Timing-free: a gate in front of the store's GetDatasetContent (which a
// worker calls after marking a job RUNNING and before the core starts) holds
// a job in RUNNING for as long as a test needs. Waits have a generous
// timeout only so that a bug fails the test instead of hanging it.
#include "server/jobs/job_manager.h"

#include <unistd.h>

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "core/envs/taxi.h"
#include "core/envs/taxi_expert.h"
#include "core/finite/finite_mdp.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "proto/convert/content_id.h"
#include "proto/convert/dataset_builder.h"
#include "server/jobs/pg_job_store.h"
#include "server/jobs/sqlite_job_store.h"
#include "tests/support/captured_log.h"
#include "tests/support/dataset_headers.h"
#include "tests/support/failing_writes_job_store.h"
#include "tests/support/gated_job_store.h"
#include "tests/support/pg_test_database.h"
#include "tests/support/status_matchers.h"
#include "tests/support/taxi_fixture.h"
#include "tests/support/temp_dir.h"

namespace crirl::jobs {
namespace {

using ::crirl::testutil::StatusIs;

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::MatchesRegex;

// Only guards against hangs; no test asserts how fast anything is.
constexpr absl::Duration kHangGuard = absl::Seconds(300);

// ------------------------------------------------------------ fixtures

using testutil::CapturedLog;
using testutil::GatedJobStore;
using testutil::TempDir;

struct TaxiContent {
  v1::DatasetInfo info;
  v1::store::DatasetContent content;
};

// 30 expert episodes with the thesis's policy features in the header.
const TaxiContent& Taxi() {
  static const TaxiContent* taxi = [] {
    testutil::BuiltDataset built = testutil::BuildContent(
        testutil::TaxiHeader(),
        testutil::ToChunks(testutil::SampleTaxi(30, 4242), /*rewards=*/false,
                           testutil::Chunking::kOnePerEpisode));
    return new TaxiContent{std::move(built.info), std::move(built.content)};
  }();
  return *taxi;
}

// Builds the content of `chunks` under `header` and stores it; its info.
v1::DatasetInfo PutDataset(JobStore* store, const v1::DatasetHeader& header,
                           const std::vector<v1::StepChunk>& chunks) {
  testutil::BuiltDataset built = testutil::BuildContent(header, chunks);
  const absl::StatusOr<bool> put = store->PutDataset(built.info, built.content);
  EXPECT_TRUE(put.ok()) << put.status();
  return built.info;
}

v1::JobSpec TaxiSpec() {
  v1::JobSpec spec;
  spec.set_dataset_id(Taxi().info.dataset_id());
  spec.mutable_boltzmann()->set_eps(0.0);
  return spec;
}

std::unique_ptr<SqliteJobStore> OpenStore(const std::string& path) {
  auto store = SqliteJobStore::Open(path);
  EXPECT_TRUE(store.ok()) << store.status();
  if (!store.ok()) return nullptr;
  auto put = (*store)->PutDataset(Taxi().info, Taxi().content);
  EXPECT_TRUE(put.ok()) << put.status();
  return *std::move(store);
}

std::unique_ptr<JobManager> StartOrDie(JobStore* store, int32_t workers = 2,
                                       int32_t max_queued = 100) {
  JobManagerOptions options;
  options.workers = workers;
  options.max_queued_jobs = max_queued;
  auto manager = JobManager::Start(store, options);
  EXPECT_TRUE(manager.ok()) << manager.status();
  return manager.ok() ? *std::move(manager) : nullptr;
}

// A manager of `workers` on OpenStore(path) behind a closed gate: a job a
// worker starts stays RUNNING (before its dataset loads) until store.Open().
// Members are destroyed in reverse: the manager before the stores.
struct GatedManager {
  explicit GatedManager(const std::string& path = ":memory:", int32_t workers = 1,
                        int32_t max_queued = 100)
      : sqlite(OpenStore(path)), store(sqlite.get()) {
    store.Close();
    manager = StartOrDie(&store, workers, max_queued);
  }
  // Submits a Taxi job and waits (at most kHangGuard) until a worker holds
  // it at the gate (one held job at a time).
  absl::StatusOr<v1::Job> SubmitHeld(const std::string& request_id = "") {
    auto job = manager->Submit(Scope::All(), TaxiSpec(), request_id);
    if (job.ok() && !store.AwaitBlocked(1, kHangGuard)) {
      return absl::DeadlineExceededError("no worker reached the gate");
    }
    return job;
  }

  std::unique_ptr<SqliteJobStore> sqlite;
  GatedJobStore store;
  std::unique_ptr<JobManager> manager;
};

// A test with a GatedManager() whose first job, `held`, a worker holds
// RUNNING at the gate.
class JobManagerHeldJob : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_TRUE(held.ok()) << held.status(); }

  GatedManager gated;
  GatedJobStore& store = gated.store;
  std::unique_ptr<JobManager>& manager = gated.manager;
  absl::StatusOr<v1::Job> held = gated.SubmitHeld();
};

struct Watched {
  absl::Status status;
  std::vector<v1::JobEvent> events;
};

// Watches until the job is finished (or the hang guard fires).
Watched WatchToEnd(JobManager* manager, const std::string& job_id, int64_t after = 0) {
  Watched w;
  const absl::Time deadline = absl::Now() + kHangGuard;
  w.status = manager->Watch(Scope::All(), 
      job_id, after,
      [&](const v1::JobEvent& e) {
        w.events.push_back(e);
        return true;
      },
      [&] { return absl::Now() > deadline; });
  return w;
}

v1::Job GetOrDie(JobManager* manager, const std::string& job_id) {
  auto job = manager->Get(Scope::All(), job_id);
  EXPECT_TRUE(job.ok()) << job.status();
  return job.ok() ? *job : v1::Job();
}

std::vector<std::string> Phases(const std::vector<v1::JobEvent>& events) {
  std::vector<std::string> phases;
  for (const v1::JobEvent& e : events) {
    if (e.state() == v1::JOB_STATE_RUNNING && !e.phase().empty() &&
        (phases.empty() || phases.back() != e.phase())) {
      phases.push_back(e.phase());
    }
  }
  return phases;
}

void ExpectContiguous(const std::vector<v1::JobEvent>& events, int64_t first) {
  for (size_t i = 0; i < events.size(); ++i) {
    EXPECT_EQ(events[i].sequence(), first + static_cast<int64_t>(i)) << "event " << i;
  }
}

// ------------------------------------------------------------ options

TEST(JobManager, OptionsAreValidated) {
  auto store = OpenStore(":memory:");
  JobManagerOptions options;
  options.workers = 0;
  EXPECT_THAT(options.Validate(), StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_EQ(JobManager::Start(store.get(), options).status().code(),
            absl::StatusCode::kInvalidArgument);
  options.workers = 1;
  options.max_queued_jobs = 0;
  EXPECT_THAT(std::string(options.Validate().message()), HasSubstr("max_queued_jobs"));
  EXPECT_EQ(JobManager::Start(nullptr, JobManagerOptions()).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(JobManagerOptions().Validate().ok());
}

// ------------------------------------------------------------ success

TEST(JobManager, TaxiJobRunsToSucceededWithStoredResult) {
  auto store = OpenStore(":memory:");
  auto manager = StartOrDie(store.get());
  auto job = manager->Submit(Scope::All(), TaxiSpec(), "");
  ASSERT_TRUE(job.ok()) << job.status();
  EXPECT_EQ(job->state(), v1::JOB_STATE_QUEUED);
  EXPECT_THAT(job->job_id(), MatchesRegex("job-[0-9a-f]{16}"));
  EXPECT_TRUE(job->has_create_time());

  const Watched w = WatchToEnd(manager.get(), job->job_id());
  ASSERT_TRUE(w.status.ok()) << w.status;
  ASSERT_GE(w.events.size(), 3u);
  ExpectContiguous(w.events, 1);
  EXPECT_EQ(w.events.front().state(), v1::JOB_STATE_QUEUED);
  EXPECT_EQ(w.events[1].state(), v1::JOB_STATE_RUNNING);
  EXPECT_EQ(w.events.back().state(), v1::JOB_STATE_SUCCEEDED);
  EXPECT_THAT(Phases(w.events), ElementsAre("bc", "occupancy", "eco_q", "eco_r", "hessian",
                                            "select", "diagnostics", "done"));
  double progress = 0.0;
  for (const v1::JobEvent& e : w.events) {
    EXPECT_EQ(e.job_id(), job->job_id());
    EXPECT_GE(e.progress(), progress) << "progress never goes back";
    progress = e.progress();
  }
  const nlohmann::json summary = nlohmann::json::parse(w.events.back().summary_json());
  EXPECT_EQ(summary["data"]["num_states"], taxi::kNumStates);

  const v1::Job done = GetOrDie(manager.get(), job->job_id());
  EXPECT_EQ(done.state(), v1::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(done.phase(), "done");
  EXPECT_EQ(done.progress(), 1.0);
  EXPECT_EQ(done.attempts(), 1);
  EXPECT_TRUE(done.has_start_time());
  EXPECT_TRUE(done.has_end_time());
  EXPECT_EQ(done.error().code(), 0);

  auto result = store->GetResult(job->job_id());
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->table_size(), 501);
  EXPECT_EQ(result->header().num_states(), 501);
  EXPECT_EQ(result->header().num_actions(), 6);
  EXPECT_EQ(result->header().theta_size(), taxi::kNumActions * taxi::kNumFeatures);
  EXPECT_GT(result->header().visited_rewards_size(), 0);
  EXPECT_EQ(result->header().diagnostics().summary_json(), w.events.back().summary_json());
}

TEST(JobManager, WatchReplaysStoredEventsAfterASequence) {
  auto store = OpenStore(":memory:");
  auto manager = StartOrDie(store.get());
  auto job = manager->Submit(Scope::All(), TaxiSpec(), "");
  ASSERT_TRUE(job.ok()) << job.status();
  const Watched all = WatchToEnd(manager.get(), job->job_id());
  ASSERT_TRUE(all.status.ok()) << all.status;

  const Watched tail = WatchToEnd(manager.get(), job->job_id(), 3);
  ASSERT_TRUE(tail.status.ok()) << tail.status;
  ASSERT_EQ(tail.events.size(), all.events.size() - 3);
  ExpectContiguous(tail.events, 4);
  const Watched none = WatchToEnd(manager.get(), job->job_id(), all.events.back().sequence());
  EXPECT_TRUE(none.status.ok()) << none.status;
  EXPECT_TRUE(none.events.empty());

  int seen = 0;
  const absl::Status stopped = manager->Watch(Scope::All(), 
      job->job_id(), 0, [&](const v1::JobEvent&) { return ++seen < 2; }, nullptr);
  EXPECT_TRUE(stopped.ok()) << stopped;
  EXPECT_EQ(seen, 2);
}

TEST(JobManager, SeveralJobsOnTwoWorkersAllSucceedAndIdsFollowCreationOrder) {
  auto store = OpenStore(":memory:");
  auto manager = StartOrDie(store.get(), /*workers=*/2);
  std::vector<std::string> ids;
  for (int i = 0; i < 4; ++i) {
    v1::JobSpec spec = TaxiSpec();
    if (i % 2 == 1) spec.set_eco_r_mode(v1::ECO_R_MODE_MODEL_BASED);
    (*spec.mutable_labels())["i"] = absl::StrCat(i);
    auto job = manager->Submit(Scope::All(), spec, "");
    ASSERT_TRUE(job.ok()) << job.status();
    if (!ids.empty()) {
      EXPECT_LT(ids.back(), job->job_id());
    }
    ids.push_back(job->job_id());
  }
  for (const std::string& id : ids) {
    ASSERT_TRUE(WatchToEnd(manager.get(), id).status.ok());
    EXPECT_EQ(GetOrDie(manager.get(), id).state(), v1::JOB_STATE_SUCCEEDED);
  }
  auto listed = store->ListJobs(Scope::All(), v1::JOB_STATE_UNSPECIFIED, "", "", 0);
  ASSERT_TRUE(listed.ok());
  std::vector<std::string> listed_ids;
  for (const v1::Job& j : *listed) listed_ids.push_back(j.job_id());
  EXPECT_EQ(listed_ids, ids);
}

// ------------------------------------------------------------ validation

TEST(JobManager, SubmitValidatesTheSpecAgainstTheDataset) {
  auto store = OpenStore(":memory:");
  auto manager = StartOrDie(store.get());

  v1::JobSpec unknown = TaxiSpec();
  unknown.set_dataset_id("sha256:0000");
  absl::Status st = manager->Submit(Scope::All(), unknown, "").status();
  EXPECT_THAT(st, StatusIs(absl::StatusCode::kNotFound)) << st;
  EXPECT_THAT(std::string(st.message()), HasSubstr("spec.dataset_id"));

  st = manager->Submit(Scope::All(), v1::JobSpec(), "").status();
  EXPECT_THAT(st, StatusIs(absl::StatusCode::kInvalidArgument)) << st;
  EXPECT_THAT(std::string(st.message()), HasSubstr("spec.dataset_id"));

  v1::JobSpec bad_eps = TaxiSpec();
  bad_eps.mutable_boltzmann()->set_eps(2.0);
  st = manager->Submit(Scope::All(), bad_eps, "").status();
  EXPECT_THAT(st, StatusIs(absl::StatusCode::kInvalidArgument)) << st;
  EXPECT_THAT(std::string(st.message()), HasSubstr("spec.boltzmann.eps"));

  v1::JobSpec gaussian = TaxiSpec();
  gaussian.mutable_gaussian_linear()->add_sigma(1.0);
  st = manager->Submit(Scope::All(), gaussian, "").status();
  EXPECT_THAT(st, StatusIs(absl::StatusCode::kInvalidArgument)) << st;
  EXPECT_THAT(std::string(st.message()), HasSubstr("spec.policy"));

  st = manager->Submit(Scope::All(), TaxiSpec(), std::string(129, 'r')).status();
  EXPECT_THAT(st, StatusIs(absl::StatusCode::kInvalidArgument)) << st;
  EXPECT_THAT(std::string(st.message()), HasSubstr("request_id"));

  auto listed = store->ListJobs(Scope::All(), v1::JOB_STATE_UNSPECIFIED, "", "", 0);
  ASSERT_TRUE(listed.ok());
  EXPECT_TRUE(listed->empty()) << "rejected submissions store nothing";
}

// A continuous dataset takes continuous policy options only; a finite-domain
// policy is refused at submit time naming the field.
TEST(JobManager, ContinuousDatasetsRejectFinitePolicyOptions) {
  auto store = OpenStore(":memory:");
  const v1::DatasetHeader header = testutil::ContinuousHeader(1, 1);
  v1::StepChunk chunk;
  v1::ContinuousStep* s = chunk.add_continuous_steps();
  s->add_state(0.5);
  s->add_action(-0.5);
  const v1::DatasetInfo info = PutDataset(store.get(), header, {chunk});
  auto manager = StartOrDie(store.get());
  v1::JobSpec spec;
  spec.set_dataset_id(info.dataset_id());
  spec.mutable_boltzmann()->set_eps(0.1);
  absl::Status st = manager->Submit(Scope::All(), spec, "").status();
  EXPECT_THAT(st, StatusIs(absl::StatusCode::kInvalidArgument)) << st;
  EXPECT_THAT(std::string(st.message()), HasSubstr("spec.policy"));
  v1::JobSpec sigma = spec;
  sigma.mutable_gaussian_linear()->add_sigma(-1.0);
  st = manager->Submit(Scope::All(), sigma, "").status();
  EXPECT_THAT(st, StatusIs(absl::StatusCode::kInvalidArgument)) << st;
  EXPECT_THAT(std::string(st.message()), HasSubstr("spec.gaussian_linear.sigma[0]"));
}

TEST(JobManager, UnknownJobsAreNotFound) {
  auto store = OpenStore(":memory:");
  auto manager = StartOrDie(store.get());
  EXPECT_THAT(manager->Get(Scope::All(), "job-nope").status(), StatusIs(absl::StatusCode::kNotFound));
  EXPECT_THAT(manager->Cancel(Scope::All(), "job-nope").status(), StatusIs(absl::StatusCode::kNotFound));
  EXPECT_THAT(manager->Delete(Scope::All(), "job-nope"), StatusIs(absl::StatusCode::kNotFound));
  EXPECT_EQ(manager->Watch(Scope::All(), "job-nope", 0, [](const v1::JobEvent&) { return true; }, nullptr)
                .code(),
            absl::StatusCode::kNotFound);
}

// ------------------------------------------------------------ idempotency

TEST(JobManager, SameRequestIdAndSpecReturnsTheExistingJob) {
  auto store = OpenStore(":memory:");
  auto manager = StartOrDie(store.get());
  v1::JobSpec a = TaxiSpec();
  (*a.mutable_labels())["team"] = "irl";
  (*a.mutable_labels())["run"] = "1";
  v1::JobSpec b = TaxiSpec();  // the same labels, inserted in the other order
  (*b.mutable_labels())["run"] = "1";
  (*b.mutable_labels())["team"] = "irl";
  auto first = manager->Submit(Scope::All(), a, "req-42");
  ASSERT_TRUE(first.ok()) << first.status();
  auto second = manager->Submit(Scope::All(), b, "req-42");
  ASSERT_TRUE(second.ok()) << second.status();
  EXPECT_EQ(second->job_id(), first->job_id());
  EXPECT_EQ(second->request_id(), "req-42");

  ASSERT_TRUE(WatchToEnd(manager.get(), first->job_id()).status.ok());
  auto after = manager->Submit(Scope::All(), a, "req-42");  // also once the job has finished
  ASSERT_TRUE(after.ok()) << after.status();
  EXPECT_EQ(after->job_id(), first->job_id());
  EXPECT_EQ(after->state(), v1::JOB_STATE_SUCCEEDED);
  auto listed = store->ListJobs(Scope::All(), v1::JOB_STATE_UNSPECIFIED, "", "", 0);
  ASSERT_TRUE(listed.ok());
  EXPECT_EQ(listed->size(), 1u);
}

TEST(JobManager, SameRequestIdWithAnotherSpecIsAlreadyExists) {
  auto store = OpenStore(":memory:");
  auto manager = StartOrDie(store.get());
  auto first = manager->Submit(Scope::All(), TaxiSpec(), "req-7");
  ASSERT_TRUE(first.ok()) << first.status();
  v1::JobSpec other = TaxiSpec();
  other.set_criterion(v1::CRITERION_TR_HEU);
  const absl::Status st = manager->Submit(Scope::All(), other, "req-7").status();
  EXPECT_THAT(st, StatusIs(absl::StatusCode::kAlreadyExists)) << st;
  EXPECT_THAT(std::string(st.message()), HasSubstr(first->job_id()));
  // Without a request_id the same spec makes a new job.
  auto fresh = manager->Submit(Scope::All(), other, "");
  ASSERT_TRUE(fresh.ok()) << fresh.status();
  EXPECT_NE(fresh->job_id(), first->job_id());
}

// ------------------------------------------------------------ queue limit

TEST(JobManager, FullQueueIsResourceExhausted) {
  GatedManager gated(":memory:", /*workers=*/1, /*max_queued=*/2);
  GatedJobStore& store = gated.store;
  auto& manager = gated.manager;
  auto running = gated.SubmitHeld();  // the worker holds it: the queue is empty again
  ASSERT_TRUE(running.ok()) << running.status();
  std::vector<std::string> queued;
  for (int i = 0; i < 2; ++i) {
    auto job = manager->Submit(Scope::All(), TaxiSpec(), "");
    ASSERT_TRUE(job.ok()) << job.status();
    queued.push_back(job->job_id());
  }
  const absl::Status st = manager->Submit(Scope::All(), TaxiSpec(), "").status();
  EXPECT_THAT(st, StatusIs(absl::StatusCode::kResourceExhausted)) << st;
  EXPECT_EQ(st.message(), "queue is full (2 queued jobs, limit 2)");

  store.Open();
  ASSERT_TRUE(WatchToEnd(manager.get(), running->job_id()).status.ok());
  for (const std::string& id : queued) {
    ASSERT_TRUE(WatchToEnd(manager.get(), id).status.ok());
    EXPECT_EQ(GetOrDie(manager.get(), id).state(), v1::JOB_STATE_SUCCEEDED);
  }
  EXPECT_TRUE(manager->Submit(Scope::All(), TaxiSpec(), "").ok()) << "room again once the queue drained";
}

// ------------------------------------------------------------ cancellation

TEST_F(JobManagerHeldJob, CancelQueuedJobEndsCancelledAtOnce) {
  auto queued = manager->Submit(Scope::All(), TaxiSpec(), "");
  ASSERT_TRUE(queued.ok());
  EXPECT_EQ(GetOrDie(manager.get(), queued->job_id()).state(), v1::JOB_STATE_QUEUED);

  auto cancelled = manager->Cancel(Scope::All(), queued->job_id());
  ASSERT_TRUE(cancelled.ok()) << cancelled.status();
  EXPECT_EQ(cancelled->state(), v1::JOB_STATE_CANCELLED);
  EXPECT_TRUE(cancelled->cancel_requested());
  EXPECT_EQ(cancelled->error().code(), static_cast<int32_t>(absl::StatusCode::kCancelled));
  EXPECT_TRUE(cancelled->has_end_time());
  // A queued or running job cannot be deleted; a cancelled one can.
  EXPECT_THAT(manager->Delete(Scope::All(), held->job_id()), StatusIs(absl::StatusCode::kFailedPrecondition));

  store.Open();
  ASSERT_TRUE(WatchToEnd(manager.get(), held->job_id()).status.ok());
  EXPECT_EQ(GetOrDie(manager.get(), held->job_id()).state(), v1::JOB_STATE_SUCCEEDED);
  const Watched w = WatchToEnd(manager.get(), queued->job_id());
  ASSERT_TRUE(w.status.ok()) << w.status;
  ASSERT_EQ(w.events.size(), 2u);
  EXPECT_EQ(w.events[0].state(), v1::JOB_STATE_QUEUED);
  EXPECT_EQ(w.events[1].state(), v1::JOB_STATE_CANCELLED);
  EXPECT_EQ(GetOrDie(manager.get(), queued->job_id()).attempts(), 0) << "it never ran";
  EXPECT_EQ(store.loads(), 1) << "only the first job loaded its dataset";

  EXPECT_TRUE(manager->Delete(Scope::All(), queued->job_id()).ok());
  EXPECT_THAT(manager->Get(Scope::All(), queued->job_id()).status(), StatusIs(absl::StatusCode::kNotFound));
}

TEST_F(JobManagerHeldJob, CancelRunningJobStopsAtTheNextProgressReport) {
  EXPECT_EQ(GetOrDie(manager.get(), held->job_id()).state(), v1::JOB_STATE_RUNNING);

  auto requested = manager->Cancel(Scope::All(), held->job_id());
  ASSERT_TRUE(requested.ok()) << requested.status();
  EXPECT_EQ(requested->state(), v1::JOB_STATE_RUNNING) << "cooperative: not stopped yet";
  EXPECT_TRUE(requested->cancel_requested());
  auto again = manager->Cancel(Scope::All(), held->job_id());
  ASSERT_TRUE(again.ok());
  EXPECT_TRUE(again->cancel_requested());

  store.Open();
  const Watched w = WatchToEnd(manager.get(), held->job_id());
  ASSERT_TRUE(w.status.ok()) << w.status;
  const v1::Job done = GetOrDie(manager.get(), held->job_id());
  EXPECT_EQ(done.state(), v1::JOB_STATE_CANCELLED);
  EXPECT_EQ(done.error().code(), static_cast<int32_t>(absl::StatusCode::kCancelled));
  EXPECT_THAT(done.error().message(), HasSubstr("cancelled by request"));
  EXPECT_EQ(w.events.back().state(), v1::JOB_STATE_CANCELLED);
  ExpectContiguous(w.events, 1);
  bool saw_request = false;
  for (const v1::JobEvent& e : w.events) saw_request |= e.message() == "cancel requested";
  EXPECT_TRUE(saw_request);
  EXPECT_THAT(store.GetResult(held->job_id()).status(), StatusIs(absl::StatusCode::kNotFound));
}

TEST(JobManager, CancelRunningTraceHeuristicJobMidSolve) {
  // A slower job (tr-heu on every ECO-R feature); cancelled once the core
  // has reported its first phase. Whether the cancel lands in bc or later,
  // the job ends CANCELLED: the core polls the callback between phases and
  // inside the Hessian and selection loops, and "done" comes after them.
  auto store = OpenStore(":memory:");
  auto manager = StartOrDie(store.get(), /*workers=*/1);
  v1::JobSpec spec = TaxiSpec();
  spec.set_criterion(v1::CRITERION_TR_HEU);
  auto job = manager->Submit(Scope::All(), spec, "");
  ASSERT_TRUE(job.ok());
  std::atomic<bool> cancel_sent{false};
  absl::Status cancel_status;
  const absl::Time deadline = absl::Now() + kHangGuard;
  const absl::Status st = manager->Watch(Scope::All(), 
      job->job_id(), 0,
      [&](const v1::JobEvent& e) {
        if (e.phase() == "bc" && !cancel_sent.exchange(true)) {
          cancel_status = manager->Cancel(Scope::All(), job->job_id()).status();
        }
        return true;
      },
      [&] { return absl::Now() > deadline; });
  ASSERT_TRUE(st.ok()) << st;
  ASSERT_TRUE(cancel_status.ok()) << cancel_status;
  const v1::Job done = GetOrDie(manager.get(), job->job_id());
  std::cout << "tr-heu job ended " << v1::JobState_Name(done.state()) << " in phase '"
            << done.phase() << "'\n";
  // The only way to miss is finishing every phase between the bc event and
  // the cancel; then the job is unchanged, as the API promises.
  if (done.state() != v1::JOB_STATE_SUCCEEDED) {
    EXPECT_EQ(done.state(), v1::JOB_STATE_CANCELLED);
    EXPECT_EQ(done.error().code(), static_cast<int32_t>(absl::StatusCode::kCancelled));
  }
}

TEST(JobManager, CancelFinishedJobLeavesItUnchanged) {
  auto store = OpenStore(":memory:");
  auto manager = StartOrDie(store.get());
  auto job = manager->Submit(Scope::All(), TaxiSpec(), "");
  ASSERT_TRUE(job.ok());
  ASSERT_TRUE(WatchToEnd(manager.get(), job->job_id()).status.ok());
  auto cancelled = manager->Cancel(Scope::All(), job->job_id());
  ASSERT_TRUE(cancelled.ok());
  EXPECT_EQ(cancelled->state(), v1::JOB_STATE_SUCCEEDED);
  EXPECT_FALSE(cancelled->cancel_requested());
}

TEST_F(JobManagerHeldJob, WatchStopsWhenTheCallerCancels) {
  int seen = 0;
  const absl::Status st = manager->Watch(Scope::All(), 
      held->job_id(), 0,
      [&](const v1::JobEvent&) {
        ++seen;
        return true;
      },
      [&] { return seen >= 2; });  // QUEUED and RUNNING seen: the client goes away
  EXPECT_THAT(st, StatusIs(absl::StatusCode::kCancelled)) << st;
  EXPECT_EQ(seen, 2);
  store.Open();
  EXPECT_TRUE(WatchToEnd(manager.get(), held->job_id()).status.ok());
}

// ------------------------------------------------------------ failures

TEST(JobManager, CoreFailureEndsFailedWithItsStatusCode) {
  // One state, one action ever taken: the data admit no selectable reward,
  // and the core's FAILED_PRECONDITION is what the job reports.
  auto store = OpenStore(":memory:");
  const v1::DatasetHeader header = testutil::FiniteHeader(2, 2);
  v1::StepChunk chunk;
  for (int t = 0; t < 3; ++t) {
    v1::FiniteStep* s = chunk.add_finite_steps();
    s->set_t(t);
    s->set_state(0);
    s->set_action(0);
  }
  const v1::DatasetInfo info = PutDataset(store.get(), header, {chunk});
  auto manager = StartOrDie(store.get());
  v1::JobSpec spec;
  spec.set_dataset_id(info.dataset_id());
  auto job = manager->Submit(Scope::All(), spec, "");
  ASSERT_TRUE(job.ok()) << job.status();
  const Watched w = WatchToEnd(manager.get(), job->job_id());
  ASSERT_TRUE(w.status.ok()) << w.status;
  const v1::Job done = GetOrDie(manager.get(), job->job_id());
  ASSERT_EQ(done.state(), v1::JOB_STATE_FAILED) << done.DebugString();
  EXPECT_EQ(done.error().code(), static_cast<int32_t>(absl::StatusCode::kFailedPrecondition))
      << done.error().message();
  EXPECT_FALSE(done.error().message().empty());
  EXPECT_EQ(w.events.back().state(), v1::JOB_STATE_FAILED);
  EXPECT_EQ(w.events.back().message(), done.error().message());
  EXPECT_THAT(store->GetResult(job->job_id()).status(), StatusIs(absl::StatusCode::kNotFound));
}

// ------------------------------------------------------------ failed writes

// Waits (at most kHangGuard) until `done` holds.
template <typename Pred>
bool AwaitTrue(Pred done) {
  const absl::Time deadline = absl::Now() + kHangGuard;
  while (!done()) {
    if (absl::Now() > deadline) return false;
    absl::SleepFor(absl::Milliseconds(5));
  }
  return true;
}

// A manager over Gated(FailingWrites(SQLite)), with short backoffs and leases
// so that the lease sweep runs often.
struct FailingManager {
  FailingManager() : sqlite(OpenStore(":memory:")), failing(sqlite.get()), gated(&failing) {
    gated.Close();
    JobManagerOptions options;
    options.workers = 1;
    options.lease_ttl = absl::Milliseconds(300);
    options.end_write_attempts = 4;
    options.end_write_backoff = absl::Milliseconds(5);
    auto started = JobManager::Start(&gated, options);
    EXPECT_TRUE(started.ok()) << started.status();
    if (!started.ok()) return;
    manager = *std::move(started);
    held = SubmitHeld();
  }
  std::unique_ptr<SqliteJobStore> sqlite;
  testutil::FailingWritesJobStore failing;
  // Submits a Taxi job and waits (at most kHangGuard) until the worker
  // holds it at the gate.
  absl::StatusOr<v1::Job> SubmitHeld() {
    auto job = manager->Submit(Scope::All(), TaxiSpec(), "");
    if (job.ok() && !gated.AwaitBlocked(1, kHangGuard)) {
      return absl::DeadlineExceededError("no worker reached the gate");
    }
    return job;
  }

  GatedJobStore gated;
  std::unique_ptr<JobManager> manager;
  // The Taxi job the constructor submitted, held at the gate.
  absl::StatusOr<v1::Job> held = absl::UnavailableError("the job manager did not start");
};

TEST(JobManager, EndWriteThatFailsForAWhileIsRetriedAndTheJobSucceedsOnItsFirstAttempt) {
  CapturedLog log;
  FailingManager m;
  ASSERT_TRUE(m.held.ok()) << m.held.status();
  const std::string job_id = m.held->job_id();
  m.failing.FailEndWrites(2);  // the disk is full for the first two tries
  m.gated.Open();
  const Watched w = WatchToEnd(m.manager.get(), job_id);
  ASSERT_TRUE(w.status.ok()) << w.status;
  const v1::Job done = GetOrDie(m.manager.get(), job_id);
  EXPECT_EQ(done.state(), v1::JOB_STATE_SUCCEEDED) << done.DebugString();
  EXPECT_EQ(done.attempts(), 1) << "the outcome was kept, not re-run";
  EXPECT_EQ(m.failing.refused(), 2);
  auto result = m.sqlite->GetResult(job_id);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->table_size(), 501);
  // The worker logs after the write that the watcher already saw.
  EXPECT_TRUE(AwaitTrue([&] { return !log.Lines("state=SUCCEEDED").empty(); }));
  EXPECT_THAT(log.Lines("state=FAILED"), ::testing::IsEmpty());
  EXPECT_EQ(log.Lines("storing its end failed").size(), 2u);
  EXPECT_EQ(log.Lines("state=SUCCEEDED").size(), 1u);
}

TEST(JobManager, JobWhoseEveryWriteIsRefusedStaysRunningThenRunsAgainWhenTheStoreRecovers) {
  CapturedLog log;
  FailingManager m;
  ASSERT_TRUE(m.held.ok()) << m.held.status();
  const std::string job_id = m.held->job_id();
  m.failing.SetFull(true);  // every write from here on fails, as on a full disk
  m.gated.Open();
  // The run stops at its first refused progress write; its end is refused
  // end_write_attempts (4) times.
  ASSERT_TRUE(AwaitTrue([&] { return !log.Lines("could not record").empty(); }));
  const std::vector<std::string> lines = log.Lines(job_id);
  EXPECT_EQ(log.Lines("could not record state=QUEUED").size(), 1u)
      << "the log says what the store holds: " << ::testing::PrintToString(lines);
  EXPECT_THAT(log.Lines("state=FAILED"), ::testing::IsEmpty());
  EXPECT_EQ(log.Lines("storing its end failed").size(), 3u);
  const v1::Job stuck = GetOrDie(m.manager.get(), job_id);
  EXPECT_EQ(stuck.state(), v1::JOB_STATE_RUNNING) << "and the store says RUNNING";

  m.failing.SetFull(false);  // space again: the sweep re-queues, a worker re-runs
  const Watched w = WatchToEnd(m.manager.get(), job_id);
  ASSERT_TRUE(w.status.ok()) << w.status;
  const v1::Job done = GetOrDie(m.manager.get(), job_id);
  EXPECT_EQ(done.state(), v1::JOB_STATE_SUCCEEDED) << done.DebugString();
  EXPECT_EQ(done.attempts(), 2);
  bool requeued = false;
  for (const v1::JobEvent& e : w.events) {
    requeued = requeued || (e.state() == v1::JOB_STATE_QUEUED &&
                            e.message().find("re-queued") != std::string::npos);
  }
  EXPECT_TRUE(requeued) << "the re-queue is an event";
  EXPECT_EQ(log.Lines("state=QUEUED: re-queued").size(), 1u) << "and a log line";
}

// ------------------------------------------------------------ shutdown and restart

TEST(JobManager, SubmitAfterShutdownIsUnavailable) {
  auto store = OpenStore(":memory:");
  auto manager = StartOrDie(store.get());
  manager->Shutdown();
  EXPECT_THAT(manager->Submit(Scope::All(), TaxiSpec(), "").status(), StatusIs(absl::StatusCode::kUnavailable));
  manager->Shutdown();  // idempotent
}

TEST(JobManager, ShutdownRequeuesInterruptedJobsAndRestartFinishesThem) {
  TempDir dir;
  const std::string path = dir.File("jobs.db");
  std::string first_id, second_id;
  {
    GatedManager gated(path);
    GatedJobStore& store = gated.store;
  auto& manager = gated.manager;
    auto first = gated.SubmitHeld("first");
    ASSERT_TRUE(first.ok()) << first.status();
    auto second = manager->Submit(Scope::All(), TaxiSpec(), "second");
    ASSERT_TRUE(second.ok());
    first_id = first->job_id();
    second_id = second->job_id();
    EXPECT_EQ(GetOrDie(manager.get(), first_id).state(), v1::JOB_STATE_RUNNING);

    std::thread stopper([&] { manager->Shutdown(); });
    // Watch returns UNAVAILABLE once the manager is stopping; only then is
    // the blocked worker released, so it sees the shutdown at its first
    // progress report.
    const Watched w = WatchToEnd(manager.get(), first_id);
    EXPECT_THAT(w.status, StatusIs(absl::StatusCode::kUnavailable)) << w.status;
    store.Open();
    stopper.join();

    const v1::Job interrupted = GetOrDie(manager.get(), first_id);
    EXPECT_EQ(interrupted.state(), v1::JOB_STATE_QUEUED) << "not CANCELLED";
    EXPECT_EQ(interrupted.attempts(), 0) << "a shutdown does not use an attempt";
    EXPECT_FALSE(interrupted.has_start_time());
    EXPECT_EQ(GetOrDie(manager.get(), second_id).state(), v1::JOB_STATE_QUEUED);
  }
  // A new process: the file is reopened and the manager resumes both jobs.
  auto store = SqliteJobStore::Open(path);
  ASSERT_TRUE(store.ok()) << store.status();
  auto manager = StartOrDie(store->get(), /*workers=*/1);
  for (const std::string& id : {first_id, second_id}) {
    const Watched w = WatchToEnd(manager.get(), id);
    ASSERT_TRUE(w.status.ok()) << w.status;
    ExpectContiguous(w.events, 1);
  }
  const v1::Job first = GetOrDie(manager.get(), first_id);
  const v1::Job second = GetOrDie(manager.get(), second_id);
  EXPECT_EQ(first.state(), v1::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(first.attempts(), 1);
  EXPECT_EQ(second.state(), v1::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(second.attempts(), 1);
  // One worker, creation order: the first job started first.
  EXPECT_LE(first.start_time().seconds() * 1000000000LL + first.start_time().nanos(),
            second.start_time().seconds() * 1000000000LL + second.start_time().nanos());
  auto result = (*store)->GetResult(first_id);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->table_size(), 501);
  // The request ids survived the restart too.
  auto again = manager->Submit(Scope::All(), TaxiSpec(), "first");
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->job_id(), first_id);
}

TEST(JobManager, StartRequeuesJobsFoundRunningAfterACrash) {
  TempDir dir;
  const std::string path = dir.File("crashed.db");
  const std::string crashed = "job-0000000000000001";
  const std::string waiting = "job-0000000000000002";
  const std::string abandoned = "job-0000000000000003";
  {
    // What a crashed server leaves behind: a RUNNING job mid-phase, a
    // QUEUED one, and a RUNNING one whose cancel had been acknowledged.
    auto store = OpenStore(path);
    auto put = [&](const std::string& id, v1::JobState state, bool cancel) {
      v1::Job job;
      job.set_job_id(id);
      *job.mutable_spec() = TaxiSpec();
      job.set_state(state);
      job.set_cancel_requested(cancel);
      if (state == v1::JOB_STATE_RUNNING) {
        job.set_attempts(1);
        job.set_phase("eco_q");
        job.set_progress(0.2);
      }
      ASSERT_TRUE(store->PutJob(job).ok());
      v1::JobEvent e;
      e.set_job_id(id);
      e.set_sequence(1);
      e.set_state(state);
      ASSERT_TRUE(store->AppendEvent(e).ok());
    };
    put(crashed, v1::JOB_STATE_RUNNING, false);
    put(waiting, v1::JOB_STATE_QUEUED, false);
    put(abandoned, v1::JOB_STATE_RUNNING, true);
  }
  auto store = SqliteJobStore::Open(path);
  ASSERT_TRUE(store.ok()) << store.status();
  auto manager = StartOrDie(store->get(), /*workers=*/1);

  const Watched w = WatchToEnd(manager.get(), crashed);
  ASSERT_TRUE(w.status.ok()) << w.status;
  ExpectContiguous(w.events, 1);
  ASSERT_GE(w.events.size(), 2u);
  EXPECT_EQ(w.events[1].state(), v1::JOB_STATE_QUEUED);
  EXPECT_THAT(w.events[1].message(), HasSubstr("re-queued after a restart"));
  const v1::Job recovered = GetOrDie(manager.get(), crashed);
  EXPECT_EQ(recovered.state(), v1::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(recovered.attempts(), 2);

  ASSERT_TRUE(WatchToEnd(manager.get(), waiting).status.ok());
  const v1::Job queued = GetOrDie(manager.get(), waiting);
  EXPECT_EQ(queued.state(), v1::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(queued.attempts(), 1);
  EXPECT_LE(recovered.start_time().seconds(), queued.start_time().seconds());

  const v1::Job cancelled = GetOrDie(manager.get(), abandoned);
  EXPECT_EQ(cancelled.state(), v1::JOB_STATE_CANCELLED);
  EXPECT_EQ(cancelled.error().code(), static_cast<int32_t>(absl::StatusCode::kCancelled));
  EXPECT_EQ(cancelled.attempts(), 1) << "not run again";
}

// Two replicas: two managers, each with its own connection pool, on one
// PostgreSQL database. Every job runs exactly once (one "started" event,
// attempts 1), and a watch on either manager follows jobs the other runs.
TEST(JobManager, TwoManagersOnOnePostgresDatabaseRunEveryJobOnce) {
  const testutil::PgTestDatabase db = testutil::NewPgTestDatabase("two_managers");
  if (!db.skip.empty()) GTEST_SKIP() << db.skip;
  PgJobStoreOptions pg;
  pg.dsn = db.dsn;
  auto store_a = PgJobStore::Open(pg);
  ASSERT_TRUE(store_a.ok()) << store_a.status();
  auto store_b = PgJobStore::Open(pg);
  ASSERT_TRUE(store_b.ok()) << store_b.status();
  ASSERT_TRUE((*store_a)->PutDataset(Taxi().info, Taxi().content).ok());
  JobManagerOptions options;
  options.workers = 1;
  options.owner = "replica-a";
  auto a = JobManager::Start(store_a->get(), options);
  ASSERT_TRUE(a.ok()) << a.status();
  options.owner = "replica-b";
  auto b = JobManager::Start(store_b->get(), options);
  ASSERT_TRUE(b.ok()) << b.status();

  std::vector<std::string> ids;
  for (int i = 0; i < 6; ++i) {
    JobManager* m = (i % 2 == 0 ? a : b)->get();
    auto job = m->Submit(Scope::All(), TaxiSpec(), absl::StrCat("req-", i));
    ASSERT_TRUE(job.ok()) << job.status();
    ids.push_back(job->job_id());
  }
  // The same request_id on the other replica answers with the same job.
  auto again = (*b)->Submit(Scope::All(), TaxiSpec(), "req-0");
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_EQ(again->job_id(), ids[0]);

  for (size_t i = 0; i < ids.size(); ++i) {
    const Watched w = WatchToEnd((i % 2 == 0 ? b : a)->get(), ids[i]);  // the other one
    ASSERT_TRUE(w.status.ok()) << w.status;
    ExpectContiguous(w.events, 1);
    int started = 0;
    for (const v1::JobEvent& e : w.events) started += e.message() == "started";
    EXPECT_EQ(started, 1) << ids[i];
    ASSERT_FALSE(w.events.empty());
    EXPECT_EQ(w.events.back().state(), v1::JOB_STATE_SUCCEEDED);
    const v1::Job job = GetOrDie(a->get(), ids[i]);
    EXPECT_EQ(job.state(), v1::JOB_STATE_SUCCEEDED);
    EXPECT_EQ(job.attempts(), 1);
    auto result = (*store_b)->GetResult(ids[i]);
    ASSERT_TRUE(result.ok()) << result.status();
    EXPECT_EQ(result->table_size(), 501);
  }
}

// A job the process died under max_attempts times ends FAILED instead of
// killing every restart; one below the cap runs once more.
TEST(JobManager, AJobThatKeptKillingItsProcessEndsFailedNotInALoop) {
  TempDir dir;
  const std::string path = dir.File("loop.db");
  const std::string doomed = "job-0000000000000001";
  const std::string last_chance = "job-0000000000000002";
  {
    auto store = OpenStore(path);
    for (const auto& [id, attempts] : {std::pair{doomed, 3}, std::pair{last_chance, 2}}) {
      v1::Job job;
      job.set_job_id(id);
      *job.mutable_spec() = TaxiSpec();
      job.set_state(v1::JOB_STATE_RUNNING);
      job.set_attempts(attempts);
      job.set_phase("hessian");
      ASSERT_TRUE(store->PutJob(job).ok());
      v1::JobEvent e;
      e.set_job_id(id);
      e.set_sequence(1);
      e.set_state(v1::JOB_STATE_RUNNING);
      ASSERT_TRUE(store->AppendEvent(e).ok());
    }
  }
  auto store = SqliteJobStore::Open(path);
  ASSERT_TRUE(store.ok()) << store.status();
  JobManagerOptions options;
  options.workers = 1;
  options.max_attempts = 3;
  auto manager = JobManager::Start(store->get(), options);
  ASSERT_TRUE(manager.ok()) << manager.status();
  const v1::Job failed = GetOrDie(manager->get(), doomed);
  EXPECT_EQ(failed.state(), v1::JOB_STATE_FAILED);
  EXPECT_EQ(failed.error().code(), static_cast<int32_t>(absl::StatusCode::kAborted));
  EXPECT_THAT(failed.error().message(), HasSubstr("3 time(s)"));
  EXPECT_THAT(failed.error().message(), HasSubstr("phase 'hessian'"));
  EXPECT_THAT(failed.error().message(), HasSubstr("--max_attempts = 3"));
  ASSERT_TRUE(WatchToEnd(manager->get(), last_chance).status.ok());
  const v1::Job ran = GetOrDie(manager->get(), last_chance);
  EXPECT_EQ(ran.state(), v1::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(ran.attempts(), 3);
}

// Tenants: a job is NOT_FOUND outside its tenant's scope, request ids are
// per tenant, and Scope::All sees every tenant's jobs.
TEST(JobManager, JobsAreScopedByTenant) {
  TempDir dir;
  auto store = OpenStore(dir.File("tenants.db"));
  v1::DatasetInfo b_info = Taxi().info;
  b_info.set_tenant("b");
  ASSERT_TRUE(store->PutDataset(b_info, Taxi().content).ok());
  auto manager = StartOrDie(store.get(), /*workers=*/1);
  const Scope b = Scope::Tenant("b"), c = Scope::Tenant("c");
  auto job = manager->Submit(b, TaxiSpec(), "r");
  ASSERT_TRUE(job.ok()) << job.status();
  EXPECT_EQ(job->tenant(), "b");
  EXPECT_EQ(manager->Get(c, job->job_id()).status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(manager->Cancel(c, job->job_id()).status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(manager->Delete(c, job->job_id()).code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(manager->Watch(c, job->job_id(), 0, [](const v1::JobEvent&) { return true; },
                           nullptr)
                .code(),
            absl::StatusCode::kNotFound);
  EXPECT_EQ(manager->Submit(c, TaxiSpec(), "r").status().code(), absl::StatusCode::kNotFound)
      << "c has no copy of the dataset";
  auto again = manager->Submit(b, TaxiSpec(), "r");
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->job_id(), job->job_id());
  auto mine = manager->Submit(Scope::All(""), TaxiSpec(), "r");
  ASSERT_TRUE(mine.ok()) << mine.status();
  EXPECT_NE(mine->job_id(), job->job_id()) << "request ids are per tenant";
  EXPECT_TRUE(manager->Get(Scope::All(), job->job_id()).ok());
  auto of_b = store->ListJobs(b, v1::JOB_STATE_UNSPECIFIED, "", "", 0);
  ASSERT_TRUE(of_b.ok());
  EXPECT_EQ(of_b->size(), 1u);
}

// The memory estimate refuses before anything is converted or stored.
TEST(JobManager, SubmitRefusesAJobWhoseEstimatedMemoryExceedsTheLimit) {
  TempDir dir;
  auto store = OpenStore(dir.File("memory.db"));
  JobManagerOptions options;
  options.max_job_memory_bytes = int64_t{1} << 20;  // 1 MiB: Taxi needs more
  auto manager = JobManager::Start(store.get(), options);
  ASSERT_TRUE(manager.ok());
  const absl::Status st = (*manager)->Submit(Scope::All(), TaxiSpec(), "").status();
  EXPECT_EQ(st.code(), absl::StatusCode::kResourceExhausted) << st;
  EXPECT_THAT(std::string(st.message()), HasSubstr("--max_job_memory_mb"));
  EXPECT_THAT(std::string(st.message()), HasSubstr("1.0 MiB"));
  auto listed = store->ListJobs(Scope::All(), v1::JOB_STATE_UNSPECIFIED, "", "", 0);
  ASSERT_TRUE(listed.ok());
  EXPECT_TRUE(listed->empty());
}

}  // namespace
}  // namespace crirl::jobs
