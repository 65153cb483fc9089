#include "core/continuous/absorbing_reward.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"

namespace crirl {

std::string_view AbsorbingRuleName(AbsorbingRule rule) {
  switch (rule) {
    case AbsorbingRule::kNone:
      return "none";
    case AbsorbingRule::kAuthors:
      return "authors";
    case AbsorbingRule::kBest:
      return "best";
    case AbsorbingRule::kEcoR:
      return "eco-r";
  }
  return "none";
}

absl::StatusOr<AbsorbingRule> ParseAbsorbingRule(std::string_view name) {
  for (AbsorbingRule r : {AbsorbingRule::kNone, AbsorbingRule::kAuthors, AbsorbingRule::kBest,
                          AbsorbingRule::kEcoR}) {
    if (name == AbsorbingRuleName(r)) return r;
  }
  return absl::InvalidArgumentError(
      absl::StrCat("absorbing: unknown rule '", std::string(name), "' (expected none, authors, best or eco-r)"));
}

absl::Status AbsorbingRewardOptions::Validate() const {
  if (authors_first_step < 0) {
    return absl::InvalidArgumentError(absl::StrCat("absorbing.authors_first_step: ",
                                                   authors_first_step, " must be >= 0"));
  }
  if (authors_horizon < authors_first_step) {
    return absl::InvalidArgumentError(
        absl::StrCat("absorbing.authors_horizon: ", authors_horizon,
                     " must be >= authors_first_step (", authors_first_step, ")"));
  }
  if (!(margin >= 0.0) || !std::isfinite(margin)) {
    return absl::InvalidArgumentError(
        absl::StrCat("absorbing.margin: ", margin, " must be finite and >= 0"));
  }
  return absl::OkStatus();
}

absl::StatusOr<std::optional<KnnTerminalRewards>> AbsorbingTerminalRewards(
    const KnnRewardModel& model, const ContinuousDataset& dataset,
    const AbsorbingRewardOptions& options) {
  CRIRL_RETURN_IF_ERROR(options.Validate());
  if (model.num_support() != dataset.NumSteps()) {
    return absl::InvalidArgumentError(
        absl::StrCat("model: ", model.num_support(), " support pairs, expected the dataset's ",
                     dataset.NumSteps(), " samples"));
  }
  if (options.rule == AbsorbingRule::kNone) return std::nullopt;
  // Indices of the last steps of terminated episodes.
  double last_sum = 0.0;
  int64_t num_terminated = 0;
  int64_t row = 0;
  const Vector& r = model.rewards();
  const double lo = r.minCoeff();
  const double span = r.maxCoeff() - lo;
  for (const ContinuousEpisode& e : dataset.episodes) {
    row += e.num_steps();
    if (!e.terminated) continue;
    ++num_terminated;
    last_sum += span > 0.0 ? (r(row - 1) - lo) / span : 0.0;
  }
  if (num_terminated == 0) return std::nullopt;
  const double gamma = dataset.gamma;
  KnnTerminalRewards t;
  if (options.rule == AbsorbingRule::kAuthors) {
    // sum_{t = first}^{horizon - 1} gamma^t (= horizon - first when gamma = 1).
    const double window =
        gamma < 1.0 ? (std::pow(gamma, options.authors_first_step) -
                       std::pow(gamma, options.authors_horizon)) /
                          (1.0 - gamma)
                    : static_cast<double>(options.authors_horizon - options.authors_first_step);
    t.absorbing_constant = window * last_sum / static_cast<double>(num_terminated);
    t.absorbing_replaces_pair_reward = true;
    return t;
  }
  if (!(gamma < 1.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("absorbing: rule '", std::string(AbsorbingRuleName(options.rule)),
                     "' needs gamma < 1 (a terminal state outside the data has no finite "
                     "discounted value at gamma = 1); use 'authors' or 'none'"));
  }
  double r_abs = model.value_upper_bound() +
                 options.margin * (model.value_upper_bound() - model.value_lower_bound());
  if (options.rule == AbsorbingRule::kEcoR) {
    // The recovered value 0 at the absorbing sample, through the model's map.
    const KnnPenaltyOptions& p = model.options().penalty;
    r_abs = p.enabled ? p.alpha * (span > 0.0 ? std::clamp(-lo / span, 0.0, 1.0) : 0.0) +
                            (1.0 - p.alpha)
                      : 0.0;
  }
  const double r_min = model.value_lower_bound();
  t.continuing_offset = -r_abs;
  t.absorbing_constant = 0.0;  // gamma (r_abs - r_abs) / (1 - gamma)
  t.other_terminal_constant = gamma * (r_min - r_abs) / (1.0 - gamma);
  return t;
}

}  // namespace crirl
