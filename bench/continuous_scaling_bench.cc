// Continuous CR-IRL (SolveContinuous, reduced path, tr-proj) on 1D LQG for
// 1e4..1e7 samples (100 per trajectory), per phase, with the process's peak
// RSS. Run one size per process for a meaningful peak (bench/run.sh does):
//   build/bench/continuous_scaling_bench --benchmark_filter='/10000$'
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <map>
#include <string>

#include "core/continuous_crirl.h"
#include "bench/bench_util.h"
#include "core/envs/lqg.h"

namespace crirl {
namespace {

void BM_SolveContinuousLqg(benchmark::State& state) {
  const ContinuousDataset data = bench::SampleLqg1D(static_cast<int32_t>(state.range(0)));
  ContinuousCrIrlOptions o;
  o.covariance = Matrix::Constant(1, 1, 1.0);
  o.max_reduced_samples = int64_t{1} << 30;
  std::map<std::string, double> phases;
  double projector_seconds = 0.0;
  for (auto _ : state) {
    auto r = SolveContinuous(data, o);
    if (!r.ok()) {
      state.SkipWithError(std::string(r.status().message()).c_str());
      return;
    }
    phases = r->summary.seconds;
    if (r->summary.projector.has_value()) projector_seconds = r->summary.projector->seconds;
  }
  state.counters["projector_s"] = projector_seconds;
  state.counters["samples"] = static_cast<double>(data.NumSteps());
  state.counters["peak_rss_MiB"] = bench::PeakRssMiB();
  for (const char* p : {"bc", "occupancy", "eco_q", "eco_r", "hessian", "select", "diagnostics",
                        "extension"})
    state.counters[std::string(p) + "_s"] = phases[p];
}
BENCHMARK(BM_SolveContinuousLqg)
    ->Arg(100)->Arg(300)->Arg(1000)->Arg(3000)->Arg(10000)
    ->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace
}  // namespace crirl

BENCHMARK_MAIN();
