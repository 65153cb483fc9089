// Continuous CR-IRL (SolveContinuous, reduced path, tr-proj) on 1D LQG for
// 1e4..1e7 samples (100 per trajectory), per phase, with the process's peak
// RSS. Run one size per process for a meaningful peak (bench/run.sh does):
//   build/bench/continuous_scaling_bench --benchmark_filter='/10000$'
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <map>
#include <string>

#include "bench/bench_util.h"
#include "bench/core_headers.h"

namespace crirl {
namespace {

void BM_SolveContinuousLqg(benchmark::State& state) {
  const ContinuousDataset data = bench::SampleLqg1D(static_cast<int32_t>(state.range(0)));
  ContinuousCrIrlOptions o;
  o.covariance = Matrix::Constant(1, 1, 1.0);
  o.max_reduced_samples = int64_t{1} << 30;
  std::map<std::string, double> phases;
  double projector_seconds = 0.0;
  EcoRProjectorSummary projector;
  Vector reward;
  for (auto _ : state) {
    auto r = SolveContinuous(data, o);
    if (!bench::OkOrSkip(state, r.status())) return;
    phases = r->summary.seconds;
    if (r->summary.projector.has_value()) {
      projector_seconds = r->summary.projector->seconds;
      projector = *r->summary.projector;
    }
    reward = r->reward;
  }
  state.counters["projector_s"] = projector_seconds;
  state.counters["samples"] = static_cast<double>(data.NumSteps());
  state.counters["peak_rss_MiB"] = bench::PeakRssMiB();
  // The projector's structure and the result, to compare versions: the
  // reward is unit-norm, so its first entries and its sum identify it.
  state.counters["transient"] = projector.num_transient_pairs;
  state.counters["closed"] = projector.num_closed_classes;
  state.counters["dim"] = projector.dimension;
  state.counters["residual"] = projector.solve_residual;
  if (reward.size() > 0) {
    state.counters["reward_sum"] = reward.sum();
    state.counters["reward_0"] = reward(0);
  }
  for (const char* p : {"bc", "occupancy", "eco_q", "eco_r", "hessian", "select", "diagnostics",
                        "extension"})
    state.counters[std::string(p) + "_s"] = phases[p];
}
BENCHMARK(BM_SolveContinuousLqg)
    ->Arg(100)->Arg(300)->Arg(1000)->Arg(3000)->Arg(10000)->Arg(30000)->Arg(100000)
    ->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace
}  // namespace crirl

BENCHMARK_MAIN();
