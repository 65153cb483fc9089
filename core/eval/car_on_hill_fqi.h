// The Car on the Hill learning-speed experiment of thesis 5.4.1 (Fig. 5.20,
// 5.21): fitted Q-iteration with extra-trees on random episodes, trained
// with a reward under evaluation (the true reward (5.7) or a recovered one),
// scored after every iteration by the TRUE discounted return of its greedy
// policy.
//
// Protocol. Training data: num_random_episodes episodes from
// spec.initial_state = (-0.5, 0) (the thesis's initial state; Ernst et al.
// 2005, as we recall them, draw their car-on-the-hill episodes the same
// way), each action drawn uniformly from the action set {-4, +4} (the
// original formulation's two actions), until a terminal state or
// max_episode_steps (100 by default, the spec's horizon; Ernst et al. stop
// only at a terminal state: set a large value to match). Measured: 1000
// episodes give ~56,500 transitions. The training
// rewards come from the callback; the terminal flags always from the true
// dynamics (entering |p| > 1 or |v| > 3). FQI: 20 iterations, extra-trees
// with 50 trees, min samples split 5, min samples leaf 2, gamma = 0.95.
// Evaluation: the thesis does not print its evaluation protocol (its policy
// and dynamics are deterministic, so from s0 alone the "average return" is
// one return). We score the greedy policy of each Q_n by the true return
// sum_t gamma^t r_t over eval_horizon steps (100, the horizon of
// CarOnHillSpec) averaged over evaluation_initial_states, by default s0
// alone; ErnstGridInitialStates() gives the 289-state grid of Ernst et al.
// 2005 for a less degenerate average. The return from s0 is reported
// separately too, with the final greedy trajectory from s0 (Fig. 5.21).
#ifndef CRIRL_CORE_EVAL_CAR_ON_HILL_FQI_H_
#define CRIRL_CORE_EVAL_CAR_ON_HILL_FQI_H_

#include <cstdint>
#include <functional>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/base/progress.h"
#include "core/base/types.h"
#include "core/continuous/continuous_dataset.h"
#include "core/envs/car_on_hill.h"
#include "core/eval/fqi.h"

namespace crirl::car_on_hill {

// The training reward of a batch of transitions: states and next_states
// are num_samples x 2 (p, v), actions num_samples x 1; returns num_samples
// rewards. A recovered continuous reward (e.g. the kNN model of
// core/continuous/knn_reward.h over (state, action)) is wrapped as one of these.
using TransitionRewardFunction = std::function<absl::StatusOr<Vector>(
    ConstMatrixRef states, ConstMatrixRef actions, ConstMatrixRef next_states)>;

// The true reward (5.7) of each transition, a function of its next state.
TransitionRewardFunction TrueRewardFunction();

// The 17 x 17 = 289 states p = 0.125 i, v = 0.375 j (i, j = -8..8) over
// [-1, 1] x [-3, 3], the set on which (as we recall; the thesis does not
// say) Ernst, Geurts and Wehenkel (2005) score their car-on-the-hill
// policies; 289 x 2, rows (p, v), row i * 17 + j.
Matrix ErnstGridInitialStates();

struct CarOnHillFqiOptions {
  int32_t num_random_episodes = 1000;  // thesis 5.4
  int32_t max_episode_steps = 100;     // a random episode ends here at the latest
  Vector action_set = (Vector(2) << -kMaxAction, kMaxAction).finished();
  // Rows (p, v), non-terminal; empty = spec.initial_state alone.
  Matrix evaluation_initial_states;
  int32_t eval_horizon = 0;  // steps per greedy rollout; 0 = spec.horizon
  uint64_t seed = 1;         // the random episodes (FQI has fqi.seed)
  FqiOptions fqi;            // fqi.gamma is replaced by spec.gamma
  absl::Status Validate() const;
};

struct CarOnHillFqiResult {
  int64_t num_transitions = 0;
  int32_t num_terminated_episodes = 0;    // random episodes that hit a terminal state
  int64_t num_goal_transitions = 0;       // training transitions with true reward +1
  int32_t num_evaluation_states = 0;
  // Index n - 1 for Q_n, n = 1..iterations:
  std::vector<double> average_return;       // over the evaluation initial states
  std::vector<double> success_fraction;     // of those, reaching the +1 region
  std::vector<double> initial_state_return; // from spec.initial_state
  std::vector<FqiIterationSummary> fqi;
  // The final greedy policy's episode from spec.initial_state: states,
  // actions, true rewards (as in car_on_hill::SampleEpisodes), and the state
  // entered by the last step.
  ContinuousEpisode greedy_trajectory;
  State greedy_trajectory_end;
};

// Runs the protocol of the file comment. InvalidArgument on a bad spec or
// options or a reward callback that returns the wrong number of rewards or
// non-finite ones; the callback's own error if it fails; CancelledError if
// `progress` asks to stop (reported once per FQI iteration, phase "fqi").
absl::StatusOr<CarOnHillFqiResult> RunCarOnHillFqi(
    const CarOnHillSpec& spec, const TransitionRewardFunction& reward,
    const CarOnHillFqiOptions& options = {}, const ProgressCallback& progress = {});

}  // namespace crirl::car_on_hill

#endif  // CRIRL_CORE_EVAL_CAR_ON_HILL_FQI_H_
