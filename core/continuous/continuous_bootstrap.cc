// SolveContinuous with the episode bootstrap (core/steps/bootstrap.h) and the
// interval-valued kNN extension (continuous_crirl.h).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"
#include "core/continuous/continuous_crirl.h"

namespace crirl {
namespace {

// Replicate b solves the episodes ResampleEpisodes(seed, b, N) with the
// options of the full solve, except that what must not move between
// replicates is pinned to the full data's: the RBF grid's range (its
// default is the data's min / max, which a resample shrinks), and the
// held-out diagnostic is skipped (it reports, it does not change the
// reward), and so are the kNN extension and the result's diagnostics
// (ContinuousSolveOutput::kRewardOnly: nothing of them reaches the
// intervals). A sample that appears in several copies (its episode drawn more
// than once) gets the mean of its copies' rewards.
absl::StatusOr<BootstrapIntervals> ContinuousBootstrap(const ContinuousDataset& dataset,
                                                       const ContinuousCrIrlOptions& options,
                                                       const ContinuousCrIrlResult& full,
                                                       const ProgressCallback& progress,
                                                       double lo) {
  ContinuousCrIrlOptions replicate_options = options;
  replicate_options.bootstrap = BootstrapOptions{};
  replicate_options.holdout.folds = 0;
  if (full.summary.rbf.has_value() && options.rbf.lower.size() == 0) {
    replicate_options.rbf.lower = full.summary.rbf->lower;
    replicate_options.rbf.upper = full.summary.rbf->upper;
    replicate_options.rbf.width = full.summary.rbf->width;
  }
  const int32_t num_episodes = static_cast<int32_t>(dataset.episodes.size());
  std::vector<int64_t> offset(dataset.episodes.size() + 1, 0);
  for (size_t e = 0; e < dataset.episodes.size(); ++e) {
    offset[e + 1] = offset[e] + dataset.episodes[e].states.rows();
  }
  const Eigen::Index num_samples = full.reward.size();
  // Replicates of a short solve run without the inner callback
  // (PollReplicatesInside; on 1e4 LQG samples the abandonable calls' threads
  // and copies cost about a third of a replicate).
  const bool poll_inside = PollReplicatesInside(full.summary.seconds);
  auto solve = [&](int32_t, const std::vector<int32_t>& episodes,
                   const ProgressCallback& polled) -> absl::StatusOr<Vector> {
    const ProgressCallback inner = poll_inside ? polled : ProgressCallback();
    ContinuousDataset replicate;
    replicate.state_dim = dataset.state_dim;
    replicate.action_dim = dataset.action_dim;
    replicate.gamma = dataset.gamma;
    replicate.episodes.reserve(episodes.size());
    for (int32_t e : episodes) replicate.episodes.push_back(dataset.episodes[e]);
    // Only the reward at the samples is kept: the replicate stops after the
    // selection (no kNN extension, no result diagnostics).
    CRIRL_ASSIGN_OR_RETURN(ContinuousCrIrlResult r,
                           SolveContinuousWithoutBootstrap(replicate, replicate_options, inner,
                                                           ContinuousSolveOutput::kRewardOnly));
    Vector sum = Vector::Zero(num_samples);
    Vector copies = Vector::Zero(num_samples);
    Eigen::Index j = 0;
    for (int32_t e : episodes) {
      for (int64_t i = offset[e]; i < offset[e + 1]; ++i, ++j) {
        sum(i) += r.reward(j);
        copies(i) += 1.0;
      }
    }
    Vector on_full(num_samples);
    for (Eigen::Index i = 0; i < num_samples; ++i) {
      on_full(i) = copies(i) > 0.0 ? sum(i) / copies(i) : std::numeric_limits<double>::quiet_NaN();
    }
    return on_full;
  };
  return RunBootstrap(options.bootstrap, num_episodes, full.reward, solve, progress, lo, 1.0);
}

}  // namespace

absl::StatusOr<ContinuousCrIrlResult> SolveContinuous(const ContinuousDataset& dataset,
                                                      const ContinuousCrIrlOptions& options,
                                                      const ProgressCallback& progress) {
  const int32_t replicates = options.bootstrap.replicates;
  if (replicates <= 0) return SolveContinuousWithoutBootstrap(dataset, options, progress);
  // The full-data solve takes 1 / (1 + replicates) of the reported progress.
  const double full_share = 1.0 / (1.0 + replicates);
  CRIRL_ASSIGN_OR_RETURN(
      ContinuousCrIrlResult result,
      SolveContinuousWithoutBootstrap(dataset, options, SubProgress(progress, 0.0, full_share)));
  const auto start = std::chrono::steady_clock::now();
  CRIRL_ASSIGN_OR_RETURN(result.bootstrap,
                         ContinuousBootstrap(dataset, options, result, progress, full_share));
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  result.summary.seconds["bootstrap"] = seconds;
  result.summary.seconds["total"] += seconds;
  CRIRL_RETURN_IF_ERROR(ReportProgress(progress, {"done", 1.0, ""}));
  return result;
}

absl::StatusOr<RewardInterval> EvaluateRewardInterval(const KnnRewardModel& model,
                                                      const BootstrapIntervals& bootstrap,
                                                      ConstMatrixRef states, ConstMatrixRef actions,
                                                      std::span<const TransitionEnd> ends) {
  const Eigen::Index n = model.rewards().size();
  if (bootstrap.lower.size() != n || bootstrap.upper.size() != n) {
    return absl::InvalidArgumentError(
        absl::StrCat("bootstrap: ", bootstrap.lower.size(), " support intervals, the model has ",
                     n, " support points"));
  }
  Vector lower(n), upper(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const bool known = std::isfinite(bootstrap.lower(i)) && std::isfinite(bootstrap.upper(i));
    lower(i) = known ? bootstrap.lower(i) : model.rewards()(i);
    upper(i) = known ? bootstrap.upper(i) : model.rewards()(i);
  }
  CRIRL_ASSIGN_OR_RETURN(const KnnRewardModel low, model.WithSupportValues(std::move(lower)));
  CRIRL_ASSIGN_OR_RETURN(const KnnRewardModel high, model.WithSupportValues(std::move(upper)));
  std::vector<TransitionEnd> continues;
  if (ends.empty()) {
    continues.assign(static_cast<size_t>(states.rows()), TransitionEnd::kContinues);
    ends = continues;
  }
  RewardInterval out;
  CRIRL_ASSIGN_OR_RETURN(out.lower, low.EvaluateTransitions(states, actions, ends));
  CRIRL_ASSIGN_OR_RETURN(out.upper, high.EvaluateTransitions(states, actions, ends));
  return out;
}

}  // namespace crirl
