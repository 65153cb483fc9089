// Times each CR-IRL phase on Taxi with 100 expert episodes (thesis 5.2).
// Run: build/bench/crirl_taxi_bench --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include <cstdlib>

#include "core/crirl.h"
#include "core/envs/taxi.h"
#include "core/envs/taxi_expert.h"
#include "core/steps/behavioral_cloning.h"
#include "core/steps/eco_q.h"
#include "core/steps/eco_r.h"
#include "core/steps/policy_hessian.h"
#include "core/steps/reward_selection.h"

namespace crirl {
namespace {

struct Fixture {
  taxi::Expert expert;
  FiniteDataset data;
};

const Fixture& GetFixture(double eps) {
  static Fixture* fixtures[2] = {nullptr, nullptr};
  const int i = eps > 0 ? 1 : 0;
  if (fixtures[i] == nullptr) {
    taxi::ExpertOptions eo;
    eo.eps = eps;
    auto ex = taxi::MakeExpert(eo);
    if (!ex.ok()) std::abort();
    SamplingOptions so;
    so.num_episodes = 100;
    so.seed = 1;
    auto data = SampleEpisodes(ex->mdp, ex->policy, so);
    if (!data.ok()) std::abort();
    fixtures[i] = new Fixture{std::move(*ex), std::move(*data)};
  }
  return *fixtures[i];
}

struct Prepared {
  BoltzmannPolicy policy;
  Vector theta;
  VisitedPairs pairs;
  Matrix pi;
  Vector delta;
  ScoreMatrix scores;
};

Prepared Prepare(const Fixture& f, double eps) {
  auto policy = BoltzmannPolicy::Create(f.expert.features, taxi::kNumActions, eps);
  auto bc = FitBoltzmann(*policy, SamplesFromDataset(f.data));
  VisitedPairs pairs = VisitedPairs::FromDataset(f.data);
  Matrix pi = policy->ProbabilityTable(bc->theta);
  Vector delta = EstimateOccupancy(pairs, f.data, OccupancyEstimator::kStateTimesPolicy, pi);
  ScoreMatrix scores = ComputeScores(*policy, bc->theta, pairs);
  return {*policy, bc->theta, std::move(pairs), std::move(pi), std::move(delta), std::move(scores)};
}

void BM_BehavioralCloning(benchmark::State& state) {
  const double eps = state.range(0) / 10.0;
  const Fixture& f = GetFixture(eps);
  auto policy = BoltzmannPolicy::Create(f.expert.features, taxi::kNumActions, eps);
  const auto samples = SamplesFromDataset(f.data);
  for (auto _ : state) benchmark::DoNotOptimize(FitBoltzmann(*policy, samples));
}

void BM_EcoQ(benchmark::State& state) {
  const double eps = state.range(0) / 10.0;
  const Prepared p = Prepare(GetFixture(eps), eps);
  for (auto _ : state) benchmark::DoNotOptimize(ComputeEcoQ(p.scores.scores, p.delta, 0));
  state.counters["pairs"] = p.pairs.size();
}

void BM_EcoR(benchmark::State& state) {
  const double eps = state.range(0) / 10.0;
  const Fixture& f = GetFixture(eps);
  const Prepared p = Prepare(f, eps);
  auto q = ComputeEcoQ(p.scores.scores, p.delta, 0);
  for (auto _ : state) {
    const SparseMatrix op = ModelFreeShapingOperator(p.pairs, p.pi);
    benchmark::DoNotOptimize(ComputeEcoR(op, q->phi));
  }
  state.counters["eco_q_dim"] = q->summary.dimension;
}

void BM_Hessian(benchmark::State& state) {
  const double eps = state.range(0) / 10.0;
  const Fixture& f = GetFixture(eps);
  const Prepared p = Prepare(f, eps);
  for (auto _ : state)
    benchmark::DoNotOptimize(
        HessianEstimator::Create(p.policy, p.pairs, f.data, p.scores, int64_t{1} << 27, {}));
}

void SelectBench(benchmark::State& state, Criterion criterion,
                 ExtremeEigenvalueSolver eigen_solver = ExtremeEigenvalueSolver::kLanczos) {
  const double eps = state.range(0) / 10.0;
  const Fixture& f = GetFixture(eps);
  const Prepared p = Prepare(f, eps);
  auto q = ComputeEcoQ(p.scores.scores, p.delta, 0);
  auto r = ComputeEcoR(ModelFreeShapingOperator(p.pairs, p.pi), q->phi);
  auto h = HessianEstimator::Create(p.policy, p.pairs, f.data, p.scores, int64_t{1} << 27, {});
  SelectionOptions so;
  so.criterion = criterion;
  so.eigen_solver = eigen_solver;
  for (auto _ : state) benchmark::DoNotOptimize(SelectReward(r->psi, *h, so));
  state.counters["eco_r_dim"] = r->summary.dimension;
}
void BM_SelectTrProj(benchmark::State& state) { SelectBench(state, Criterion::kTraceProjection); }
// tr-heu: Lanczos on matrix-free Hessian products (default) and the dense
// reference (every Hessian formed from the cached M_e and eigendecomposed).
void BM_SelectTrHeu(benchmark::State& state) { SelectBench(state, Criterion::kTraceHeuristic); }
void BM_SelectTrHeuDenseEigen(benchmark::State& state) {
  SelectBench(state, Criterion::kTraceHeuristic, ExtremeEigenvalueSolver::kDense);
}

void BM_SolveFiniteEndToEnd(benchmark::State& state) {
  const double eps = state.range(0) / 10.0;
  const Fixture& f = GetFixture(eps);
  CrIrlOptions o;
  o.eps = eps;
  o.completion.absorbing_state = taxi::kAbsorbingState;
  for (auto _ : state) benchmark::DoNotOptimize(SolveFinite(f.data, &f.expert.features, o));
}

// Argument: 10 * eps.
BENCHMARK(BM_BehavioralCloning)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_EcoQ)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_EcoR)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Hessian)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SelectTrProj)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SelectTrHeu)->Arg(1)->Unit(benchmark::kMillisecond)->Iterations(2);
BENCHMARK(BM_SelectTrHeuDenseEigen)->Arg(1)->Unit(benchmark::kMillisecond)->Iterations(2);
BENCHMARK(BM_SolveFiniteEndToEnd)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace crirl

BENCHMARK_MAIN();
