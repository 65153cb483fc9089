// The real service on 127.0.0.1:0 over a SqliteJobStore in a temp dir,
// driven through crirl::client::Client: Taxi upload -> job -> result equal
// to the in-process SolveFinite, the error codes of the wire contract, paging
// and a restart over the same store file.
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include "absl/synchronization/mutex.h"
#include "absl/synchronization/notification.h"
#include "client/lib/client.h"
#include "core/continuous/continuous_crirl.h"
#include "core/crirl.h"
#include "core/envs/lqg.h"
#include "core/envs/taxi.h"
#include "core/envs/taxi_expert.h"
#include "core/finite/finite_mdp.h"
#include "server/jobs/job_manager.h"
#include "server/jobs/sqlite_job_store.h"
#include "server/service/crirl_service.h"
#include "tests/support/expert_data.h"
#include "tests/support/status_matchers.h"
#include "tests/support/taxi_fixture.h"
#include "tests/support/test_server.h"

namespace crirl {
namespace {

using ::crirl::testutil::StatusIs;

using client::Client;

using testutil::TestServer;

// Taxi expert data shared by all tests (the expert fit is the slow part).
struct TaxiData {
  const taxi::Expert& expert;
  FiniteDataset data;
};

const TaxiData& Taxi() {
  static const TaxiData* taxi = new TaxiData{testutil::TaxiExpert(), testutil::SampleTaxi(40, 11)};
  return *taxi;
}

client::UploadOptions TaxiUpload() {
  client::UploadOptions o;
  o.features = &Taxi().expert.features;
  o.absorbing_state = taxi::kAbsorbingState;
  o.metadata = {{"domain", "taxi"}};
  return o;
}

v1::JobSpec TaxiSpec(const std::string& dataset_id) {
  v1::JobSpec spec;
  spec.set_dataset_id(dataset_id);
  spec.mutable_boltzmann()->set_eps(0.0);
  spec.set_criterion(v1::CRITERION_TR_PROJ);
  return spec;
}

class ServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = std::filesystem::temp_directory_path() /
           ("crirl_server_test_" + std::to_string(getpid()) + "_" + info->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  std::string DbPath() const { return (dir_ / "crirl.db").string(); }

  // A server on DbPath() and a client of it; either is null (with a test
  // failure) when it cannot start. The client goes before the server.
  struct Connected {
    std::unique_ptr<TestServer> server;
    std::unique_ptr<Client> client;
  };
  Connected StartAndConnect() const {
    Connected out{TestServer::Start(DbPath()), nullptr};
    if (out.server != nullptr) out.client = out.server->Connect();
    return out;
  }

  // Uploads the Taxi data; the dataset id.
  static std::string UploadTaxi(Client& c) {
    auto up = c.UploadFinite(Taxi().data, TaxiUpload());
    EXPECT_TRUE(up.ok()) << up.status();
    return up.ok() ? up->dataset.dataset_id() : "";
  }

  // Watches the job to its end; the events seen.
  static std::vector<v1::JobEvent> WatchToEnd(Client& c, const std::string& job_id) {
    std::vector<v1::JobEvent> events;
    absl::Status st = c.Watch(job_id, [&](const v1::JobEvent& e) {
      events.push_back(e);
      return true;
    });
    EXPECT_TRUE(st.ok()) << st;
    return events;
  }

  std::filesystem::path dir_;
};

TEST_F(ServerTest, ReuploadingTheSameDataReturnsTheSameIdNotCreated) {
  auto [server, c] = StartAndConnect();
  ASSERT_NE(c, nullptr);

  std::vector<std::pair<int64_t, int64_t>> progress;
  client::UploadOptions o = TaxiUpload();
  o.chunk_bytes = 2048;  // several chunks
  o.progress = [&](int64_t sent, int64_t total) { progress.emplace_back(sent, total); };
  auto first = c->UploadFinite(Taxi().data, o);
  ASSERT_TRUE(first.ok()) << first.status();
  EXPECT_TRUE(first->created);
  EXPECT_EQ(first->dataset.dataset_id().rfind("sha256:", 0), 0u) << first->dataset.dataset_id();
  EXPECT_EQ(first->dataset.num_episodes(), 40);
  EXPECT_EQ(first->dataset.num_steps(), Taxi().data.NumSteps());
  EXPECT_EQ(first->dataset.header().finite().num_states(), taxi::kNumStates);
  EXPECT_EQ(first->dataset.header().metadata().at("domain"), "taxi");
  ASSERT_GT(progress.size(), 2u);
  EXPECT_EQ(progress.back().first, progress.back().second) << "the last report is complete";

  auto second = c->UploadFinite(Taxi().data, TaxiUpload());  // other chunking, same content
  ASSERT_TRUE(second.ok()) << second.status();
  EXPECT_FALSE(second->created);
  EXPECT_EQ(second->dataset.dataset_id(), first->dataset.dataset_id());

  auto info = c->GetDataset(first->dataset.dataset_id());
  ASSERT_TRUE(info.ok()) << info.status();
  EXPECT_EQ(info->num_steps(), first->dataset.num_steps());
}

TEST_F(ServerTest, JobResultEqualsInProcessSolveAndEvaluateMatchesTable) {
  auto [server, c] = StartAndConnect();
  ASSERT_NE(c, nullptr);
  const std::string dataset_id = UploadTaxi(*c);
  ASSERT_FALSE(dataset_id.empty());

  auto job = c->Submit(TaxiSpec(dataset_id), "taxi-1");
  ASSERT_TRUE(job.ok()) << job.status();
  EXPECT_EQ(job->state(), v1::JOB_STATE_QUEUED);
  auto again = c->Submit(TaxiSpec(dataset_id), "taxi-1");
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_EQ(again->job_id(), job->job_id()) << "same request_id and spec: the same job";
  v1::JobSpec other = TaxiSpec(dataset_id);
  other.mutable_boltzmann()->set_eps(0.1);
  EXPECT_THAT(c->Submit(other, "taxi-1").status(), StatusIs(absl::StatusCode::kAlreadyExists));

  const std::vector<v1::JobEvent> events = WatchToEnd(*c, job->job_id());
  ASSERT_FALSE(events.empty());
  for (size_t i = 0; i < events.size(); ++i) {
    EXPECT_EQ(events[i].sequence(), static_cast<int64_t>(i + 1));
    EXPECT_EQ(events[i].job_id(), job->job_id());
  }
  EXPECT_EQ(events.front().state(), v1::JOB_STATE_QUEUED);
  EXPECT_EQ(events.back().state(), v1::JOB_STATE_SUCCEEDED) << events.back().message();
  auto done = c->GetJob(job->job_id());
  ASSERT_TRUE(done.ok()) << done.status();
  EXPECT_EQ(done->state(), v1::JOB_STATE_SUCCEEDED);
  EXPECT_DOUBLE_EQ(done->progress(), 1.0);

  auto result = c->GetResult(job->job_id(), /*rows_per_chunk=*/64);
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_EQ(result->table.rows(), 501);
  ASSERT_EQ(result->table.cols(), 6);

  CrIrlOptions options;
  options.eps = 0.0;
  options.completion.absorbing_state = taxi::kAbsorbingState;
  auto expected = SolveFinite(Taxi().data, &Taxi().expert.features, options);
  ASSERT_TRUE(expected.ok()) << expected.status();
  ASSERT_TRUE(expected->table.has_value());
  const double max_diff = (result->table - *expected->table).cwiseAbs().maxCoeff();
  EXPECT_LE(max_diff, 1e-12) << "remote vs in-process reward table";
  ASSERT_EQ(result->header.theta_size(), expected->theta.size());
  EXPECT_EQ(result->header.visited_rewards_size(), static_cast<int>(expected->reward.size()));
  EXPECT_EQ(result->header.diagnostics().num_pairs(), expected->summary.num_pairs);
  EXPECT_EQ(result->header.diagnostics().policy_rank(), expected->summary.eco_q.policy_rank);

  const std::vector<int32_t> states = {0, 17, 250, 499, 500};
  const std::vector<int32_t> actions = {0, 5, 2, 4, 1};
  auto rewards = c->EvaluateFinite(job->job_id(), states, actions);
  ASSERT_TRUE(rewards.ok()) << rewards.status();
  ASSERT_EQ(rewards->size(), 5);
  for (size_t i = 0; i < states.size(); ++i) {
    EXPECT_EQ((*rewards)(i), result->table(states[i], actions[i])) << "point " << i;
  }
  EXPECT_EQ(c->EvaluateFinite(job->job_id(), {501}, {0}).status().code(),
            absl::StatusCode::kInvalidArgument);

  // Finished jobs can be deleted; then they are gone.
  EXPECT_TRUE(c->Delete(job->job_id()).ok());
  EXPECT_THAT(c->GetJob(job->job_id()).status(), StatusIs(absl::StatusCode::kNotFound));
}

TEST_F(ServerTest, BadHeaderIsInvalidArgumentNamingTheField) {
  auto [server, c] = StartAndConnect();
  ASSERT_NE(c, nullptr);
  FiniteDataset bad = Taxi().data;
  bad.gamma = 1.5;
  auto up = c->UploadFinite(bad, TaxiUpload());
  ASSERT_THAT(up.status(), StatusIs(absl::StatusCode::kInvalidArgument)) << up.status();
  EXPECT_NE(up.status().message().find("header.gamma"), std::string::npos) << up.status();

  client::UploadOptions o = TaxiUpload();
  o.absorbing_state = 900;
  up = c->UploadFinite(Taxi().data, o);
  ASSERT_THAT(up.status(), StatusIs(absl::StatusCode::kInvalidArgument)) << up.status();
  EXPECT_NE(up.status().message().find("absorbing_state"), std::string::npos) << up.status();
}

TEST_F(ServerTest, UnknownIdsAreNotFound) {
  auto [server, c] = StartAndConnect();
  ASSERT_NE(c, nullptr);
  EXPECT_THAT(c->GetJob("job-0000000000000000").status(), StatusIs(absl::StatusCode::kNotFound));
  EXPECT_THAT(c->GetResult("job-0000000000000000").status(), StatusIs(absl::StatusCode::kNotFound));
  EXPECT_THAT(c->Cancel("job-0000000000000000").status(), StatusIs(absl::StatusCode::kNotFound));
  EXPECT_EQ(c->Watch("job-0000000000000000", [](const v1::JobEvent&) { return true; }).code(),
            absl::StatusCode::kNotFound);
  EXPECT_THAT(c->GetDataset("sha256:00").status(), StatusIs(absl::StatusCode::kNotFound));
  EXPECT_THAT(c->Submit(TaxiSpec("sha256:00")).status(), StatusIs(absl::StatusCode::kNotFound));
  EXPECT_THAT(c->GetJob("").status(), StatusIs(absl::StatusCode::kInvalidArgument));
}

TEST_F(ServerTest, ResultOfQueuedOrRunningJobIsFailedPreconditionAndQueueLimitIsExhausted) {
  jobs::JobManagerOptions job_options;
  job_options.workers = 1;
  job_options.max_queued_jobs = 2;
  auto server = TestServer::Start(DbPath(), job_options);
  ASSERT_NE(server, nullptr);
  auto c = server->Connect();
  ASSERT_NE(c, nullptr);
  const std::string dataset_id = UploadTaxi(*c);
  ASSERT_FALSE(dataset_id.empty());

  server->gate().Close();
  auto running = c->Submit(TaxiSpec(dataset_id));
  ASSERT_TRUE(running.ok()) << running.status();
  ASSERT_TRUE(server->gate().AwaitBlocked(1, absl::Seconds(30)));
  auto queued1 = c->Submit(TaxiSpec(dataset_id));
  auto queued2 = c->Submit(TaxiSpec(dataset_id));
  ASSERT_TRUE(queued1.ok()) << queued1.status();
  ASSERT_TRUE(queued2.ok()) << queued2.status();
  auto refused = c->Submit(TaxiSpec(dataset_id));
  EXPECT_THAT(refused.status(), StatusIs(absl::StatusCode::kResourceExhausted)) << refused.status();

  auto state = c->GetJob(running->job_id());
  ASSERT_TRUE(state.ok());
  EXPECT_EQ(state->state(), v1::JOB_STATE_RUNNING);
  for (const std::string& id : {running->job_id(), queued1->job_id()}) {
    auto r = c->GetResult(id);
    EXPECT_THAT(r.status(), StatusIs(absl::StatusCode::kFailedPrecondition)) << id << ": " << r.status();
    EXPECT_EQ(c->EvaluateFinite(id, {0}, {0}).status().code(),
              absl::StatusCode::kFailedPrecondition);
    EXPECT_THAT(c->Delete(id), StatusIs(absl::StatusCode::kFailedPrecondition));
  }
  EXPECT_THAT(c->DeleteDataset(dataset_id), StatusIs(absl::StatusCode::kFailedPrecondition));

  // A queued job is cancelled at once; the running one at its next report.
  auto cancelled = c->Cancel(queued1->job_id());
  ASSERT_TRUE(cancelled.ok()) << cancelled.status();
  EXPECT_EQ(cancelled->state(), v1::JOB_STATE_CANCELLED);
  auto stopping = c->Cancel(running->job_id());
  ASSERT_TRUE(stopping.ok()) << stopping.status();
  EXPECT_TRUE(stopping->cancel_requested());
  server->gate().Open();
  WatchToEnd(*c, running->job_id());
  auto ended = c->GetJob(running->job_id());
  ASSERT_TRUE(ended.ok());
  EXPECT_EQ(ended->state(), v1::JOB_STATE_CANCELLED);
  WatchToEnd(*c, queued2->job_id());
  auto last = c->GetJob(queued2->job_id());
  ASSERT_TRUE(last.ok());
  EXPECT_EQ(last->state(), v1::JOB_STATE_SUCCEEDED);
}

TEST_F(ServerTest, DatasetOverTheSizeLimitIsResourceExhausted) {
  service::ServiceOptions service_options;
  service_options.max_dataset_bytes = 4096;
  auto server = TestServer::Start(DbPath(), {}, service_options);
  ASSERT_NE(server, nullptr);
  auto c = server->Connect();
  ASSERT_NE(c, nullptr);
  client::UploadOptions o;  // no features: the header alone fits
  o.chunk_bytes = 1024;
  auto up = c->UploadFinite(Taxi().data, o);
  EXPECT_THAT(up.status(), StatusIs(absl::StatusCode::kResourceExhausted)) << up.status();
  auto list = c->ListDatasets();
  ASSERT_TRUE(list.ok()) << list.status();
  EXPECT_EQ(list->datasets_size(), 0) << "nothing stored";
}

TEST_F(ServerTest, ListJobsPagesThroughAllJobs) {
  auto [server, c] = StartAndConnect();
  ASSERT_NE(c, nullptr);
  const std::string dataset_id = UploadTaxi(*c);
  ASSERT_FALSE(dataset_id.empty());
  server->gate().Close();  // keep them from running: the listing is stable
  std::set<std::string> submitted;
  for (int i = 0; i < 3; ++i) {
    auto job = c->Submit(TaxiSpec(dataset_id));
    ASSERT_TRUE(job.ok()) << job.status();
    submitted.insert(job->job_id());
  }

  client::ListJobsQuery q;
  q.page_size = 2;
  auto page1 = c->ListJobs(q);
  ASSERT_TRUE(page1.ok()) << page1.status();
  EXPECT_EQ(page1->jobs_size(), 2);
  ASSERT_FALSE(page1->next_page_token().empty());
  q.page_token = page1->next_page_token();
  auto page2 = c->ListJobs(q);
  ASSERT_TRUE(page2.ok()) << page2.status();
  EXPECT_EQ(page2->jobs_size(), 1);
  EXPECT_TRUE(page2->next_page_token().empty());
  std::set<std::string> listed;
  for (const auto* page : {&*page1, &*page2}) {
    for (const v1::Job& job : page->jobs()) listed.insert(job.job_id());
  }
  EXPECT_EQ(listed, submitted);

  client::ListJobsQuery filtered;
  filtered.state = v1::JOB_STATE_SUCCEEDED;
  auto none = c->ListJobs(filtered);
  ASSERT_TRUE(none.ok()) << none.status();
  EXPECT_EQ(none->jobs_size(), 0);

  client::ListJobsQuery bad;
  bad.page_token = "not a token";
  EXPECT_THAT(c->ListJobs(bad).status(), StatusIs(absl::StatusCode::kInvalidArgument));
  bad.page_token = "";
  bad.page_size = -1;
  EXPECT_THAT(c->ListJobs(bad).status(), StatusIs(absl::StatusCode::kInvalidArgument));
  // A dataset listing's token is no job listing's token.
  client::UploadOptions other = TaxiUpload();
  other.metadata["copy"] = "2";  // other header, other content id
  ASSERT_TRUE(c->UploadFinite(Taxi().data, other).ok());
  auto datasets = c->ListDatasets(1);
  ASSERT_TRUE(datasets.ok()) << datasets.status();
  EXPECT_EQ(datasets->datasets_size(), 1);
  ASSERT_FALSE(datasets->next_page_token().empty());
  auto rest = c->ListDatasets(1, datasets->next_page_token());
  ASSERT_TRUE(rest.ok()) << rest.status();
  EXPECT_EQ(rest->datasets_size(), 1);
  EXPECT_TRUE(rest->next_page_token().empty());
  bad.page_size = 0;
  bad.page_token = datasets->next_page_token();
  EXPECT_THAT(c->ListJobs(bad).status(), StatusIs(absl::StatusCode::kInvalidArgument));

  for (const std::string& id : submitted) ASSERT_TRUE(c->Cancel(id).ok());
  server->gate().Open();
}

// 16 KiB of labels a job is the most a spec may carry; 150 such jobs are
// 2.5 MB of rows, more than a page may hold (2 MiB): the listing is cut
// short by bytes with a token, and every job is still reached. One label
// too many, a value too long or oversized metadata is INVALID_ARGUMENT
// naming the field.
TEST_F(ServerTest, LabelsAreBoundedAndListPagesStayUnderTheByteLimitWhateverTheRowsHold) {
  auto [server, c] = StartAndConnect();
  ASSERT_NE(c, nullptr);
  const std::string dataset_id = UploadTaxi(*c);
  ASSERT_FALSE(dataset_id.empty());
  server->gate().Close();

  v1::JobSpec too_many = TaxiSpec(dataset_id);
  for (int i = 0; i < 65; ++i) (*too_many.mutable_labels())["k" + std::to_string(i)] = "v";
  auto refused = c->Submit(too_many);
  EXPECT_THAT(refused.status(), StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_EQ(refused.status().message(), "spec.labels: 65 entries, at most 64");
  v1::JobSpec too_long = TaxiSpec(dataset_id);
  (*too_long.mutable_labels())["note"] = std::string(5000, 'x');
  EXPECT_EQ(c->Submit(too_long).status().message(),
            "spec.labels[\"note\"]: 5000 bytes, at most 1024");
  client::UploadOptions big_metadata = TaxiUpload();
  big_metadata.metadata["notes"] = std::string(2000, 'm');
  auto up = c->UploadFinite(Taxi().data, big_metadata);
  EXPECT_THAT(up.status(), StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_EQ(up.status().message(), "header.metadata[\"notes\"]: 2000 bytes, at most 1024");

  std::set<std::string> submitted;
  for (int i = 0; i < 150; ++i) {
    v1::JobSpec spec = TaxiSpec(dataset_id);
    for (int l = 0; l < 16; ++l) {
      (*spec.mutable_labels())[absl::StrCat("l", l)] = std::string(1000, 'a' + l);
    }
    auto job = c->Submit(spec);
    ASSERT_TRUE(job.ok()) << job.status();
    submitted.insert(job->job_id());
  }
  client::ListJobsQuery q;
  q.page_size = 1000;
  std::set<std::string> listed;
  int pages = 0;
  do {
    auto page = c->ListJobs(q);
    ASSERT_TRUE(page.ok()) << page.status();
    EXPECT_LE(page->ByteSizeLong(), size_t{2} << 20) << "page " << pages;
    EXPECT_GT(page->jobs_size(), 0);
    for (const v1::Job& job : page->jobs()) listed.insert(job.job_id());
    q.page_token = page->next_page_token();
    ++pages;
  } while (!q.page_token.empty() && pages < 10);
  EXPECT_EQ(pages, 2);
  EXPECT_EQ(listed, submitted);
  for (const std::string& id : submitted) ASSERT_TRUE(c->Cancel(id).ok());
  server->gate().Open();
}

TEST_F(ServerTest, FinishedJobAndResultSurviveARestart) {
  std::string job_id;
  Matrix table;
  {
    auto [server, c] = StartAndConnect();
    ASSERT_NE(c, nullptr);
    const std::string dataset_id = UploadTaxi(*c);
    auto job = c->Submit(TaxiSpec(dataset_id));
    ASSERT_TRUE(job.ok()) << job.status();
    job_id = job->job_id();
    WatchToEnd(*c, job_id);
    auto result = c->GetResult(job_id);
    ASSERT_TRUE(result.ok()) << result.status();
    table = result->table;
    server->Stop();
  }
  auto [server, c] = StartAndConnect();
  ASSERT_NE(c, nullptr);
  auto job = c->GetJob(job_id);
  ASSERT_TRUE(job.ok()) << job.status();
  EXPECT_EQ(job->state(), v1::JOB_STATE_SUCCEEDED);
  auto result = c->GetResult(job_id);
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_EQ(result->table.rows(), table.rows());
  EXPECT_EQ(result->table, table);
  // Its events are still there: a late watcher sees the whole history.
  const std::vector<v1::JobEvent> events = WatchToEnd(*c, job_id);
  ASSERT_FALSE(events.empty());
  EXPECT_EQ(events.back().state(), v1::JOB_STATE_SUCCEEDED);
}

// Continuous end to end: 1D LQG demonstrations -> SolveContinuous on the
// server -> the kNN reward model in the result and EvaluateReward on it equal
// the in-process computation.
TEST_F(ServerTest, ContinuousJobReturnsTheKnnModelAndEvaluatesRemotely) {
  auto [server, c] = StartAndConnect();
  ASSERT_NE(c, nullptr);
  const Matrix sigma = Matrix::Constant(1, 1, 1.0);
  auto data = testutil::SampleLqgExpert(lqg::Spec1D(), 1.0, /*num_episodes=*/5, /*seed=*/4);
  ASSERT_TRUE(data.ok()) << data.status();
  auto up = c->UploadContinuous(*data, {});
  ASSERT_TRUE(up.ok()) << up.status();

  v1::JobSpec js;
  js.set_dataset_id(up->dataset.dataset_id());
  js.mutable_gaussian_linear()->add_sigma(1.0);
  js.mutable_knn()->set_neighbors(3);
  js.mutable_knn()->set_penalize(true);
  // A finite-only option on a continuous dataset is refused naming the field.
  v1::JobSpec bad = js;
  bad.set_unvisited_penalty(-1.0);
  auto refused = c->Submit(bad);
  EXPECT_THAT(refused.status(), StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_NE(std::string(refused.status().message()).find("spec.unvisited_penalty"),
            std::string::npos)
      << refused.status();

  auto job = c->Submit(js);
  ASSERT_TRUE(job.ok()) << job.status();
  const std::vector<v1::JobEvent> events = WatchToEnd(*c, job->job_id());
  ASSERT_FALSE(events.empty());
  ASSERT_EQ(events.back().state(), v1::JOB_STATE_SUCCEEDED) << events.back().message();
  auto result = c->GetResult(job->job_id());
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_TRUE(result->header.has_continuous_model());
  EXPECT_EQ(result->header.continuous_model().values_size(), data->NumSteps());

  ContinuousCrIrlOptions options;
  options.covariance = sigma;
  options.knn.num_neighbors = 3;
  options.knn.penalty.enabled = true;
  auto expected = SolveContinuous(*data, options);
  ASSERT_TRUE(expected.ok()) << expected.status();
  Matrix qs(4, 1), qa(4, 1);
  qs << -4.0, -2.0, 0.5, 3.0;
  qa << 2.0, 1.0, 0.0, -8.0;
  auto remote = c->EvaluateContinuous(job->job_id(), qs, qa);
  ASSERT_TRUE(remote.ok()) << remote.status();
  auto local = expected->model->Evaluate(qs, qa);
  ASSERT_TRUE(local.ok()) << local.status();
  EXPECT_LE((*remote - *local).cwiseAbs().maxCoeff(), 1e-12);
  // Finite queries on a continuous reward: INVALID_ARGUMENT naming the field.
  EXPECT_EQ(c->EvaluateFinite(job->job_id(), {0}, {0}).status().code(),
            absl::StatusCode::kInvalidArgument);
  const Matrix three_states = Matrix::Zero(3, 1);  // 3 states for 4 actions
  auto mismatch = c->EvaluateContinuous(job->job_id(), three_states, qa);
  EXPECT_THAT(mismatch.status(), StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_NE(std::string(mismatch.status().message()).find("query_actions"), std::string::npos)
      << mismatch.status();
}

TEST_F(ServerTest, UnreachableServerIsUnavailable) {
  client::ClientOptions o;
  o.timeout = std::chrono::seconds(5);
  // Port 1 on loopback: nothing listens there.
  auto c = Client::Connect("127.0.0.1:1", o);
  ASSERT_TRUE(c.ok());
  EXPECT_THAT((*c)->GetJob("job-1").status(), StatusIs(absl::StatusCode::kUnavailable));
}

}  // namespace
}  // namespace crirl
