// CR-IRL for finite MDPs, thesis Alg. 4.1: from expert episodes (no reward)
// to a reward over the visited pairs D, completed to a table when |S| and |A|
// are known. Each step's Options/Summary lives in its own header; this one
// strings them together and collects the summaries.
#ifndef CRIRL_CORE_CRIRL_H_
#define CRIRL_CORE_CRIRL_H_

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/behavioral_cloning.h"
#include "core/eco_q.h"
#include "core/eco_r.h"
#include "core/progress.h"
#include "core/reward_completion.h"
#include "core/reward_selection.h"
#include "core/trajectory.h"
#include "core/types.h"
#include "core/visited_pairs.h"

namespace crirl {

struct CrIrlOptions {
  // Policy model: eps-Boltzmann (5.1) over the given state features (one-hot
  // when none are given).
  double eps = 0.0;
  // User-given theta (skips behavioural cloning); size |A| * num_features.
  std::optional<Vector> theta;
  BcOptions bc;
  OccupancyEstimator occupancy = OccupancyEstimator::kStateTimesPolicy;
  EcoQOptions eco_q;
  EcoROptions eco_r;
  SelectionOptions selection;
  CompletionOptions completion;
  // Per-episode k x k Hessian terms are cached while N k^2 doubles stay below
  // this (default 2^27 doubles = 1 GiB); above it they are rebuilt on demand.
  int64_t max_cached_hessian_doubles = int64_t{1} << 27;
  absl::Status Validate() const;
};

struct CrIrlSummary {
  // Data.
  int32_t num_episodes = 0;
  int64_t num_steps = 0;
  int32_t num_pairs = 0;             // |D|
  int32_t num_visited_states = 0;
  int32_t num_fully_visited_states = 0;  // every action of the state in D
  int32_t num_states = 0;
  int32_t num_actions = 0;
  // Policy.
  double eps = 0.0;
  int32_t num_params = 0;         // k = |A| * num_features
  int32_t num_active_params = 0;  // parameters touching a visited state
  bool theta_given = false;
  std::optional<BcSummary> bc;
  OccupancyEstimator occupancy = OccupancyEstimator::kStateTimesPolicy;
  EcoQSummary eco_q;
  EcoRSummary eco_r;
  int32_t hessian_episodes = 0;
  bool hessian_cached = false;
  SelectionSummary selection;
  // Diagnostics of the final reward R over D.
  double reward_hessian_trace = 0.0;
  Vector reward_hessian_eigenvalues;  // increasing, k_active
  // ||G^T D R|| / ||R||: how well R satisfies the first-order condition on the
  // estimated occupancy (zero up to round-off when every action of every
  // visited state is in D, 4.4.2).
  double first_order_residual = 0.0;
  // ||REINFORCE gradient estimate under R|| (2.36, optimal scalar baseline).
  double gradient_estimate_norm = 0.0;
  std::optional<CompletionSummary> completion;
  // Seconds per phase: bc, occupancy, eco_q, eco_r, hessian, select,
  // diagnostics, completion, total.
  std::map<std::string, double> seconds;
};

struct CrIrlResult {
  Vector theta;                      // full parameter vector used
  std::vector<int32_t> pair_state;   // D, sorted by (state, action)
  std::vector<int32_t> pair_action;
  Vector reward;                     // over D, unit norm
  std::optional<Matrix> table;       // |S| x |A|, when both sizes are known
  CrIrlSummary summary;
};

// Runs CR-IRL. `state_features` (num_states x F) may be null: then one-hot
// features over the effective number of states. Errors: InvalidArgument for
// bad data/options (naming the field), FailedPrecondition when the data
// admits no selectable reward, Cancelled when `progress` returns false.
absl::StatusOr<CrIrlResult> SolveFinite(const FiniteDataset& dataset,
                                        const Matrix* state_features,
                                        const CrIrlOptions& options,
                                        const ProgressCallback& progress = {});

}  // namespace crirl

#endif  // CRIRL_CORE_CRIRL_H_
