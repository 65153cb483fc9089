// What a CR-IRL solve reports, finite or continuous: the summaries of the
// Alg. 4.1 steps collected in one CrIrlSummary, and the choice of
// implementation of steps 3-8 (SolverPath). Shared by both drivers
// (core/crirl.h, core/continuous/continuous_crirl.h) and by everything
// that ships a summary (proto/convert, core/formats' result JSON).
#ifndef CRIRL_CORE_STEPS_SUMMARY_H_
#define CRIRL_CORE_STEPS_SUMMARY_H_

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>

#include "absl/status/statusor.h"
#include "core/base/types.h"
#include "core/steps/generalization.h"
#include "core/finite/visited_pairs.h"
#include "core/steps/behavioral_cloning.h"
#include "core/steps/eco_q.h"
#include "core/steps/eco_r.h"
#include "core/steps/eco_r_projector.h"
#include "core/steps/reward_completion.h"
#include "core/steps/reward_selection.h"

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
  // (core/steps/generalization.h), and the held-out diagnostic when it ran.
  std::optional<GeneralizationSummary> generalization;
  std::optional<HoldoutDiagnostic> holdout;
  // Seconds per phase: bc, occupancy, eco_q, eco_r, hessian, select,
  // diagnostics, completion, total.
  std::map<std::string, double> seconds;
};

class HessianEstimator;  // core/steps/policy_hessian.h

// The diagnostics of the final reward R over D (`reward`, |D|) into `sum`,
// both drivers: H(R) from `hessians` (2.39), its trace and eigenvalues
// (increasing); the first-order residual ||G^T diag(delta) R|| / ||R|| of
// the scores G (|D| x k_active) on the occupancy estimate `delta` (|D|);
// ||REINFORCE gradient estimate under R|| (2.36).
void SummarizeRewardDiagnostics(const HessianEstimator& hessians, ConstMatrixRef scores,
                                ConstVectorRef delta, ConstVectorRef reward, CrIrlSummary* sum);

}  // namespace crirl

#endif  // CRIRL_CORE_STEPS_SUMMARY_H_
