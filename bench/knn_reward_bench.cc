// Times the kNN-extended continuous reward (core/continuous/knn_reward.h): batches of
// 1e5 query pairs against 1e4 and 1e5 support pairs, plain (4.3.3) and
// soft-penalised (5.3.3), plus model construction (kd-tree + P_max).
// Run: build/bench/knn_reward_bench --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include <cstdint>
#include <cstdlib>
#include <random>

#include "core/continuous/knn_reward.h"

namespace crirl {
namespace {

constexpr int64_t kQueries = 100000;

// Uniform on [-4, 4]^cols (the Car on the Hill / LQG scale of thesis 5.3-5.4).
Matrix Uniform(int64_t rows, int64_t cols, uint64_t seed, double half_width = 4.0) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-half_width, half_width);
  Matrix m(rows, cols);
  for (int64_t j = 0; j < cols; ++j)
    for (int64_t i = 0; i < rows; ++i) m(i, j) = u(rng);
  return m;
}

KnnRewardOptions Options(bool penalised) {
  KnnRewardOptions o;  // thesis defaults: k = 2, sigma_S = sigma_A = 4
  // Bandwidths on the data's scale, so neighbourhoods are local.
  o.state_bandwidth = 0.5;
  o.action_bandwidth = 0.5;
  o.penalty.enabled = penalised;
  o.penalty.bandwidth = 0.5;  // k_p = 5, alpha = 0.5
  return o;
}

// Args: support size, penalised (0/1), state_dim, action_dim.
void BM_KnnRewardEvaluate(benchmark::State& state) {
  const int64_t n = state.range(0);
  const bool penalised = state.range(1) != 0;
  const int64_t ds = state.range(2), da = state.range(3);
  auto model = KnnRewardModel::Create(Uniform(n, ds, 1), Uniform(n, da, 2),
                                      Uniform(n, 1, 3, 1.0).col(0), Options(penalised));
  if (!model.ok()) std::abort();
  const Matrix qs = Uniform(kQueries, ds, 4, 4.5), qa = Uniform(kQueries, da, 5, 4.5);
  // The first evaluation builds the trees and P_max (KnnRewardModel::Prepare,
  // knn_reward.h): outside the timing, as Create's own build was.
  if (!model->Evaluate(qs.topRows(1), qa.topRows(1)).ok()) std::abort();
  for (auto _ : state) {
    auto r = model->Evaluate(qs, qa);
    if (!r.ok()) std::abort();
    benchmark::DoNotOptimize(r->data());
  }
  state.SetItemsProcessed(state.iterations() * kQueries);
  state.counters["queries"] = static_cast<double>(kQueries);
  state.counters["support"] = static_cast<double>(n);
}
BENCHMARK(BM_KnnRewardEvaluate)
    ->ArgNames({"support", "penalised", "ds", "da"})
    ->Args({10000, 0, 2, 1})
    ->Args({10000, 1, 2, 1})
    ->Args({100000, 0, 2, 1})
    ->Args({100000, 1, 2, 1})
    ->Args({10000, 1, 2, 2})
    ->Args({100000, 1, 2, 2})
    ->Unit(benchmark::kMillisecond);

// Args: support size, penalised (0/1). ds = 2, da = 1.
void BM_KnnRewardCreate(benchmark::State& state) {
  const int64_t n = state.range(0);
  const bool penalised = state.range(1) != 0;
  const Matrix s = Uniform(n, 2, 1), a = Uniform(n, 1, 2);
  const Vector r = Uniform(n, 1, 3, 1.0).col(0);
  for (auto _ : state) {
    auto model = KnnRewardModel::Create(s, a, r, Options(penalised));
    if (!model.ok()) std::abort();
    benchmark::DoNotOptimize(model->penalty_normalizer());
  }
  state.SetItemsProcessed(state.iterations() * n);
}
BENCHMARK(BM_KnnRewardCreate)
    ->ArgNames({"support", "penalised"})
    ->Args({10000, 0})
    ->Args({10000, 1})
    ->Args({100000, 0})
    ->Args({100000, 1})
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace crirl

BENCHMARK_MAIN();
