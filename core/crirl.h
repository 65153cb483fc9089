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
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/behavioral_cloning.h"
#include "core/eco_q.h"
#include "core/eco_r.h"
#include "core/eco_r_projector.h"
#include "core/generalization.h"
#include "core/progress.h"
#include "core/reward_completion.h"
#include "core/reward_selection.h"
#include "core/trajectory.h"
#include "core/types.h"
#include "core/visited_pairs.h"

namespace crirl {

// Which implementation of steps 3-8 runs (docs/algorithm.md, "Reduced solver").
//   reduced: the ECO-R projector through its small complement and the
//     Hessian-relevant subspace; O(|D| (r + f)^2) time, no |D| x |D| matrix.
//   dense: the thesis's construction (SVD bases of ECO-Q and ECO-R); the
//     reference the tests compare against; O(|D|^3) time, O(|D|^2) memory.
//   auto (default): dense for tr-heu (it filters individual basis vectors),
//     reduced otherwise.
enum class SolverPath { kAuto, kReduced, kDense };
std::string_view SolverPathName(SolverPath path);  // "auto", "reduced", "dense"
absl::StatusOr<SolverPath> ParseSolverPath(std::string_view name);
// The path `requested` resolves to for `criterion`.
SolverPath ResolveSolverPath(SolverPath requested, Criterion criterion);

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
  SolverPath solver = SolverPath::kAuto;
  EcoRProjectorOptions projector;  // reduced path
  // The dense path refuses more visited pairs than this (ResourceExhausted).
  int32_t max_dense_pairs = 6000;
  // tr-opt / me-opt and tr-heu with the dense eigensolver: the per-episode
  // k x k Hessian terms M_e are stored while N k^2 doubles stay below this
  // (default 2^27 doubles = 1 GiB) to batch the many Hessians these form;
  // above it, for tr-proj and for tr-heu's Lanczos runs (matrix-free
  // products), Hessians come from the structured estimator
  // (policy_hessian.h).
  int64_t max_cached_hessian_doubles = int64_t{1} << 27;
  absl::Status Validate() const;
};

// The Gaussian RBF policy of a continuous run (eq. 5.8).
struct RbfPolicySummary {
  int32_t centres_per_dim = 0;
  int32_t num_centres = 0;
  Vector lower, upper;  // the grid's range per state dimension
  double width = 0.0;   // delta
  double variance = 0.0;  // sigma^2
  bool bias = false;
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
  // Continuous runs: "gaussian-linear" or "gaussian-rbf" (with `rbf`).
  std::string policy_model;
  std::optional<RbfPolicySummary> rbf;
  int32_t num_params = 0;         // k = |A| * num_features
  int32_t num_active_params = 0;  // parameters touching a visited state
  bool theta_given = false;
  std::optional<BcSummary> bc;
  OccupancyEstimator occupancy = OccupancyEstimator::kStateTimesPolicy;
  SolverPath solver = SolverPath::kDense;  // the path that ran
  EcoQSummary eco_q;   // reduced path: same rank rule, no basis
  EcoRSummary eco_r;   // reduced path: dimension from the projector
  std::optional<EcoRProjectorSummary> projector;  // reduced path only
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
  // Continuous runs: the reward basis of a Generalization other than none
  // (core/generalization.h), and the held-out diagnostic when it ran.
  std::optional<GeneralizationSummary> generalization;
  std::optional<HoldoutDiagnostic> holdout;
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
