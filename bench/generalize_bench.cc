// The cost of the generalize options and of the held-out diagnostic
// (core/steps/generalization.h) on 1D LQG (sigma^2 = 1, 100 samples per
// trajectory), against Alg. 4.1 without the diagnostic (method none,
// folds 0 = the solve before issue 23). Args: method index (0 none,
// 1 q-basis, 2 reward-basis, 3 scaled-knn, 4 q-basis-scaled,
// 5 reward-basis-scaled), held-out folds, trajectories.
//   build/bench/generalize_bench --benchmark_filter='/1000$'
#include <benchmark/benchmark.h>

#include <string>

#include "bench/bench_util.h"
#include "core/continuous/continuous_crirl.h"
#include "core/steps/generalization.h"

namespace crirl {
namespace {

constexpr Generalization kMethods[] = {
    Generalization::kNone,         Generalization::kQBasis,
    Generalization::kRewardBasis,  Generalization::kScaledExtension,
    Generalization::kQBasisScaled, Generalization::kRewardBasisScaled};

void BM_SolveContinuousGeneralize(benchmark::State& state) {
  const Generalization method = kMethods[state.range(0)];
  const ContinuousDataset data = bench::SampleLqg1D(static_cast<int32_t>(state.range(2)));
  ContinuousCrIrlOptions o;
  o.covariance = Matrix::Constant(1, 1, 1.0);
  o.knn.penalty.enabled = true;
  o.generalize.method = method;
  o.holdout.folds = static_cast<int32_t>(state.range(1));
  double total = 0.0, holdout = 0.0;
  for (auto _ : state) {
    auto r = SolveContinuous(data, o);
    if (!bench::OkOrSkip(state, r.status())) return;
    total = r->summary.seconds.at("total");
    holdout = r->summary.seconds.count("holdout") ? r->summary.seconds.at("holdout") : 0.0;
  }
  state.SetLabel(std::string(GeneralizationName(method)));
  state.counters["samples"] = static_cast<double>(data.NumSteps());
  state.counters["total_s"] = total;
  state.counters["holdout_s"] = holdout;
  state.counters["peak_rss_MiB"] = bench::PeakRssMiB();
}
BENCHMARK(BM_SolveContinuousGeneralize)
    ->ArgsProduct({{0, 1, 2, 3, 4, 5}, {0, 2}, {100, 1000}})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);

}  // namespace
}  // namespace crirl

BENCHMARK_MAIN();
