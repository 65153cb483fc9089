// Alg. 4.1 steps 0-2 for finite data, shared by CR-IRL (core/crirl.h) and the
// PVF baseline (core/baselines/pvf.h): the eps-Boltzmann policy model over
// the state features (one-hot when none are given) and the expert's
// parameters, user-given or fitted by behavioural cloning (4.2).
#ifndef CRIRL_CORE_STEPS_EXPERT_POLICY_H_
#define CRIRL_CORE_STEPS_EXPERT_POLICY_H_

#include <chrono>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "core/base/progress.h"
#include "core/base/types.h"
#include "core/finite/boltzmann_policy.h"
#include "core/finite/trajectory.h"
#include "core/finite/visited_pairs.h"
#include "core/steps/behavioral_cloning.h"
#include "core/steps/policy_hessian.h"
#include "core/steps/reward_completion.h"

namespace crirl {

// Seconds since construction (Total) and since the previous Lap.
class Stopwatch {
 public:
  double Lap() {
    const auto now = std::chrono::steady_clock::now();
    const double s = std::chrono::duration<double>(now - last_).count();
    last_ = now;
    return s;
  }
  double Total() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }

 private:
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
  std::chrono::steady_clock::time_point last_ = start_;
};

struct ExpertPolicy {
  BoltzmannPolicy policy;
  Vector theta;
  std::optional<BcSummary> bc;  // set when theta was fitted
};

// Reports phase "bc" once the policy model exists. InvalidArgument when
// `state_features` has fewer rows than the data's states or a given theta
// has the wrong size (naming the field); Cancelled if `progress` says stop.
absl::StatusOr<ExpertPolicy> MakeExpertPolicy(const FiniteDataset& dataset,
                                              const Matrix* state_features, double eps,
                                              const std::optional<Vector>& theta,
                                              const BcOptions& bc,
                                              const ProgressCallback& progress);

// Alg. 4.1 steps 0-2 on finite data, shared by CR-IRL (SolveFinite) and the
// PVF baseline (SolvePvf): the expert policy (step 0, MakeExpertPolicy), the
// visited pairs D, the policy table pi(a|s) at theta, the occupancy estimate
// delta over D (4.3.1) and the score matrix (4.7).
struct ExpertData {
  ExpertPolicy expert;
  VisitedPairs pairs;
  Matrix pi;            // |S| x |A|
  Vector delta;         // |D|
  ScoreMatrix scores;   // |D| x active params
  // States of D with every action visited: each removes one dimension from
  // the span the scores can reach, so the ECO-Q rank is at most
  // min(active params, |D| - num_fully_visited_states) (= rank_bound).
  int32_t num_fully_visited_states = 0;
  int32_t rank_bound = 0;
};

// Reports phases "bc" (inside MakeExpertPolicy) and "occupancy" at 0.1;
// records seconds["bc"] and seconds["occupancy"] from `clock`. Errors as
// MakeExpertPolicy.
absl::StatusOr<ExpertData> PrepareExpertData(const FiniteDataset& dataset,
                                             const Matrix* state_features, double eps,
                                             const std::optional<Vector>& theta,
                                             const BcOptions& bc, OccupancyEstimator occupancy,
                                             const ProgressCallback& progress, Stopwatch* clock,
                                             std::map<std::string, double>* seconds);

// The ids of D's pairs in order (for results that list the visited rewards).
void PairIds(const VisitedPairs& pairs, std::vector<int32_t>* states,
             std::vector<int32_t>* actions);

// What the finite solvers (CrIrlOptions, PvfSolveOptions and their results)
// share, written once:

// Checks, in this order: eps in [0, 1), theta finite, max_cached_hessian_doubles
// >= 0, bc. InvalidArgument naming the field.
template <typename Options>
absl::Status ValidateExpertOptions(const Options& options) {
  if (!(options.eps >= 0.0 && options.eps < 1.0)) {
    return absl::InvalidArgumentError(absl::StrCat("eps: ", options.eps, " is outside [0, 1)"));
  }
  if (options.theta.has_value() && !options.theta->allFinite()) {
    return absl::InvalidArgumentError("theta: contains NaN or infinite values");
  }
  if (options.max_cached_hessian_doubles < 0) {
    return absl::InvalidArgumentError("max_cached_hessian_doubles: must be >= 0");
  }
  return options.bc.Validate();
}

// A solver's start (CR-IRL and the PVF baseline): ValidateDataset(dataset)
// and options.Validate() (their error, before any work), then
// PrepareExpertData with the eps, theta, bc and occupancy of `options`.
template <typename Options>
absl::StatusOr<ExpertData> PrepareExpertData(const FiniteDataset& dataset,
                                             const Matrix* state_features, const Options& options,
                                             const ProgressCallback& progress, Stopwatch* clock,
                                             std::map<std::string, double>* seconds) {
  if (absl::Status st = ValidateDataset(dataset); !st.ok()) return st;
  if (absl::Status st = options.Validate(); !st.ok()) return st;
  return PrepareExpertData(dataset, state_features, options.eps, options.theta, options.bc,
                           options.occupancy, progress, clock, seconds);
}

// The sizes and expert fit of `data` into a solver summary: episodes,
// effective states and actions, parameters, BC, |D|.
template <typename Summary>
void SummarizeExpertData(const FiniteDataset& dataset, const ExpertData& data, Summary* sum) {
  sum->num_episodes = static_cast<int32_t>(dataset.episodes.size());
  sum->num_states = dataset.EffectiveNumStates();
  sum->num_actions = dataset.EffectiveNumActions();
  sum->num_params = data.expert.policy.num_params();
  sum->bc = data.expert.bc;
  sum->num_pairs = data.pairs.size();
}

// Alg. 4.1 step 9 into a solver result: the ids of D and, when the dataset
// gives both num_states and num_actions, `result->reward` completed to the
// |S| x |A| table (CompleteReward), its summary into `*completion`.
template <typename Result>
absl::Status CompleteResult(const VisitedPairs& pairs, const FiniteDataset& dataset,
                            const CompletionOptions& options, Result* result,
                            std::optional<CompletionSummary>* completion) {
  PairIds(pairs, &result->pair_state, &result->pair_action);
  if (dataset.num_states > 0 && dataset.num_actions > 0) {
    CompletionSummary cs;
    absl::StatusOr<Matrix> table = CompleteReward(pairs, result->reward, dataset.num_states,
                                                  dataset.num_actions, options, &cs);
    if (!table.ok()) return table.status();
    result->table = std::move(*table);
    *completion = cs;
  }
  return absl::OkStatus();
}

}  // namespace crirl

#endif  // CRIRL_CORE_STEPS_EXPERT_POLICY_H_
