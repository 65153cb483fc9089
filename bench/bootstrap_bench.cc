// The cost of bootstrap intervals (issue 25) against the plain solve:
// Taxi-100 (eps 0.1, the thesis's 40 features) and 1D LQG with 1e4 samples
// (100 episodes), 100 replicates on 1 and 2 threads. Figures in
// docs/benchmarks.md ("Bootstrap intervals").
// Run: build/bench/bootstrap_bench --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include <Eigen/QR>

#include <cstdlib>
#include <functional>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "bench/bench_util.h"
#include "core/base/thread_executor.h"
#include "core/continuous/continuous_crirl.h"
#include "core/crirl.h"
#include "core/envs/taxi.h"
#include "core/linalg/pivoted_qr.h"
#include "core/steps/behavioral_cloning.h"

namespace crirl {
namespace {

const FiniteDataset& Taxi100() {
  static const FiniteDataset* data = new FiniteDataset(bench::SampleTaxi(100, 1));
  return *data;
}
const Matrix& TaxiFeatures() {
  static const Matrix* f = new Matrix(taxi::Features());
  return *f;
}
const ContinuousDataset& Lqg1e4() {
  static const ContinuousDataset* data = new ContinuousDataset(bench::SampleLqg1D(100));
  return *data;
}

// A job's progress callback (the server always passes one; with it the
// solvers run their uninterruptible library calls on threads of their own).
bool KeepGoing(const Progress&) { return true; }

// state.range(0) replicates (0 = the plain solve), state.range(1) threads,
// state.range(2) = 1: with a progress callback, as in a job.
void BM_TaxiBootstrap(benchmark::State& state) {
  CrIrlOptions o;
  o.eps = 0.1;
  o.completion.absorbing_state = taxi::kAbsorbingState;
  o.bootstrap.replicates = static_cast<int32_t>(state.range(0));
  o.bootstrap.seed = 1;
  o.bootstrap.executor = ThreadExecutor(static_cast<int32_t>(state.range(1)));
  double stable = 0.0;
  Taxi100();  // the expert and its episodes outside the timing
  TaxiFeatures();
  for (auto _ : state) {
    auto r = SolveFinite(Taxi100(), &TaxiFeatures(), o,
                         state.range(2) == 1 ? ProgressCallback(KeepGoing) : ProgressCallback());
    if (!r.ok()) std::abort();
    if (r->bootstrap.has_value()) stable = r->bootstrap->stable_sign_fraction;
    benchmark::DoNotOptimize(r->reward.data());
  }
  state.counters["stable_sign"] = stable;
}
BENCHMARK(BM_TaxiBootstrap)
    ->Args({0, 1, 0})
    ->Args({0, 1, 1})
    ->Args({100, 1, 0})
    ->Args({100, 1, 1})
    ->Args({100, 2, 0})
    ->Args({100, 2, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MeasureProcessCPUTime()
    ->Iterations(3);

// What the warm start of behavioural cloning buys a replicate: one
// resample (replicate 0 of seed 1) solved from theta = 0 (range(0) = 0) or
// from the full data's theta (1). Counters: BC's Newton and CG iterations
// and the milliseconds of every phase (the plain solve's phases: the
// replicates themselves skip diagnostics and completion and take ECO-Q's
// range from a pivoted QR, core/crirl.cc).
void BM_TaxiReplicateWarmStart(benchmark::State& state) {
  CrIrlOptions o;
  o.eps = 0.1;
  o.completion.absorbing_state = taxi::kAbsorbingState;
  FiniteDataset resample = Taxi100();
  resample.episodes.clear();
  for (int32_t e : ResampleEpisodes(1, 0, static_cast<int32_t>(Taxi100().episodes.size()))) {
    resample.episodes.push_back(Taxi100().episodes[e]);
  }
  if (state.range(0) == 1) {
    auto full = SolveFinite(Taxi100(), &TaxiFeatures(), o);
    if (!full.ok()) std::abort();
    o.bc.initial_theta = full->theta;
  }
  double iterations = 0, cg_iterations = 0;
  std::map<std::string, double> seconds;
  for (auto _ : state) {
    auto r = SolveFinite(resample, &TaxiFeatures(), o);
    if (!r.ok()) std::abort();
    iterations = r->summary.bc->iterations;
    cg_iterations = static_cast<double>(r->summary.bc->cg_iterations);
    for (const auto& [phase, s] : r->summary.seconds) seconds[phase] += s;
  }
  state.counters["bc_iterations"] = iterations;
  state.counters["cg_iterations"] = cg_iterations;
  // Mean wall milliseconds per phase: where a solve of one resample goes.
  for (const auto& [phase, s] : seconds) {
    state.counters[phase + "_ms"] = 1e3 * s / static_cast<double>(state.iterations());
  }
}
BENCHMARK(BM_TaxiReplicateWarmStart)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(5);

// Behavioural cloning alone on that resample from the full data's theta
// (a replicate's BC: Newton-CG, core/steps/behavioral_cloning.h).
void BM_TaxiReplicateBc(benchmark::State& state) {
  CrIrlOptions o;
  o.eps = 0.1;
  o.completion.absorbing_state = taxi::kAbsorbingState;
  auto full = SolveFinite(Taxi100(), &TaxiFeatures(), o);
  if (!full.ok()) std::abort();
  FiniteDataset resample = Taxi100();
  resample.episodes.clear();
  for (int32_t e : ResampleEpisodes(1, 0, static_cast<int32_t>(Taxi100().episodes.size()))) {
    resample.episodes.push_back(Taxi100().episodes[e]);
  }
  auto policy = BoltzmannPolicy::Create(TaxiFeatures(), taxi::kNumActions, o.eps);
  if (!policy.ok()) std::abort();
  const std::vector<WeightedPair> samples = SamplesFromDataset(resample);
  BcOptions bc;
  bc.initial_theta = full->theta;
  for (auto _ : state) {
    auto fit = FitBoltzmann(*policy, samples, bc);
    if (!fit.ok()) std::abort();
    benchmark::DoNotOptimize(fit->theta.data());
  }
}
BENCHMARK(BM_TaxiReplicateBc)->Unit(benchmark::kMillisecond);

void BM_Lqg1DBootstrap(benchmark::State& state) {
  ContinuousCrIrlOptions o;
  o.covariance = Matrix::Constant(1, 1, 1.0);
  o.bootstrap.replicates = static_cast<int32_t>(state.range(0));
  o.bootstrap.seed = 1;
  o.bootstrap.executor = ThreadExecutor(static_cast<int32_t>(state.range(1)));
  Lqg1e4();
  for (auto _ : state) {
    auto r = SolveContinuous(Lqg1e4(), o,
                             state.range(2) == 1 ? ProgressCallback(KeepGoing) : ProgressCallback());
    if (!r.ok()) std::abort();
    benchmark::DoNotOptimize(r->reward.data());
  }
}
BENCHMARK(BM_Lqg1DBootstrap)
    ->Args({0, 1, 0})
    ->Args({0, 1, 1})
    ->Args({100, 1, 0})
    ->Args({100, 1, 1})
    ->Args({100, 2, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(3);

// The replicates' two pivoted QRs on their Taxi-100 sizes: ECO-Q's
// 327 x 195 D G (H (x) I) of rank ~183 and the projector's 327 x 186
// complement generators (full rank), as seeded random products of that
// rank. range(3) = 0: Eigen's unblocked ColPivHouseholderQR; b > 0:
// BlockedPivotedQr with blocks of b columns (core/linalg/pivoted_qr.h).
void BM_PivotedQr(benchmark::State& state) {
  const Eigen::Index rows = state.range(0), cols = state.range(1), rank = state.range(2);
  std::mt19937_64 rng(7);
  std::normal_distribution<double> normal;
  Matrix x(rows, rank), y(rank, cols);
  for (double& v : x.reshaped()) v = normal(rng);
  for (double& v : y.reshaped()) v = normal(rng);
  const Matrix a = x * y;
  for (auto _ : state) {
    if (state.range(3) == 0) {
      Eigen::ColPivHouseholderQR<Matrix> qr(a);
      benchmark::DoNotOptimize(qr.matrixQR().data());
    } else {
      PivotedQr qr = BlockedPivotedQr(a, state.range(3));
      benchmark::DoNotOptimize(qr.packed.data());
    }
  }
}
BENCHMARK(BM_PivotedQr)
    ->ArgsProduct({{327}, {195}, {183}, {0, 1, 8, 16, 32, 64}})
    ->ArgsProduct({{327}, {186}, {186}, {0, 32}})
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace crirl

BENCHMARK_MAIN();
