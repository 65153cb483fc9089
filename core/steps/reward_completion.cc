#include "core/steps/reward_completion.h"

#include <cmath>

#include "absl/strings/str_cat.h"

namespace crirl {

absl::Status CompletionOptions::Validate(int32_t num_states) const {
  if (unvisited_penalty.has_value() && !std::isfinite(*unvisited_penalty)) {
    return absl::InvalidArgumentError("completion.unvisited_penalty: must be finite");
  }
  if (absorbing_state < -1 || absorbing_state >= num_states) {
    return absl::InvalidArgumentError(
        absl::StrCat("completion.absorbing_state: ", absorbing_state,
                     " is out of range [-1, ", num_states, ")"));
  }
  return absl::OkStatus();
}

absl::StatusOr<Matrix> CompleteReward(const VisitedPairs& pairs, ConstVectorRef reward,
                                      int32_t num_states, int32_t num_actions,
                                      const CompletionOptions& options,
                                      CompletionSummary* summary) {
  if (absl::Status st = options.Validate(num_states); !st.ok()) return st;
  if (reward.size() != pairs.size() || pairs.size() == 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "reward: size ", reward.size(), " does not match |D| = ", pairs.size()));
  }
  const double penalty = options.unvisited_penalty.value_or(reward.minCoeff());
  Matrix table = Matrix::Constant(num_states, num_actions, penalty);
  for (int32_t j = 0; j < pairs.size(); ++j) {
    if (pairs.state(j) >= num_states || pairs.action(j) >= num_actions) {
      return absl::InvalidArgumentError(absl::StrCat("pairs[", j, "]: (", pairs.state(j), ", ",
                                                     pairs.action(j),
                                                     ") is outside the table"));
    }
    table(pairs.state(j), pairs.action(j)) = reward(j);
  }
  double shift = 0.0;
  if (options.absorbing_state >= 0) {
    const auto& js = pairs.PairsOfState(options.absorbing_state);
    // An absorbing state outside D has no recovered reward: its reward is
    // zero by definition (V = 0 there), so nothing needs translating.
    if (!js.empty()) {
      for (int32_t j : js) shift += reward(j);
      shift /= static_cast<double>(js.size());
    }
    table.array() -= shift;
    table.row(options.absorbing_state).setZero();
  }
  if (summary != nullptr) {
    summary->penalty = penalty;
    summary->shift = shift;
    summary->absorbing_state = options.absorbing_state;
    summary->num_unvisited = static_cast<int64_t>(num_states) * num_actions - pairs.size();
  }
  return table;
}

}  // namespace crirl
