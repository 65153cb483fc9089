// Episode bootstrap of a CR-IRL solve (issue 25; beyond the thesis): how
// much of the recovered reward the demonstrations pin down. The episodes
// are resampled with replacement (Efron's nonparametric bootstrap, the
// episode being the independent unit: steps inside one are not), the solve
// the caller asked for is re-run on every replicate with the same options,
// and per point of the full-data result (a visited pair of D, or a
// continuous sample) the quantiles of the replicates' rewards give an
// interval. docs/algorithm.md ("Bootstrap intervals") says what the
// intervals mean and what they do not.
//
// This file holds what both drivers share: the options, the seeded
// resampling, the replicate loop (an optional executor runs replicates
// concurrently; core starts no threads itself), the normalisation that
// makes replicates comparable and the quantiles. The drivers (SolveFinite,
// SolveContinuous) build each replicate's dataset and map its reward onto
// the full-data points.
#ifndef CRIRL_CORE_STEPS_BOOTSTRAP_H_
#define CRIRL_CORE_STEPS_BOOTSTRAP_H_

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/base/progress.h"
#include "core/base/thread_executor.h"
#include "core/base/types.h"

namespace crirl {

inline constexpr double kDefaultBootstrapLevel = 0.9;

struct BootstrapOptions {
  int32_t replicates = 0;  // 0 = no bootstrap; >= 2 otherwise
  double level = kDefaultBootstrapLevel;  // central interval's coverage, in (0, 1)
  uint64_t seed = 0;  // replicate b's episodes depend on (seed, b) only
  // Empty = the replicates run one after the other on the caller's thread;
  // ThreadExecutor(n) (core/base/thread_executor.h) runs them on n threads.
  TaskExecutor executor;
  // InvalidArgument naming "bootstrap.replicates" (negative, or 1: one
  // replicate has no spread) or "bootstrap.level" (not in (0, 1), NaN).
  absl::Status Validate() const;
};

// The intervals over the points of the full-data result (the pairs of D in
// CrIrlResult's order, or the continuous samples in episode order).
struct BootstrapIntervals {
  int32_t replicates = 0;          // requested
  double level = kDefaultBootstrapLevel;
  uint64_t seed = 0;
  // Replicates whose solve found no selectable reward (FailedPrecondition),
  // or a zero reward on its points: left out of every statistic.
  int32_t failed_replicates = 0;
  // Per point: the (1 - level) / 2 and (1 + level) / 2 quantiles (linear
  // interpolation between order statistics) of its reward over the
  // replicates that visit it; NaN when none does.
  Vector lower, upper;
  // Per point: the fraction of the successful replicates that visit it.
  Vector visited;
  // Fraction of the points (visited by at least one replicate) whose
  // interval excludes 0: its sign is the same in all but the tails.
  double stable_sign_fraction = 0.0;
  double seconds = 0.0;
};

// The episode indices of replicate `replicate`: num_episodes draws with
// replacement from [0, num_episodes), a function of (seed, replicate) alone
// (SplitMix64 streams, no library distribution: the same on every platform).
std::vector<int32_t> ResampleEpisodes(uint64_t seed, int32_t replicate, int32_t num_episodes);

// One replicate's solve: the driver builds the dataset of the episodes
// `episodes` (ResampleEpisodes), runs the solve with `progress` (which asks
// to stop when the job is cancelled or another replicate failed) and
// returns its reward on the full-data points, NaN at the points it does not
// visit (a point visited several times: the mean of its copies).
using ReplicateSolve = std::function<absl::StatusOr<Vector>(
    int32_t replicate, const std::vector<int32_t>& episodes, const ProgressCallback& progress)>;

// Runs options.replicates replicates of `solve` (through options.executor)
// and collects BootstrapIntervals around `full_reward` (the full-data
// result). Each replicate's reward is rescaled by a positive factor so that
// on the points it visits its norm equals the full-data reward's norm there:
// the solvers return unit-norm rewards over their own points, and a
// replicate visits a subset. The sign is left as the solve fixed it (the
// selection's criterion fixes it, not the data's order).
// Progress: phase "bootstrap", fraction mapped to [lo, hi], reported once
// per finished replicate ("replicate k/N"); the inner solves are polled
// through the same callback. Errors: CancelledError when `progress` asks to
// stop; a replicate's error other than FailedPrecondition (the lowest
// replicate's); FailedPrecondition when fewer than 2 replicates succeed.
absl::StatusOr<BootstrapIntervals> RunBootstrap(const BootstrapOptions& options,
                                                int32_t num_episodes, ConstVectorRef full_reward,
                                                const ReplicateSolve& solve,
                                                const ProgressCallback& progress, double lo,
                                                double hi);

// Whether replicates should be polled inside their solve: a replicate costs
// about what the full-data solve took up to its reward (phases "bc",
// "occupancy", "eco_q", "eco_r", "hessian", "select" of `seconds`, the solve
// summary's timings). Under 0.1 s it is not: RunBootstrap still polls the
// caller between replicates (a cancel waits for at most the replicates in
// flight, well under a second), and without an inner callback the solvers
// run their uninterruptible library calls inline instead of on a thread each
// with copies of their inputs (core/base/abandonable_call.h). Only progress
// messages differ ("replicate k/N" without the inner phase); no value does.
bool PollReplicatesInside(const std::map<std::string, double>& seconds);

// The q-quantile (q in [0, 1]) of `values` (not empty) by linear
// interpolation between order statistics (Hyndman-Fan type 7, R's default).
double Quantile(std::vector<double> values, double q);

}  // namespace crirl

#endif  // CRIRL_CORE_STEPS_BOOTSTRAP_H_
