// What the benchmarks share: the process's peak memory and the 1D LQG
// (thesis 5.3, Table 5.1) and Taxi expert data they time.
#ifndef CRIRL_BENCH_BENCH_UTIL_H_
#define CRIRL_BENCH_BENCH_UTIL_H_

#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include <cstdint>
#include <cstdlib>
#include <string>
#include <utility>

#include "absl/status/status.h"

#include "bench/core_headers.h"

namespace crirl::bench {

// Peak resident set size of this process in MiB (Linux reports KiB).
inline double PeakRssMiB() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_maxrss) / 1024.0;
}

// True when `status` is OK; otherwise skips the running benchmark with its
// message (state.SkipWithError) and returns false, so the caller returns.
inline bool OkOrSkip(benchmark::State& state, const absl::Status& status) {
  if (status.ok()) return true;
  state.SkipWithError(std::string(status.message()).c_str());
  return false;
}

// `episodes` 1D LQG episodes of the optimal gain with sigma^2 = 1, seed 1;
// aborts on error (a benchmark has no one to report to).
inline ContinuousDataset SampleLqg1D(int32_t episodes) {
  const lqg::LqgSpec spec = lqg::Spec1D();
  auto gain = lqg::OptimalGain(spec);
  if (!gain.ok()) std::abort();
  lqg::SamplingOptions so;
  so.num_episodes = episodes;
  so.seed = 1;
  auto data = lqg::SampleEpisodes(spec, *gain, Matrix::Constant(1, 1, 1.0), so);
  if (!data.ok()) std::abort();
  return *std::move(data);
}

// `episodes` Taxi episodes of the eps-Boltzmann expert (eps 0.1) from
// `seed`; aborts on error.
inline FiniteDataset SampleTaxi(int32_t episodes, uint64_t seed) {
  taxi::ExpertOptions eo;
  eo.eps = 0.1;
  auto expert = taxi::MakeExpert(eo);
  if (!expert.ok()) std::abort();
  SamplingOptions so;
  so.num_episodes = episodes;
  so.horizon = taxi::kHorizon;
  so.seed = seed;
  auto data = SampleEpisodes(expert->mdp, expert->policy, so);
  if (!data.ok()) std::abort();
  data->num_states = taxi::kNumStates;
  data->num_actions = taxi::kNumActions;
  return *std::move(data);
}

}  // namespace crirl::bench

#endif  // CRIRL_BENCH_BENCH_UTIL_H_
