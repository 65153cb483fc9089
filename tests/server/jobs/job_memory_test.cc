// The memory estimate at submit (job_memory.h) against the peak resident
// memory a job really takes, for every continuous policy and state dimension
// the server accepts: each case runs a real job (in-memory SQLite store, one
// worker) in a child process, whose peak RSS (VmHWM, reset just before the
// job) above its RSS before the job is the measured figure. The estimate
// must be an upper bound within 1.5x of it, so that --max-job-memory-mb
// refuses what would not fit and admits what would. Deterministic in
// memory, not in time: no wall-clock bound.
#include "server/jobs/job_memory.h"

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <ostream>
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "gtest/gtest.h"
#include "proto/convert/dataset.h"
#include "server/jobs/job_manager.h"
#include "server/jobs/job_memory.h"
#include "server/jobs/sqlite_job_store.h"
#include "tests/support/expert_data.h"
#include "tests/support/taxi_fixture.h"

namespace crirl::jobs {
namespace {

// "VmRSS" / "VmHWM" of this process, in bytes (-1 if unreadable).
double ProcStatusBytes(const std::string& key) {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(key + ":", 0) == 0) return std::atof(line.c_str() + key.size() + 1) * 1024.0;
  }
  return -1;
}

struct Case {
  std::string name;
  int dim;           // LQG state (and action) dimension
  int32_t episodes;  // of the LQG's horizon each
  v1::JobSpec spec;  // without the dataset id
  bool scalar_action = false;  // the LQG's first action only (RBF needs it)
};

void PrintTo(const Case& c, std::ostream* os) { *os << c.name; }

struct Measured {
  double estimate_bytes = 0;
  double peak_bytes = -1;  // above the RSS before the job
  std::string error;
};

// Runs the case's job in this process; what it measured.
Measured RunHere(const Case& c) {
  Measured m;
  lqg::LqgSpec lqg = testutil::LqgSpecOfDim(c.dim);
  if (c.scalar_action) {
    lqg.B = Matrix(lqg.B.leftCols(1));
    lqg.R = Matrix(lqg.R.topLeftCorner(1, 1));
  }
  auto data = testutil::SampleLqgExpert(lqg, 1.0, c.episodes, 7);
  if (!data.ok()) return {0, -1, std::string(data.status().message())};
  auto header = convert::ToContinuousHeader(*data, {});
  if (!header.ok()) return {0, -1, std::string(header.status().message())};
  v1::StepChunk chunk;
  convert::ContinuousStepSource source(*data);
  while (source.Next(chunk.add_continuous_steps())) {
  }
  chunk.mutable_continuous_steps()->RemoveLast();
  testutil::BuiltDataset built = testutil::BuildContent(*header, {chunk});
  chunk.Clear();
  *data = ContinuousDataset();
  auto store = SqliteJobStore::Open(":memory:");
  if (!store.ok()) return {0, -1, std::string(store.status().message())};
  if (auto put = (*store)->PutDataset(built.info, built.content); !put.ok()) {
    return {0, -1, std::string(put.status().message())};
  }
  v1::JobSpec spec = c.spec;
  spec.set_dataset_id(built.info.dataset_id());
  JobManagerOptions options;
  m.estimate_bytes = EstimateJobMemory(built.info, spec, options.bootstrap_threads).total_bytes;
  built = testutil::BuiltDataset();
  options.workers = 1;
  options.max_job_memory_bytes = int64_t{64} << 30;
  auto manager = JobManager::Start(store->get(), options);
  if (!manager.ok()) return {0, -1, std::string(manager.status().message())};
  const double before = ProcStatusBytes("VmRSS");
  {
    std::ofstream reset("/proc/self/clear_refs");
    reset << "5";  // resets VmHWM to the current RSS
  }
  auto job = (*manager)->Submit(Scope::All(), spec, "");
  if (!job.ok()) return {0, -1, std::string(job.status().message())};
  const absl::Status watched = (*manager)->Watch(
      Scope::All(), job->job_id(), 0, [](const v1::JobEvent&) { return true; },
      [] { return false; });
  auto done = (*manager)->Get(Scope::All(), job->job_id());
  if (!watched.ok() || !done.ok() || done->state() != v1::JOB_STATE_SUCCEEDED) {
    return {0, -1, absl::StrCat("job did not succeed: ", done.ok() ? done->DebugString() : "")};
  }
  m.peak_bytes = ProcStatusBytes("VmHWM") - before;
  return m;
}

