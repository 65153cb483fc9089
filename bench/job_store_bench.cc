// The store's cost per job, SQLite against PostgreSQL: one job's whole life
// as the JobManager drives it (CreateJob, ClaimJob, six fenced progress
// updates as for the six CR-IRL phases, one lease renewal, the fenced
// SUCCEEDED write with a Taxi-sized result of 501 x 6 rewards, GetJob,
// ListEvents and GetResult as a client does), on a file database (SQLite,
// WAL + synchronous=FULL) or the PostgreSQL of CRIRL_BENCH_PG_DSN (skipped
// when unset). bench/replicas_throughput.sh prints a DSN-ready server.
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>

#include <benchmark/benchmark.h>
#include <unistd.h>

#include "absl/strings/str_cat.h"
#include "absl/time/time.h"
#include "server/jobs/pg_job_store.h"
#include "server/jobs/sqlite_job_store.h"

namespace crirl::jobs {
namespace {

v1::store::StoredResult TaxiSizedResult(const std::string& job_id) {
  v1::store::StoredResult result;
  result.mutable_header()->set_job_id(job_id);
  result.mutable_header()->set_num_states(501);
  result.mutable_header()->set_num_actions(6);
  for (int s = 0; s < 501; ++s) {
    v1::FeatureRow* row = result.add_table();
    for (int a = 0; a < 6; ++a) row->add_values(0.001 * s - 0.1 * a);
  }
  return result;
}

void JobLifecycle(benchmark::State& state, JobStore* store) {
  static int64_t n = 0;  // ids stay unique across the runs google-benchmark makes
  const std::string prefix = absl::StrCat("job-", getpid(), "-");
  for (auto _ : state) {
    const std::string id = absl::StrCat(prefix, n++);
    v1::Job job;
    job.set_job_id(id);
    job.mutable_spec()->set_dataset_id("sha256:bench");
    job.set_state(v1::JOB_STATE_QUEUED);
    if (!store->CreateJob(job, "queued").ok()) state.SkipWithError("CreateJob");
    auto claimed = store->ClaimJob("bench", absl::Seconds(30), "started");
    if (!claimed.ok() || !claimed->has_value()) {
      state.SkipWithError("ClaimJob");
      break;
    }
    const Lease lease = (*claimed)->lease;
    for (const char* phase : {"bc", "occupancy", "eco_q", "eco_r", "select", "complete"}) {
      JobUpdate progress;
      progress.mutate = [phase](v1::Job* j, std::string*) {
        j->set_phase(phase);
        return true;
      };
      progress.message = phase;
      progress.fence = Fence::kLeaseHeld;
      progress.lease_token = lease.token;
      if (!store->UpdateJob(lease.job_id, progress).ok()) state.SkipWithError("progress");
    }
    if (!store->RenewLease(lease, absl::Seconds(30)).ok()) state.SkipWithError("RenewLease");
    const v1::store::StoredResult result = TaxiSizedResult(lease.job_id);
    JobUpdate done;
    done.mutate = [](v1::Job* j, std::string*) {
      j->set_state(v1::JOB_STATE_SUCCEEDED);
      return true;
    };
    done.message = "succeeded";
    done.result = &result;
    done.fence = Fence::kLeaseHeld;
    done.lease_token = lease.token;
    if (!store->UpdateJob(lease.job_id, done).ok()) state.SkipWithError("done");
    benchmark::DoNotOptimize(store->GetJob(lease.job_id));
    benchmark::DoNotOptimize(store->ListEvents(lease.job_id, 0));
    benchmark::DoNotOptimize(store->GetResult(lease.job_id));
  }
}

void BM_JobLifecycleSqlite(benchmark::State& state) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / absl::StrCat("crirl_store_bench_", getpid());
  std::filesystem::create_directories(dir);
  {
    auto store = SqliteJobStore::Open((dir / "bench.db").string());
    if (!store.ok()) {
      state.SkipWithError("cannot open SQLite");
    } else {
      JobLifecycle(state, store->get());
    }
  }
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_JobLifecycleSqlite)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_JobLifecyclePostgres(benchmark::State& state) {
  const char* dsn = std::getenv("CRIRL_BENCH_PG_DSN");
  if (dsn == nullptr || *dsn == '\0') {
    state.SkipWithError("CRIRL_BENCH_PG_DSN not set");
    return;
  }
  PgJobStoreOptions options;
  options.dsn = dsn;
  auto store = PgJobStore::Open(options);
  if (!store.ok()) {
    state.SkipWithError("cannot open PostgreSQL");
    return;
  }
  JobLifecycle(state, store->get());
}
BENCHMARK(BM_JobLifecyclePostgres)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace crirl::jobs

BENCHMARK_MAIN();
