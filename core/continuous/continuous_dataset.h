// Data model for continuous-domain demonstrations (thesis 4.3.3, 5.3, 5.4).
#ifndef CRIRL_CORE_CONTINUOUS_CONTINUOUS_DATASET_H_
#define CRIRL_CORE_CONTINUOUS_CONTINUOUS_DATASET_H_

#include <cstdint>
#include <vector>

#include "absl/status/status.h"
#include "core/base/types.h"

namespace crirl {

// One episode: states (T x state_dim), actions (T x action_dim), optional
// rewards (size T, or empty when the data has none). `terminated` is true
// when the last step entered a terminal state (done = 1 on that step).
struct ContinuousEpisode {
  Matrix states;
  Matrix actions;
  Vector rewards;  // empty or size T
  bool terminated = false;
  int64_t num_steps() const { return states.rows(); }
};

// A borrowed view of one episode's values, row-major (as a file holds
// them): what a reader that does not keep the dataset hands over.
struct ContinuousEpisodeRows {
  int64_t num_steps = 0;
  const double* states = nullptr;   // num_steps x state_dim
  const double* actions = nullptr;  // num_steps x action_dim
  const double* rewards = nullptr;  // num_steps values, or null: no rewards
  bool terminated = false;
};

// sum_t gamma^t r_t over the episode's rewards (0 when it carries none).
double DiscountedReturn(const ContinuousEpisode& episode, double gamma);

struct ContinuousDataset {
  int32_t state_dim = 0;
  int32_t action_dim = 0;
  double gamma = 0.99;  // (0, 1]
  std::vector<ContinuousEpisode> episodes;

  int64_t NumSteps() const;
  bool HasRewards() const;  // every episode carries rewards
  // All states stacked (NumSteps() x state_dim), episodes in order.
  Matrix StackedStates() const;
  Matrix StackedActions() const;
};

// gamma in (0, 1], dims >= 1, at least one episode, no empty episode,
// matrix shapes consistent with the dims, all values finite, rewards on all
// episodes or none. InvalidArgument naming the field, e.g.
// "episodes[2].states: 5 columns, expected state_dim = 1".
absl::Status ValidateContinuousDataset(const ContinuousDataset& dataset);

}  // namespace crirl

#endif  // CRIRL_CORE_CONTINUOUS_CONTINUOUS_DATASET_H_
