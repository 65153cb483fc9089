// Maximum-likelihood transition model from demonstrations, thesis eq. (5.2):
// P_hat(s'|s, a) = #(s, a -> s') / #(s, a), the model that ME-IRL, LPAL and
// model-based evaluation use when only expert trajectories are available
// (thesis 5.2, 5.2.1).
//
// Counting follows core/steps/eco_r.cc's ModelBasedBellmanOperator (whose counts
// live inside that operator and only over D): a transition is counted between
// consecutive steps of an episode; the last step of a terminated episode
// moves to the absorbing state; the last step of a truncated episode has no
// known successor and is not counted.
#ifndef CRIRL_CORE_BASELINES_TRANSITION_MODEL_H_
#define CRIRL_CORE_BASELINES_TRANSITION_MODEL_H_

#include <cstdint>
#include <string_view>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/base/types.h"
#include "core/finite/finite_mdp.h"
#include "core/finite/trajectory.h"

namespace crirl {

// What P_hat(.|s, a) is for a pair with no counted transition.
enum class UnvisitedTransition {
  // Stay in s (the default): the model then claims nothing about where the
  // pair leads, and a planner on the model can only gain that pair's own
  // reward there. Needs no absorbing state.
  kSelfLoop,
  // Move to the absorbing state: the episode ends (value 0 afterwards).
  kAbsorbing,
};
std::string_view UnvisitedTransitionName(UnvisitedTransition u);  // "self-loop", "absorbing"

struct TransitionModelOptions {
  // The absorbing state, or -1 for none. Terminated episodes move there after
  // their last step, so it is required (>= 0) when any episode is terminated,
  // and for kAbsorbing. Its row is made absorbing (self-loop, zero reward)
  // whatever the data says.
  int32_t absorbing_state = -1;
  UnvisitedTransition unvisited = UnvisitedTransition::kSelfLoop;
  absl::Status Validate(int32_t num_states) const;
};

struct TransitionModelSummary {
  int64_t counted_transitions = 0;   // (s, a, s') triples counted, incl. terminal ones
  int64_t terminal_transitions = 0;  // last steps of terminated episodes
  int64_t unknown_successors = 0;    // last steps of truncated episodes (not counted)
  int32_t modelled_pairs = 0;        // pairs with at least one counted transition
  int32_t unmodelled_pairs = 0;      // pairs given the UnvisitedTransition rule
  int32_t initial_states = 0;        // distinct first states
  UnvisitedTransition unvisited = UnvisitedTransition::kSelfLoop;
};

struct TransitionModelResult {
  // Transitions, initial distribution (frequency of first states), gamma of
  // the dataset, absorbing_state of the options, reward all zero. Passes
  // FiniteMdp::Validate().
  FiniteMdp mdp;
  // counts(s, a) = number of counted transitions out of (s, a).
  Matrix counts;
  TransitionModelSummary summary;
};

// InvalidArgument for an invalid dataset or options, ids outside
// num_states x num_actions, terminated episodes without an absorbing state,
// or an episode starting in the absorbing state.
absl::StatusOr<TransitionModelResult> EstimateTransitionModel(
    const FiniteDataset& dataset, int32_t num_states, int32_t num_actions,
    const TransitionModelOptions& options = {});

}  // namespace crirl

#endif  // CRIRL_CORE_BASELINES_TRANSITION_MODEL_H_
