// The absorbing state of episodic continuous data in the recovered reward
// (issue 23; thesis 5.4: the recovered rewards "assign non-zero reward ... to
// the absorbing state reached as the car gets to the top of the hill").
//
// CR-IRL's samples D are the visited (s, a) pairs; the absorbing state that a
// terminated episode (done = 1) enters is not among them, so the kNN reward
// (core/knn_reward.h) says nothing about it and a learner that stops at
// terminal states sees the goal as worth nothing. These rules give the
// transitions that end an episode their reward (KnnTerminalRewards):
//
//   kAuthors  the thesis authors' published pipeline: a transition entering
//             the absorbing state gets, in place of R(s, a),
//               (gamma^first_step - gamma^horizon) / (1 - gamma) x r_last,
//             r_last the mean over terminated episodes of the min-max scaled
//             recovered reward of their last step (first_step 20, horizon
//             100, gamma 0.95 in their Car on the Hill scripts); other
//             terminal transitions keep R(s, a). Every continuing step keeps
//             R(s, a), which is >= 0 with the penalised mix (5.3.3).
//   kBest     (beyond the thesis; docs/algorithm.md "Absorbing state") the
//             absorbing state's reward per step r_abs is the model's upper
//             bound (1 with the penalty, max over D without): the expert
//             chose to end every terminated episode there rather than to
//             stay anywhere it had been, and r_abs >= R everywhere is the
//             smallest assumption that makes that choice optimal against
//             every stationary alternative. A terminal state outside the data
//             gets the model's lower bound per step (the thesis's completion
//             of unvisited pairs by the minimum, 5.2 "Implementation
//             issues"). Then every reward, the absorbing state's included, is
//             translated by -r_abs, which leaves the optimal policy unchanged
//             (a constant added to every reward of every state, terminal
//             ones included, adds c / (1 - gamma) to every value) and makes
//             the absorbing state's stream zero, as the finite solver's
//             completion does (reward_completion.h). The terminating
//             transition folds in the discounted stream of its terminal
//             state: continuing R - r_abs (<= 0), absorbing R - r_abs,
//             other terminal R - r_abs + gamma (r_min - r_abs) / (1 - gamma).
//   kNone     no terminal rewards (the model before issue 23).
//
// Data without a terminated episode has no absorbing state: every rule then
// gives no terminal rewards, so such results do not change.
#ifndef CRIRL_CORE_ABSORBING_REWARD_H_
#define CRIRL_CORE_ABSORBING_REWARD_H_

#include <cstdint>
#include <optional>
#include <string_view>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/continuous_dataset.h"
#include "core/knn_reward.h"
#include "core/types.h"

namespace crirl {

enum class AbsorbingRule { kNone, kAuthors, kBest };
// "none" | "authors" | "best".
std::string_view AbsorbingRuleName(AbsorbingRule rule);
absl::StatusOr<AbsorbingRule> ParseAbsorbingRule(std::string_view name);

struct AbsorbingRewardOptions {
  AbsorbingRule rule = AbsorbingRule::kBest;
  // kAuthors only: the window of the absorbing stream (0 <= first_step <=
  // horizon).
  int32_t authors_first_step = 20;
  int32_t authors_horizon = 100;
  // InvalidArgument naming "absorbing.<field>".
  absl::Status Validate() const;
};

// The terminal rewards of `model` (built over the samples of `dataset`,
// episodes stacked in order, model.rewards() the recovered reward there) by
// options.rule; nullopt for kNone or when no episode terminated.
// InvalidArgument when the model's support does not match the dataset's
// sample count, or for kBest with gamma = 1 (the absorbing stream of an
// outside terminal state has no finite discounted value).
absl::StatusOr<std::optional<KnnTerminalRewards>> AbsorbingTerminalRewards(
    const KnnRewardModel& model, const ContinuousDataset& dataset,
    const AbsorbingRewardOptions& options);

}  // namespace crirl

#endif  // CRIRL_CORE_ABSORBING_REWARD_H_
