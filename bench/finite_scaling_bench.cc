// Finite CR-IRL (SolveFinite, tr-proj, Taxi eps-Boltzmann expert, eps 0.1)
// for a growing number of episodes, tr-heu on Taxi-100 (Lanczos and dense
// extreme eigenvalues), and the Hessian estimator alone against
// the per-episode reference it replaced (docs/benchmarks.md, issue 13).
// Run: build/bench/finite_scaling_bench --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <map>
#include <memory>
#include <string>
#include <utility>

#include "bench/bench_util.h"
#include "bench/core_headers.h"

namespace crirl {
namespace {

const FiniteDataset& Data(int episodes) {
  static auto* cache = new std::map<int, std::unique_ptr<FiniteDataset>>();
  if (auto it = cache->find(episodes); it != cache->end()) return *it->second;
  return *cache->emplace(episodes, std::make_unique<FiniteDataset>(bench::SampleTaxi(episodes, 1)))
              .first->second;
}

// One SolveFinite into `*summary`; false after SkipWithError(its error).
bool SolveOrSkip(benchmark::State& state, const FiniteDataset& data, const Matrix& features,
                 const CrIrlOptions& options, CrIrlSummary* summary) {
  auto r = SolveFinite(data, &features, options);
  if (!bench::OkOrSkip(state, r.status())) return false;
  *summary = std::move(r->summary);
  return true;
}

// Whole solve, tr-proj (default), as `crirl solve` runs it.
void BM_SolveFiniteTaxi(benchmark::State& state) {
  const FiniteDataset& data = Data(static_cast<int>(state.range(0)));
  const Matrix features = taxi::Features();
  CrIrlOptions o;
  o.eps = 0.1;
  CrIrlSummary summary;
  for (auto _ : state) {
    if (!SolveOrSkip(state, data, features, o, &summary)) return;
  }
  std::map<std::string, double> phases = summary.seconds;
  state.counters["steps"] = static_cast<double>(data.NumSteps());
  state.counters["peak_rss_MiB"] = bench::PeakRssMiB();
  for (const char* p : {"bc", "occupancy", "eco_q", "eco_r", "hessian", "select", "diagnostics"})
    state.counters[std::string(p) + "_s"] = phases[p];
}
BENCHMARK(BM_SolveFiniteTaxi)
    ->Arg(10)->Arg(100)->Arg(1000)->Arg(5000)->Arg(20000)
    ->Unit(benchmark::kMillisecond)->Iterations(1);

// tr-heu (default definiteness ratio 0.1) on Taxi-100: the dense path with
// lambda_min, lambda_max of one Hessian per ECO-R basis vector (Lanczos on
// matrix-free products by default; the baseline: full eigendecompositions).
void TaxiHeuristic(benchmark::State& state, bool dense_eigen) {
  const FiniteDataset& data = Data(static_cast<int>(state.range(0)));
  const Matrix features = taxi::Features();
  CrIrlOptions o;
  o.eps = 0.1;
  o.selection.criterion = Criterion::kTraceHeuristic;
#ifndef CRIRL_BASELINE
  if (dense_eigen) o.selection.eigen_solver = ExtremeEigenvalueSolver::kDense;
#endif
  CrIrlSummary summary;
  for (auto _ : state) {
    if (!SolveOrSkip(state, data, features, o, &summary)) return;
  }
  std::map<std::string, double> phases = summary.seconds;
  state.counters["eco_r_dim"] = summary.selection.num_features;
  double products = 0.0;
#ifndef CRIRL_BASELINE
  products = static_cast<double>(summary.selection.lanczos_products);
#endif
  state.counters["lanczos_products"] = products;
  for (const char* p : {"eco_q", "eco_r", "hessian", "select", "diagnostics"})
    state.counters[std::string(p) + "_s"] = phases[p];
}
void BM_SolveFiniteTaxiHeuristic(benchmark::State& state) { TaxiHeuristic(state, false); }
BENCHMARK(BM_SolveFiniteTaxiHeuristic)->Arg(100)->Unit(benchmark::kMillisecond)->Iterations(3);
#ifndef CRIRL_BASELINE
// The same with the dense reference eigensolver (SelectionOptions::eigen_solver).
void BM_SolveFiniteTaxiHeuristicDenseEigen(benchmark::State& state) {
  TaxiHeuristic(state, true);
}
BENCHMARK(BM_SolveFiniteTaxiHeuristicDenseEigen)
    ->Arg(100)->Unit(benchmark::kMillisecond)->Iterations(3);
#endif  // CRIRL_BASELINE

#ifndef CRIRL_BASELINE  // HessianConstruction exists only in the new version
// Hessian estimator + one Hessian (the diagnostics'): structured (arg 1) vs
// the per-episode reference (arg 0, no cache: as SolveFinite ran it before).
void BM_HessianEstimatorTaxi(benchmark::State& state) {
  const FiniteDataset& data = Data(static_cast<int>(state.range(0)));
  const bool structured = state.range(1) == 1;
  const Matrix features = taxi::Features();
  auto expert = MakeExpertPolicy(data, &features, 0.1, std::nullopt, BcOptions{}, {});
  if (!expert.ok()) std::abort();
  const VisitedPairs pairs = VisitedPairs::FromDataset(data);
  const ScoreMatrix scores = ComputeScores(expert->policy, expert->theta, pairs);
  const Vector psi = Vector::Ones(pairs.size());
  for (auto _ : state) {
    auto h = HessianEstimator::Create(expert->policy, pairs, data, scores, 0, {},
                                      structured ? HessianConstruction::kStructured
                                                 : HessianConstruction::kPerEpisode);
    if (!h.ok()) std::abort();
    benchmark::DoNotOptimize(h->Hessian(psi));
  }
  state.counters["steps"] = static_cast<double>(data.NumSteps());
}
BENCHMARK(BM_HessianEstimatorTaxi)
    ->Args({1000, 0})->Args({1000, 1})->Args({5000, 0})->Args({5000, 1})
    ->Unit(benchmark::kMillisecond)->Iterations(1);
#endif  // CRIRL_BASELINE

}  // namespace
}  // namespace crirl

BENCHMARK_MAIN();
