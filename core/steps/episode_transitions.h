// The transitions of finite episodes, walked once for the two estimators of
// P_hat (5.2): the model-based ECO-R operator (4.12, eco_r.h) and the
// transition-model baseline (core/baselines/transition_model.h). A step
// moves to the next step's state; the last step of a terminated episode
// (done = 1) moves to the absorbing state; the last step of a truncated one
// has no known successor.
#ifndef CRIRL_CORE_STEPS_EPISODE_TRANSITIONS_H_
#define CRIRL_CORE_STEPS_EPISODE_TRANSITIONS_H_

#include <cstddef>
#include <cstdint>
#include <type_traits>

#include "absl/status/status.h"
#include "core/finite/trajectory.h"

namespace crirl {

// The successor of a step that is not a state id (ids are >= 0).
inline constexpr int32_t kAbsorbedSuccessor = -1;   // terminated episode's last step
inline constexpr int32_t kUnknownSuccessor = -2;    // truncated episode's last step

// Calls visit(episode, t, step, successor) for every step of every episode,
// in order; `successor` is the next step's state, kAbsorbedSuccessor or
// kUnknownSuccessor. When visit returns an absl::Status, the first error
// ends the walk and is returned (OK otherwise); when it returns nothing,
// neither does this.
template <typename Visit>
auto ForEachTransition(const FiniteDataset& dataset, const Visit& visit) {
  using Result = std::invoke_result_t<const Visit&, size_t, size_t, const Step&, int32_t>;
  for (size_t i = 0; i < dataset.episodes.size(); ++i) {
    const Episode& e = dataset.episodes[i];
    for (size_t t = 0; t < e.steps.size(); ++t) {
      const int32_t successor = t + 1 < e.steps.size() ? e.steps[t + 1].state
                                : e.terminated        ? kAbsorbedSuccessor
                                                      : kUnknownSuccessor;
      if constexpr (std::is_void_v<Result>) {
        visit(i, t, e.steps[t], successor);
      } else if (absl::Status st = visit(i, t, e.steps[t], successor); !st.ok()) {
        return st;
      }
    }
  }
  if constexpr (!std::is_void_v<Result>) return absl::OkStatus();
}

}  // namespace crirl

#endif  // CRIRL_CORE_STEPS_EPISODE_TRANSITIONS_H_
