// Continuous CR-IRL on 1D LQG (thesis 5.3, Table 5.1), per phase, for a
// growing number of expert trajectories (100 samples each).
// Run: build/bench/continuous_crirl_bench --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <map>

#include "bench/bench_util.h"
#include "core/continuous/continuous_crirl.h"
#include "core/envs/lqg.h"

namespace crirl {
namespace {

const ContinuousDataset& Data(int episodes) {
  static std::map<int, ContinuousDataset>* cache = new std::map<int, ContinuousDataset>();
  auto it = cache->find(episodes);
  if (it != cache->end()) return it->second;
  return cache->emplace(episodes, bench::SampleLqg1D(episodes)).first->second;
}

void BM_SolveContinuousLqg1D(benchmark::State& state) {
  const ContinuousDataset& data = Data(static_cast<int>(state.range(0)));
  ContinuousCrIrlOptions o;
  o.covariance = Matrix::Constant(1, 1, 1.0);
  std::map<std::string, double> phases;
  for (auto _ : state) {
    auto r = SolveContinuous(data, o);
    if (!bench::OkOrSkip(state, r.status())) return;
    phases = r->summary.seconds;
  }
  state.counters["samples"] = static_cast<double>(data.NumSteps());
  for (const char* p : {"eco_q", "eco_r", "hessian", "select", "extension"})
    state.counters[std::string(p) + "_s"] = phases[p];
}

BENCHMARK(BM_SolveContinuousLqg1D)
    ->Arg(5)->Arg(10)->Arg(20)->Arg(40)
    ->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace
}  // namespace crirl

BENCHMARK_MAIN();
