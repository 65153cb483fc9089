// Dense vs reduced CR-IRL, per phase, with the process's peak memory
// (issue 6 benchmark; docs/benchmarks.md). One configuration per process so
// that the peak RSS belongs to it:
//   build/bench/solver_paths_bench taxi 100 reduced
//   build/bench/solver_paths_bench lqg 1000 reduced     (1000 x 100 = 1e5 samples)
// bench/solver_paths.sh runs the whole table. Prints one JSON object.

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>

#include "bench/bench_util.h"
#include "core/continuous/continuous_crirl.h"
#include "core/crirl.h"
#include "core/envs/lqg.h"
#include "core/envs/taxi.h"
#include "core/envs/taxi_expert.h"
#include "core/finite/finite_mdp.h"

namespace crirl {
namespace {

void Print(const char* domain, int episodes, const CrIrlSummary& s, double wall) {
  std::printf("{\"domain\": \"%s\", \"episodes\": %d, \"samples\": %lld, \"pairs\": %d, "
              "\"solver\": \"%s\", \"eco_r_dimension\": %d, \"wall_seconds\": %.3f, "
              "\"peak_rss_mib\": %.1f, \"phases\": {",
              domain, episodes, static_cast<long long>(s.num_steps), s.num_pairs,
              std::string(SolverPathName(s.solver)).c_str(), s.eco_r.dimension, wall,
              bench::PeakRssMiB());
  bool first = true;
  for (const auto& [phase, sec] : s.seconds) {
    std::printf("%s\"%s\": %.4f", first ? "" : ", ", phase.c_str(), sec);
    first = false;
  }
  std::printf("}, \"hessian_trace\": %.6g}\n", s.reward_hessian_trace);
}

// Times `solve()` and prints its summary: exit code 0, or 1 after printing
// its error.
template <typename Solve>
int TimedRun(const char* domain, int episodes, Solve solve) {
  const auto start = std::chrono::steady_clock::now();
  auto r = solve();
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (!r.ok()) {
    std::fprintf(stderr, "%s\n", std::string(r.status().message()).c_str());
    return 1;
  }
  Print(domain, episodes, r->summary, wall);
  return 0;
}

int Main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: %s taxi|lqg EPISODES reduced|dense\n", argv[0]);
    return 2;
  }
  const std::string domain = argv[1];
  const int episodes = std::atoi(argv[2]);
  auto path = ParseSolverPath(argv[3]);
  if (!path.ok() || episodes < 1) {
    std::fprintf(stderr, "bad arguments\n");
    return 2;
  }
  if (domain == "taxi") {
    taxi::ExpertOptions eo;
    eo.eps = 0.1;
    auto expert = taxi::MakeExpert(eo);
    SamplingOptions so;
    so.num_episodes = episodes;
    so.horizon = taxi::kHorizon;
    so.seed = 20240601;
    auto data = SampleEpisodes(expert->mdp, expert->policy, so);
    data->num_states = taxi::kNumStates;
    data->num_actions = taxi::kNumActions;
    const Matrix features = taxi::Features();
    CrIrlOptions o;
    o.eps = 0.1;
    o.solver = *path;
    o.completion.absorbing_state = taxi::kAbsorbingState;
    o.max_dense_pairs = 1 << 30;
    return TimedRun("taxi", episodes, [&] { return SolveFinite(*data, &features, o); });
  }
  if (domain == "lqg") {
    const ContinuousDataset data = bench::SampleLqg1D(episodes);
    ContinuousCrIrlOptions o;
    o.covariance = Matrix::Constant(1, 1, 1.0);
    o.solver = *path;
    o.max_samples = int64_t{1} << 40;
    return TimedRun("lqg1d", episodes, [&] { return SolveContinuous(data, o); });
  }
  std::fprintf(stderr, "unknown domain %s\n", domain.c_str());
  return 2;
}

}  // namespace
}  // namespace crirl

int main(int argc, char** argv) { return crirl::Main(argc, argv); }
