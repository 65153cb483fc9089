// Maximum Entropy IRL (thesis 3.4.1, Ziebart et al. 2008) on a finite model,
// in its discounted (maximum discounted causal entropy) form:
//
//   r_w(s, a) = phi(s, a)^T w                           (linear reward)
//   Q_w = r_w + gamma P V_w,  V_w(s) = log sum_a exp Q_w(s, a)   (soft VI)
//   pi_w(a|s) = exp(Q_w(s, a) - V_w(s))                (MaxEnt policy)
//   L(w) = w^T mu_E - mu^T V_w - (l2 / 2) ||w||^2      (dual objective)
//   grad L = mu_E - mu(pi_w) - l2 w                    (3.17)
//
// with mu_E the expert's discounted feature counts (3.11, averaged over the
// episodes) and mu(pi_w) = sum_{s,a} d_w(s) pi_w(a|s) phi(s, a), d_w the
// discounted state occupancy of pi_w (the discounted counterpart of Alg. 3.3's
// forward pass). Deviation from the thesis's Alg. 3.3, which is
// finite-horizon and undiscounted: the feature counts of (3.11) are
// discounted, Taxi is a discounted task (gamma 0.99) with episodes of random
// length, and the discounted form has a stationary policy and an exact
// gradient of a concave objective (so a quasi-Newton ascent with a line
// search applies). L is concave: the gradient of mu^T V_w is mu(pi_w).
#ifndef CRIRL_CORE_BASELINES_MAXENT_IRL_H_
#define CRIRL_CORE_BASELINES_MAXENT_IRL_H_

#include <cstdint>
#include <optional>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/base/progress.h"
#include "core/base/types.h"
#include "core/finite/finite_mdp.h"
#include "core/finite/trajectory.h"

namespace crirl {

struct SoftValueIterationOptions {
  // Stop when max |V_{k+1} - V_k| < tolerance * max(1, max |V_k|). Tight by
  // default: the round-off of L limits how far the line search can go.
  double tolerance = 1e-12;
  int32_t max_iterations = 1000000;
  absl::Status Validate() const;
};

struct SoftValueResult {
  Matrix q;       // num_states x num_actions soft Q
  Vector v;       // num_states soft V (log-sum-exp of Q); 0 at the absorbing state
  Matrix policy;  // pi(a|s) = exp(Q - V); uniform at the absorbing state
  int32_t iterations = 0;
  double residual = 0.0;
};

// Soft value iteration on `model` (model.reward ignored) for `reward`
// (num_states x num_actions), starting from `warm_start` (num_states) when
// given, else from V = 0. FailedPrecondition if not converged (e.g. gamma = 1
// with a policy that never ends), InvalidArgument on sizes.
absl::StatusOr<SoftValueResult> SoftValueIteration(const FiniteMdp& model,
                                                   ConstMatrixRef reward,
                                                   const SoftValueIterationOptions& options = {},
                                                   const Vector* warm_start = nullptr);

// mu_E = (1/N) sum_e sum_t gamma^t phi(s_t, a_t) for `features`
// (num_states * num_actions rows, row s * num_actions + a). InvalidArgument
// for an invalid dataset or ids outside the feature rows.
absl::StatusOr<Vector> EmpiricalFeatureExpectations(const FiniteDataset& dataset,
                                                    int32_t num_actions,
                                                    ConstMatrixRef features);

// The reward table of weights w: reward(s, a) = features.row(s * |A| + a) w,
// zero at model.absorbing_state.
Matrix LinearRewardTable(const FiniteMdp& model, ConstMatrixRef features, ConstVectorRef w);

struct MaxEntObjective {
  double value = 0.0;         // L(w)
  Vector gradient;            // grad L(w)
  Vector expected_features;   // mu(pi_w)
  SoftValueResult soft;
};

// L(w) and its gradient (header comment). Preconditions checked:
// features is (num_states * num_actions) x F, expert_features and w have F
// entries. `warm_start` as in SoftValueIteration.
absl::StatusOr<MaxEntObjective> EvaluateMaxEntObjective(
    const FiniteMdp& model, ConstMatrixRef features, ConstVectorRef expert_features,
    ConstVectorRef w, double l2, const SoftValueIterationOptions& soft_vi = {},
    const Vector* warm_start = nullptr);

struct MaxEntIrlOptions {
  double l2 = 1e-3;                  // >= 0; keeps w finite on separable data
  int32_t max_iterations = 300;      // L-BFGS iterations
  // Converged when ||grad L||_inf <= gradient_tolerance * max(1, ||mu_E||_inf).
  double gradient_tolerance = 1e-6;
  int32_t memory = 10;               // L-BFGS history pairs, >= 1
  int32_t max_line_search_steps = 40;  // Armijo backtracking halvings
  SoftValueIterationOptions soft_vi;
  std::optional<Vector> initial_weights;  // default w = 0 (uniform policy)
  absl::Status Validate() const;
};

struct MaxEntIrlSummary {
  int32_t num_features = 0;
  int32_t iterations = 0;
  bool converged = false;
  // "gradient tolerance reached", "max iterations reached" or
  // "line search failed" (no ascent along the gradient either: L is flat to
  // the round-off of soft VI; converged stays false).
  std::string stop_reason;
  double objective = 0.0;
  double initial_objective = 0.0;
  double gradient_norm = 0.0;   // ||grad L||_inf at the solution
  double feature_gap = 0.0;     // ||mu_E - mu(pi_w)||_inf (includes the l2 term's effect)
  double weight_norm = 0.0;
  int64_t soft_vi_iterations = 0;  // over all evaluations
  int32_t evaluations = 0;         // objective evaluations
  double seconds = 0.0;
};

struct MaxEntIrlResult {
  Vector weights;            // w (F)
  Matrix reward;             // num_states x num_actions, LinearRewardTable
  Matrix policy;             // the soft-optimal policy pi_w on the model
  Vector expert_features;    // mu_E as given
  Vector expected_features;  // mu(pi_w)
  MaxEntIrlSummary summary;
};

// Maximises L by L-BFGS with Armijo backtracking on `model` (typically
// EstimateTransitionModel's; its initial distribution is the mu of L).
// InvalidArgument for bad options/sizes or non-finite features,
// FailedPrecondition when soft VI does not converge, Cancelled when
// `progress` returns false (reported once per iteration, phase "maxent").
absl::StatusOr<MaxEntIrlResult> SolveMaxEntIrl(const FiniteMdp& model, ConstMatrixRef features,
                                               ConstVectorRef expert_features,
                                               const MaxEntIrlOptions& options = {},
                                               const ProgressCallback& progress = {});

}  // namespace crirl

#endif  // CRIRL_CORE_BASELINES_MAXENT_IRL_H_
