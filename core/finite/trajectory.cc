#include "core/finite/trajectory.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"
#include "core/base/validate.h"

namespace crirl {

int64_t FiniteDataset::NumSteps() const {
  int64_t n = 0;
  for (const Episode& e : episodes) n += static_cast<int64_t>(e.steps.size());
  return n;
}

bool FiniteDataset::HasRewards() const {
  if (episodes.empty()) return false;
  for (const Episode& e : episodes) {
    for (const Step& s : e.steps) {
      if (!std::isfinite(s.reward)) return false;
    }
  }
  return true;
}

namespace {

// One more than the largest `member` (state or action id) of any step; 0
// for a dataset without steps.
int32_t OnePastLargest(const std::vector<Episode>& episodes, int32_t Step::*member) {
  int32_t m = -1;
  for (const Episode& e : episodes)
    for (const Step& s : e.steps) m = std::max(m, s.*member);
  return m + 1;
}

}  // namespace

int32_t FiniteDataset::EffectiveNumStates() const {
  return num_states > 0 ? num_states : OnePastLargest(episodes, &Step::state);
}

int32_t FiniteDataset::EffectiveNumActions() const {
  return num_actions > 0 ? num_actions : OnePastLargest(episodes, &Step::action);
}

absl::Status ValidateDataset(const FiniteDataset& dataset) {
  CRIRL_RETURN_IF_ERROR(CheckDiscount(dataset.gamma));
  if (dataset.num_states < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("num_states: ", dataset.num_states, " is negative"));
  }
  if (dataset.num_actions < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("num_actions: ", dataset.num_actions, " is negative"));
  }
  if (dataset.episodes.empty()) {
    return absl::InvalidArgumentError("episodes: the dataset has no episodes");
  }
  // Rewards are all-or-nothing; the first step decides which.
  const bool first_has_reward = !std::isnan(
      dataset.episodes.front().steps.empty() ? std::nan("")
                                             : dataset.episodes.front().steps.front().reward);
  for (size_t i = 0; i < dataset.episodes.size(); ++i) {
    const Episode& e = dataset.episodes[i];
    if (e.steps.empty()) {
      return absl::InvalidArgumentError(
          absl::StrCat("episodes[", i, "].steps: episode has no steps"));
    }
    for (size_t t = 0; t < e.steps.size(); ++t) {
      const Step& s = e.steps[t];
      // Built only for an error: this loop runs once per step.
      auto where = [&] { return absl::StrCat("episodes[", i, "].steps[", t, "]"); };
      if (s.state < 0 || (dataset.num_states > 0 && s.state >= dataset.num_states)) {
        return absl::InvalidArgumentError(absl::StrCat(
            where(), ".state: ", s.state, " is out of range [0, ",
            dataset.num_states > 0 ? absl::StrCat(dataset.num_states) : "inf", ")"));
      }
      if (s.action < 0 || (dataset.num_actions > 0 && s.action >= dataset.num_actions)) {
        return absl::InvalidArgumentError(absl::StrCat(
            where(), ".action: ", s.action, " is out of range [0, ",
            dataset.num_actions > 0 ? absl::StrCat(dataset.num_actions) : "inf", ")"));
      }
      if (std::isinf(s.reward)) {
        return absl::InvalidArgumentError(
            absl::StrCat(where(), ".reward: reward is infinite"));
      }
      if (std::isnan(s.reward) == first_has_reward) {
        return absl::InvalidArgumentError(absl::StrCat(
            where(), ".reward: ",
            first_has_reward ? "reward is NaN or missing while earlier steps have rewards"
                             : "reward given while earlier steps have none"));
      }
    }
  }
  return absl::OkStatus();
}

}  // namespace crirl
