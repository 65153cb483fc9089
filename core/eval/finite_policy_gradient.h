// Forward-RL evaluation of a reward on a finite MDP (thesis 5.2.1): train an
// eps-Boltzmann policy (eq. 5.1) by policy gradient (REINFORCE / G(PO)MDP,
// core/eval/policy_gradient.h) with Adam on the TRAINING reward, and measure
// every `eval_every` iterations, exactly, how good the policy is on the TRUE
// reward (env.reward) and how far it is from the expert (thesis 5.1).
//
// Thesis 5.2.1 settings (the defaults): Adam with learning rate 0.008, 100
// trajectories per iteration, theta0 = 0 (the uniform policy), horizon 100
// (Taxi), up to 1000 iterations.
#ifndef CRIRL_CORE_EVAL_FINITE_POLICY_GRADIENT_H_
#define CRIRL_CORE_EVAL_FINITE_POLICY_GRADIENT_H_

#include <cstdint>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/base/progress.h"
#include "core/base/types.h"
#include "core/eval/policy_gradient.h"
#include "core/finite/boltzmann_policy.h"
#include "core/finite/finite_mdp.h"

namespace crirl::eval {

struct FiniteHorizonReturn {
  double discounted = 0.0;    // sum_{t<H} gamma^t E[r_t]
  double undiscounted = 0.0;  // sum_{t<H} E[r_t]
};

// Exact expected return over the first `horizon` steps from mdp.initial
// under `policy` (num_states x num_actions, rows sum to 1) and `reward`
// (num_states x num_actions), by propagating the state distribution
// d_{t+1} = P_pi^T d_t. The absorbing state earns nothing (the episode has
// ended), as in SampleEpisodes and EvaluatePolicy. This is exactly what the
// mean return of SampleEpisodes(mdp, policy, {horizon}) estimates, unlike
// EvaluatePolicy's infinite-horizon J (for Taxi, gamma^100 = 0.37, so the
// two differ). InvalidArgument on bad shapes or horizon < 1.
absl::StatusOr<FiniteHorizonReturn> ExactFiniteHorizonReturn(const FiniteMdp& mdp,
                                                             ConstMatrixRef reward,
                                                             ConstMatrixRef policy,
                                                             int32_t horizon);

// KL(expert || learned) over trajectories, thesis eq. (4.2):
//   E_{tau ~ expert}[ sum_{t<H} log pi_E(a_t|s_t) / pi(a_t|s_t) ]
//   = sum_s n_E(s) sum_a pi_E(a|s) log(pi_E(a|s) / pi(a|s)),
// n_E(s) = sum_{t<H} P_E(s_t = s) the expert's expected visit count
// (undiscounted, the absorbing state excluded); computed exactly from the
// model (eq. (4.3) is its Monte Carlo estimate). +infinity when the learned
// policy gives probability 0 to an action the expert takes in a visited
// state. InvalidArgument on bad shapes.
absl::StatusOr<double> ExpertKlDivergence(const FiniteMdp& mdp, ConstMatrixRef expert_policy,
                                          ConstMatrixRef learned_policy, int32_t horizon);

struct FinitePolicyGradientOptions {
  GradientEstimator estimator = GradientEstimator::kReinforce;  // thesis 5.2.1
  int32_t iterations = 1000;
  int32_t episodes_per_iteration = 100;
  int32_t horizon = 100;
  double learning_rate = 0.008;  // Adam, other Adam parameters default
  bool adam_bias_correction = true;  // AdamOptions::bias_correction
  Vector theta0;                 // empty = zero (the uniform policy)
  uint64_t seed = 1;
  // Exact metrics at iterations 0, eval_every, 2 eval_every, ... and after
  // the last update.
  int32_t eval_every = 1;
  // All counts >= 1 (episodes >= 2), learning_rate > 0 finite.
  absl::Status Validate() const;
};

struct FiniteIterationRecord {
  // Policy theta_iteration, i.e. after `iteration` updates.
  int32_t iteration = 0;
  FiniteHorizonReturn true_return;  // exact, env.reward, options.horizon
  double kl_to_expert = 0.0;        // NaN when no expert was given
  // Mean sampled discounted return under the TRAINING reward of the batch
  // drawn at this iteration, and the norm of its gradient estimate; NaN for
  // the final record (no batch is drawn after the last update).
  double sampled_training_return = 0.0;
  double gradient_norm = 0.0;
};

struct FinitePolicyGradientResult {
  std::vector<FiniteIterationRecord> curve;  // increasing iteration
  Vector theta;                              // after the last update
  int32_t iterations = 0;                    // updates performed
  int64_t episodes_sampled = 0;
};

// Trains `policy` (whose states are env's) on `training_reward`
// (num_states x num_actions). Episodes come from SampleEpisodes on env's
// model with per-iteration seeds drawn from one std::mt19937_64(seed), so
// runs are reproducible; their rewards are looked up in training_reward.
// `expert_policy` (nullable, num_states x num_actions) enables the KL metric.
// InvalidArgument on inconsistent sizes/options; CancelledError if
// `progress` asks to stop; FailedPrecondition if the gradient overflows.
absl::StatusOr<FinitePolicyGradientResult> TrainFinitePolicyGradient(
    const FiniteMdp& env, ConstMatrixRef training_reward, const BoltzmannPolicy& policy,
    const Matrix* expert_policy, const FinitePolicyGradientOptions& options,
    const ProgressCallback& progress = {});

}  // namespace crirl::eval

#endif  // CRIRL_CORE_EVAL_FINITE_POLICY_GRADIENT_H_