// Runs the case in a child process (a fresh peak of its own).
Measured RunInChild(const Case& c) {
  int fds[2];
  if (pipe(fds) != 0) return {0, -1, "pipe failed"};
  const pid_t pid = fork();
  if (pid == 0) {
    close(fds[0]);
    const Measured m = RunHere(c);
    const std::string out = absl::StrCat(m.estimate_bytes, " ", m.peak_bytes, " ", m.error);
    (void)!write(fds[1], out.data(), out.size());
    close(fds[1]);
    _exit(0);
  }
  close(fds[1]);
  std::string out;
  char buf[512];
  ssize_t n;
  while ((n = read(fds[0], buf, sizeof(buf))) > 0) out.append(buf, static_cast<size_t>(n));
  close(fds[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  Measured m;
  char error[400] = {0};
  if (std::sscanf(out.c_str(), "%lf %lf %399[^\n]", &m.estimate_bytes, &m.peak_bytes, error) < 2) {
    return {0, -1, "child wrote: " + out};
  }
  m.error = error;
  return m;
}

v1::JobSpec Linear(bool diagonal = false) {
  v1::JobSpec spec;
  spec.mutable_gaussian_linear()->set_diagonal(diagonal);
  return spec;
}

v1::JobSpec Rbf(int32_t centres_per_dim) {
  v1::JobSpec spec;
  spec.mutable_gaussian_rbf()->set_centres_per_dim(centres_per_dim);
  return spec;
}

// The spec with an episode bootstrap of `replicates` (run on the manager's
// default bootstrap_threads, 2).
v1::JobSpec Bootstrap(v1::JobSpec spec, int32_t replicates) {
  spec.set_bootstrap_replicates(replicates);
  return spec;
}

class JobMemoryMeasured : public ::testing::TestWithParam<Case> {};

TEST_P(JobMemoryMeasured, EstimateBoundsThePeakWithinOneAndAHalfTimes) {
  const Case& c = GetParam();
  const Measured m = RunInChild(c);
  ASSERT_TRUE(m.error.empty()) << m.error;
  ASSERT_GT(m.peak_bytes, 0);
  const double mib = 1 << 20;
  const double ratio = m.estimate_bytes / m.peak_bytes;
  std::printf("%s: estimate %.1f MiB, measured peak +%.1f MiB, ratio %.2f\n", c.name.c_str(),
              m.estimate_bytes / mib, m.peak_bytes / mib, ratio);
  EXPECT_GE(ratio, 1.0) << "the estimate undercounts";
  EXPECT_LE(ratio, 1.5) << "the estimate overcounts";
}

// 1e5 samples each (the LQG horizons are 100 steps in 1D and 2D), except
// the RBF cases, whose n x k feature matrices dominate at fewer.
INSTANTIATE_TEST_SUITE_P(
    EveryPolicyAndDimension, JobMemoryMeasured,
    ::testing::Values(Case{"Linear1D", 1, 1000, Linear()}, Case{"Linear2D", 2, 1000, Linear()},
                      Case{"LinearDiagonal2D", 2, 1000, Linear(true)},
                      Case{"Linear2DScalarAction", 2, 1000, Linear(), true},
                      Case{"Rbf1D", 1, 1000, Rbf(5)}, Case{"Rbf2D", 2, 1000, Rbf(5), true},
                      Case{"Linear1DBootstrap", 1, 1000, Bootstrap(Linear(), 4)}),
    [](const ::testing::TestParamInfo<Case>& info) { return info.param.name; });

}  // namespace
}  // namespace crirl::jobs
