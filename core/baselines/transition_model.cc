#include "core/baselines/transition_model.h"

#include <map>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"
#include "core/steps/episode_transitions.h"

namespace crirl {

std::string_view UnvisitedTransitionName(UnvisitedTransition u) {
  return u == UnvisitedTransition::kAbsorbing ? "absorbing" : "self-loop";
}

absl::Status TransitionModelOptions::Validate(int32_t num_states) const {
  if (absorbing_state < -1 || absorbing_state >= num_states) {
    return absl::InvalidArgumentError(absl::StrCat("absorbing_state: ", absorbing_state,
                                                   " is out of range [-1, ", num_states, ")"));
  }
  if (unvisited == UnvisitedTransition::kAbsorbing && absorbing_state < 0) {
    return absl::InvalidArgumentError(
        "unvisited: 'absorbing' needs an absorbing_state >= 0");
  }
  return absl::OkStatus();
}

absl::StatusOr<TransitionModelResult> EstimateTransitionModel(
    const FiniteDataset& dataset, int32_t num_states, int32_t num_actions,
    const TransitionModelOptions& options) {
  CRIRL_RETURN_IF_ERROR(ValidateDataset(dataset));
  if (num_states <= 0 || num_actions <= 0) {
    return absl::InvalidArgumentError(absl::StrCat("num_states x num_actions: ", num_states,
                                                   " x ", num_actions, " must be positive"));
  }
  if (dataset.EffectiveNumStates() > num_states || dataset.EffectiveNumActions() > num_actions) {
    return absl::InvalidArgumentError(absl::StrCat(
        "dataset: needs ", dataset.EffectiveNumStates(), " states and ",
        dataset.EffectiveNumActions(), " actions, the model has ", num_states, " x ",
        num_actions));
  }
  CRIRL_RETURN_IF_ERROR(options.Validate(num_states));
  const int32_t absorbing = options.absorbing_state;

  TransitionModelResult result;
  TransitionModelSummary& sum = result.summary;
  sum.unvisited = options.unvisited;
  const int64_t num_pairs = static_cast<int64_t>(num_states) * num_actions;
  std::vector<std::map<int32_t, double>> next(num_pairs);
  result.counts = Matrix::Zero(num_states, num_actions);
  Vector initial = Vector::Zero(num_states);
  CRIRL_RETURN_IF_ERROR(ForEachTransition(dataset, [&](size_t i, size_t t, const Step& step,
                                                       int32_t successor) -> absl::Status {
    if (t == 0) {
      if (step.state == absorbing) {
        return absl::InvalidArgumentError(absl::StrCat(
            "episodes[", i, "]: starts in the absorbing state ", absorbing));
      }
      initial(step.state) += 1.0;
    }
    if (successor == kUnknownSuccessor) {
      ++sum.unknown_successors;
      return absl::OkStatus();
    }
    if (successor == kAbsorbedSuccessor) {
      if (absorbing < 0) {
        return absl::InvalidArgumentError(absl::StrCat(
            "absorbing_state: episodes[", i, "] is terminated but no absorbing state "
            "was given to move to"));
      }
      successor = absorbing;
      ++sum.terminal_transitions;
    }
    const int32_t s = step.state, a = step.action;
    next[static_cast<int64_t>(s) * num_actions + a][successor] += 1.0;
    result.counts(s, a) += 1.0;
    ++sum.counted_transitions;
    return absl::OkStatus();
  }));

  FiniteMdp& mdp = result.mdp;
  mdp.num_states = num_states;
  mdp.num_actions = num_actions;
  mdp.gamma = dataset.gamma;
  mdp.reward = Matrix::Zero(num_states, num_actions);
  mdp.absorbing_state = absorbing;
  mdp.initial = initial / static_cast<double>(dataset.episodes.size());
  for (int32_t s = 0; s < num_states; ++s) sum.initial_states += initial(s) > 0.0 ? 1 : 0;
  mdp.transitions.resize(num_pairs);
  for (int32_t s = 0; s < num_states; ++s) {
    for (int32_t a = 0; a < num_actions; ++a) {
      const int64_t i = static_cast<int64_t>(s) * num_actions + a;
      auto& row = mdp.transitions[i];
      if (s == absorbing) {
        row = {{absorbing, 1.0}};
        continue;
      }
      const double total = result.counts(s, a);
      if (total == 0.0) {
        ++sum.unmodelled_pairs;
        row = {{options.unvisited == UnvisitedTransition::kAbsorbing ? absorbing : s, 1.0}};
        continue;
      }
      ++sum.modelled_pairs;
      row.reserve(next[i].size());
      for (const auto& [sp, count] : next[i]) row.emplace_back(sp, count / total);
    }
  }
  CRIRL_RETURN_IF_ERROR(mdp.Validate());
  return result;
}

}  // namespace crirl
