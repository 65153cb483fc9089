// How promptly a running job can stop (issue 14, "cancel within 1 s"): the
// longest stretch between two calls of the progress callback, which is where
// a job polls its cancel, for the job kinds of deploy/measure-safety.sh run
// in-process: continuous tr-proj on 1e6 1D LQG samples, and Taxi with 8000
// expert episodes under tr-heu and tr-opt (tr-opt is stopped by its own
// callback once DSDP runs on its abandonable thread: a full solve over ~600
// weights takes many minutes). Two gaps per run: wall time (what a cancel waits for on
// this machine, load included) and the calling thread's CPU time (the work
// done between polls; an abandonable call shows as wall with almost no CPU).
// The phase and message on each side of the longest gap are printed.
//   build/bench/poll_gaps_bench
#include <benchmark/benchmark.h>
#include <time.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "bench/bench_util.h"
#include "core/continuous/continuous_crirl.h"
#include "core/crirl.h"
#include "core/envs/taxi.h"

namespace crirl {
namespace {

double ThreadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// Records the longest gaps between consecutive callbacks.
struct GapRecorder {
  std::chrono::steady_clock::time_point last_wall = std::chrono::steady_clock::now();
  double last_cpu = ThreadCpuSeconds();
  std::string last = "start";
  double max_wall = 0.0, max_cpu = 0.0;
  std::string wall_between, cpu_between;
  int64_t calls = 0;

  void Record(const Progress& p) {
    const auto now = std::chrono::steady_clock::now();
    const double cpu = ThreadCpuSeconds();
    const double wall = std::chrono::duration<double>(now - last_wall).count();
    const std::string here = p.phase + ": " + p.message;
    if (wall > max_wall) {
      max_wall = wall;
      wall_between = last + "  ->  " + here;
    }
    if (cpu - last_cpu > max_cpu) {
      max_cpu = cpu - last_cpu;
      cpu_between = last + "  ->  " + here;
    }
    last_wall = now;
    last_cpu = cpu;
    last = here;
    ++calls;
  }
  void Report(benchmark::State& state, const char* name) const {
    state.counters["max_gap_wall_ms"] = 1e3 * max_wall;
    state.counters["max_gap_cpu_ms"] = 1e3 * max_cpu;
    state.counters["polls"] = static_cast<double>(calls);
    std::fprintf(stderr, "%s: longest wall gap %.0f ms between [%s]\n", name, 1e3 * max_wall,
                 wall_between.c_str());
    std::fprintf(stderr, "%s: longest CPU gap %.0f ms between [%s]\n", name, 1e3 * max_cpu,
                 cpu_between.c_str());
  }
};

void BM_PollGapsContinuousLqg(benchmark::State& state) {
  const ContinuousDataset data = bench::SampleLqg1D(static_cast<int32_t>(state.range(0)));
  ContinuousCrIrlOptions o;
  o.covariance = Matrix::Constant(1, 1, 1.0);
  o.max_reduced_samples = int64_t{1} << 30;
  GapRecorder gaps;
  for (auto _ : state) {
    gaps = GapRecorder();
    auto r = SolveContinuous(data, o, [&gaps](const Progress& p) {
      gaps.Record(p);
      return true;
    });
    if (!bench::OkOrSkip(state, r.status())) return;
  }
  gaps.Report(state, "continuous LQG");
}
BENCHMARK(BM_PollGapsContinuousLqg)->Arg(10000)->Unit(benchmark::kMillisecond)->Iterations(1);

const FiniteDataset& TaxiData(int episodes) {
  static auto* data = new FiniteDataset(bench::SampleTaxi(episodes, 5));
  return *data;
}

void TaxiGaps(benchmark::State& state, Criterion criterion, const char* name) {
  const FiniteDataset& data = TaxiData(static_cast<int>(state.range(0)));
  const Matrix features = taxi::Features();
  CrIrlOptions o;
  o.eps = 0.1;
  o.completion.absorbing_state = taxi::kAbsorbingState;
  o.selection.criterion = criterion;
  if (criterion == Criterion::kTraceHeuristic) o.selection.definiteness_ratio = 0.5;
  GapRecorder gaps;
  for (auto _ : state) {
    gaps = GapRecorder();
    auto r = SolveFinite(data, &features, o, [&gaps](const Progress& p) {
      gaps.Record(p);
      // tr-opt: stop once DSDP runs (on its own thread, polled every 20 ms;
      // its iterations take minutes at this size).
      return p.message.find("semidefinite program, iteration") == std::string::npos;
    });
    if (!absl::IsCancelled(r.status()) && !bench::OkOrSkip(state, r.status())) return;
  }
  gaps.Report(state, name);
}
void BM_PollGapsTaxiTraceHeuristic(benchmark::State& state) {
  TaxiGaps(state, Criterion::kTraceHeuristic, "Taxi tr-heu");
}
BENCHMARK(BM_PollGapsTaxiTraceHeuristic)->Arg(8000)->Unit(benchmark::kMillisecond)->Iterations(1);
void BM_PollGapsTaxiTraceOpt(benchmark::State& state) {
  TaxiGaps(state, Criterion::kTraceOpt, "Taxi tr-opt");
}
BENCHMARK(BM_PollGapsTaxiTraceOpt)->Arg(8000)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace
}  // namespace crirl

BENCHMARK_MAIN();
