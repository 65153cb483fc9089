// A finite MDP with an explicit model, and exact dynamic programming on it:
// value iteration, exact policy evaluation, discounted occupancies and seeded
// episode sampling. Used to build experts and to evaluate recovered rewards
// (thesis 2.2 and appendix A's matrix notation).
#ifndef CRIRL_CORE_FINITE_FINITE_MDP_H_
#define CRIRL_CORE_FINITE_FINITE_MDP_H_

#include <cstdint>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/base/types.h"
#include "core/finite/trajectory.h"

namespace crirl {

struct FiniteMdp {
  int32_t num_states = 0;
  int32_t num_actions = 0;
  double gamma = 0.99;
  // transitions[s * num_actions + a] = (next_state, probability) pairs that
  // sum to 1.
  std::vector<std::vector<std::pair<int32_t, double>>> transitions;
  Matrix reward;   // num_states x num_actions, R(s, a)
  Vector initial;  // num_states, initial-state distribution mu
  // Absorbing state (self-loop under every action, zero reward), or -1.
  // Entering it ends an episode in SampleEpisodes.
  int32_t absorbing_state = -1;

  // Sizes consistent, probabilities in [0, 1] summing to 1 (1e-9), mu a
  // distribution, gamma in (0, 1], absorbing state really absorbing with zero
  // reward. InvalidArgument naming the field otherwise.
  absl::Status Validate() const;
};

struct ValueIterationOptions {
  double tolerance = 1e-10;     // stop when max |V_{k+1} - V_k| < tolerance
  int32_t max_iterations = 1000000;
  absl::Status Validate() const;
};

struct ValueIterationResult {
  Matrix q;                    // num_states x num_actions optimal Q
  Vector v;                    // num_states optimal V
  std::vector<int32_t> greedy;  // argmax_a Q(s, a), lowest index on ties
  int32_t iterations = 0;
  double residual = 0.0;        // last max |V_{k+1} - V_k|
};

// Optimal Q for `reward` (num_states x num_actions) on the dynamics of `mdp`
// (mdp.reward is ignored). FailedPrecondition if not converged.
// Synchronous (Jacobi) sweeps from V = 0. The absorbing state has V = 0 and
// Q = 0 whatever `reward` says there (the episode has ended).
absl::StatusOr<ValueIterationResult> ValueIteration(
    const FiniteMdp& mdp, ConstMatrixRef reward,
    const ValueIterationOptions& options = {});

struct PolicyEvaluation {
  Vector v;              // num_states, V^pi
  Matrix q;              // num_states x num_actions, Q^pi
  double expected_return = 0.0;  // J = mu^T V^pi
};

// Exact V^pi, Q^pi for a stochastic policy (num_states x num_actions,
// rows sum to 1) under `reward`, by one sparse LU solve of
// (I - gamma P_pi) V = r_pi. V, Q and r_pi are 0 at the absorbing state.
// FailedPrecondition if the system is singular (gamma = 1 and the policy
// does not reach the absorbing state with probability 1).
absl::StatusOr<PolicyEvaluation> EvaluatePolicy(const FiniteMdp& mdp,
                                                ConstMatrixRef reward,
                                                ConstMatrixRef policy);

// Discounted state occupancy d(s) = sum_t gamma^t P(s_t = s) under `policy`
// (the unnormalised d_{mu,gamma} of thesis 4.3), by solving
// (I - gamma P_pi^T) d = mu. The absorbing state is never visited:
// d(absorbing) = 0 (so sum_s d(s) = 1 / (1 - gamma) only without one), and
// mu^T V^pi = d^T r_pi.
absl::StatusOr<Vector> DiscountedStateOccupancy(const FiniteMdp& mdp,
                                                ConstMatrixRef policy);

// Deterministic policy as a one-hot num_states x num_actions matrix. An
// action outside [0, num_actions) leaves a zero row (rejected by consumers).
Matrix DeterministicPolicyMatrix(const std::vector<int32_t>& actions,
                                 int32_t num_actions);

struct SamplingOptions {
  int32_t num_episodes = 100;
  int32_t horizon = 100;  // maximum steps per episode
  uint64_t seed = 1;
  absl::Status Validate() const;
};

// Samples episodes with `policy` from mu: each step records (s, a, R(s, a));
// an episode ends when it enters mdp.absorbing_state (terminated = true, the
// absorbing state itself is not recorded) or after `horizon` steps.
// Reproducible: the same seed gives the same episodes (std::mt19937_64,
// converted to uniforms by hand and sampled by inverse CDF, so the episodes
// are the same on every standard library). InvalidArgument if mu puts mass
// on the absorbing state (such an episode would be empty).
absl::StatusOr<FiniteDataset> SampleEpisodes(const FiniteMdp& mdp,
                                             ConstMatrixRef policy,
                                             const SamplingOptions& options);

}  // namespace crirl

#endif  // CRIRL_CORE_FINITE_FINITE_MDP_H_
