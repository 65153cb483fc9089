#include "core/continuous/continuous_dataset.h"

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"
#include "core/base/validate.h"

namespace crirl {

int64_t ContinuousDataset::NumSteps() const {
  int64_t n = 0;
  for (const auto& e : episodes) n += e.num_steps();
  return n;
}

double DiscountedReturn(const ContinuousEpisode& episode, double gamma) {
  double value = 0.0, discount = 1.0;
  for (Eigen::Index t = 0; t < episode.rewards.size(); ++t) {
    value += discount * episode.rewards(t);
    discount *= gamma;
  }
  return value;
}

bool ContinuousDataset::HasRewards() const {
  if (episodes.empty()) return false;
  for (const auto& e : episodes)
    if (e.rewards.size() != e.num_steps() || e.num_steps() == 0) return false;
  return true;
}

namespace {

// The rows of every episode's `member` (states or actions, `dim` columns),
// stacked in episode order.
Matrix StackRows(const std::vector<ContinuousEpisode>& episodes, int64_t num_steps, int32_t dim,
                 Matrix ContinuousEpisode::*member) {
  Matrix out(num_steps, dim);
  Eigen::Index row = 0;
  for (const auto& e : episodes) {
    out.middleRows(row, e.num_steps()) = e.*member;
    row += e.num_steps();
  }
  return out;
}

}  // namespace

Matrix ContinuousDataset::StackedStates() const {
  return StackRows(episodes, NumSteps(), state_dim, &ContinuousEpisode::states);
}

Matrix ContinuousDataset::StackedActions() const {
  return StackRows(episodes, NumSteps(), action_dim, &ContinuousEpisode::actions);
}

absl::Status ValidateContinuousDataset(const ContinuousDataset& d) {
  CRIRL_RETURN_IF_ERROR(CheckDiscount(d.gamma));
  if (d.state_dim < 1) {
    return absl::InvalidArgumentError(absl::StrCat("state_dim: ", d.state_dim, " must be >= 1"));
  }
  if (d.action_dim < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("action_dim: ", d.action_dim, " must be >= 1"));
  }
  if (d.episodes.empty()) return absl::InvalidArgumentError("episodes: the dataset has no episodes");
  const bool rewards = d.episodes.front().rewards.size() != 0;
  for (size_t i = 0; i < d.episodes.size(); ++i) {
    const auto& e = d.episodes[i];
    const std::string where = absl::StrCat("episodes[", i, "]");
    if (e.states.rows() == 0) {
      return absl::InvalidArgumentError(absl::StrCat(where, ".states: episode has no steps"));
    }
    if (e.states.cols() != d.state_dim) {
      return absl::InvalidArgumentError(absl::StrCat(where, ".states: ", e.states.cols(),
                                                     " columns, expected state_dim = ",
                                                     d.state_dim));
    }
    if (e.actions.cols() != d.action_dim || e.actions.rows() != e.states.rows()) {
      return absl::InvalidArgumentError(absl::StrCat(
          where, ".actions: ", e.actions.rows(), " x ", e.actions.cols(), ", expected ",
          e.states.rows(), " x ", d.action_dim));
    }
    if (!e.states.allFinite()) {
      return absl::InvalidArgumentError(absl::StrCat(where, ".states: NaN or infinite value"));
    }
    if (!e.actions.allFinite()) {
      return absl::InvalidArgumentError(absl::StrCat(where, ".actions: NaN or infinite value"));
    }
    if ((e.rewards.size() != 0) != rewards) {
      return absl::InvalidArgumentError(absl::StrCat(
          where, ".rewards: rewards must be given on every episode or on none"));
    }
    if (rewards && e.rewards.size() != e.states.rows()) {
      return absl::InvalidArgumentError(absl::StrCat(where, ".rewards: ", e.rewards.size(),
                                                     " values for ", e.states.rows(), " steps"));
    }
    if (rewards && !e.rewards.allFinite()) {
      return absl::InvalidArgumentError(absl::StrCat(where, ".rewards: NaN or infinite reward"));
    }
  }
  return absl::OkStatus();
}

}  // namespace crirl
