// Data model for finite-domain demonstrations.
#ifndef CRIRL_CORE_FINITE_TRAJECTORY_H_
#define CRIRL_CORE_FINITE_TRAJECTORY_H_

#include <cstdint>
#include <limits>
#include <vector>

#include "absl/status/status.h"

namespace crirl {

// One time step of an expert episode: the agent was in `state` and took
// `action`. `reward` is optional (NaN when the data carries no reward; CR-IRL
// never reads it, evaluators may).
struct Step {
  int32_t state = 0;
  int32_t action = 0;
  double reward = std::numeric_limits<double>::quiet_NaN();
};

// An episode in time order. `terminated` is true when the last step entered
// the terminal (absorbing) state (the CSV's `done` = 1 on that step); false
// when the episode was truncated, e.g. by the horizon.
struct Episode {
  std::vector<Step> steps;
  bool terminated = false;
};

// A set of expert episodes on a finite MDP.
struct FiniteDataset {
  // Sizes of the state and action spaces. 0 means "unknown": ids are then
  // only required to be non-negative, and sizes are inferred as max id + 1
  // where needed (the reward cannot be completed on unvisited pairs).
  int32_t num_states = 0;
  int32_t num_actions = 0;
  double gamma = 0.99;  // discount factor in (0, 1]
  std::vector<Episode> episodes;

  // Number of steps over all episodes.
  int64_t NumSteps() const;
  // True if every step carries a finite reward.
  bool HasRewards() const;
  // num_states if known, else max state id + 1 (0 for an empty dataset).
  int32_t EffectiveNumStates() const;
  // num_actions if known, else max action id + 1.
  int32_t EffectiveNumActions() const;
};

// Checks a dataset: gamma in (0, 1], at least one episode, no empty episode,
// non-negative ids below the declared sizes, rewards either absent (NaN) on
// every step or finite on every step. Returns InvalidArgument naming the
// offending field, episode and step, e.g.
// "episodes[3].steps[7].state: 512 is out of range [0, 501)".
absl::Status ValidateDataset(const FiniteDataset& dataset);

}  // namespace crirl

#endif  // CRIRL_CORE_FINITE_TRAJECTORY_H_
