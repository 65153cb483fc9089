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
//             absorbing state's reward per step is
//               r_abs = r_max + margin (r_max - r_min),
//             r_max, r_min the model's bounds (1 and 0 with the penalty, the
//             max and min over D without): the expert chose to end every
//             terminated episode there rather than to stay anywhere it had
//             been, and r_abs >= R everywhere (margin 0) is the smallest
//             assumption that makes that choice optimal against every
//             stationary alternative; margin > 0 makes it strictly better,
//             so that every continuing step costs at least margin x the
//             model's range and the choice does not hang on the noise of the
//             recovered values (margin 1, the default, measured in
//             docs/results.md). A terminal state outside the data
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
//             (The shifted absorbing stream is 0, so with margin > 0 the
//             absorbing transition is R - r_abs too: every continuing step
//             is then worse than stopping.)
//   kEcoR     the value the model-free ECO-R step itself gives the absorbing
//             state when it is added as a sample (docs/algorithm.md
//             "Absorbing state"): no action is taken there, so its score is
//             0, its Q value is unconstrained by ECO-Q (4.9), and its shaped
//             reward Q(abs) - V(abs) (4.14) is 0 for every ECO-R basis vector
//             (V(abs) = Q(abs): the state has one "action"). Its occupancy
//             (gamma^{T+1} / (1 - gamma) per terminated episode) is the
//             largest of any sample, so its density term is maximal. Per step:
//             r_abs = alpha clamp((0 - r_min) / (r_max - r_min)) + (1 - alpha)
//             with the penalty, 0 without; then translated as kBest.
//   kNone     no terminal rewards (the model before issue 23).
//
// Data without a terminated episode has no absorbing state: every rule then
// gives no terminal rewards, so such results do not change.
#ifndef CRIRL_CORE_CONTINUOUS_ABSORBING_REWARD_H_
#define CRIRL_CORE_CONTINUOUS_ABSORBING_REWARD_H_

#include <cstdint>
#include <optional>
#include <string_view>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/continuous/continuous_dataset.h"
#include "core/continuous/knn_reward.h"
#include "core/base/types.h"

namespace crirl {

enum class AbsorbingRule { kNone, kAuthors, kBest, kEcoR };
// "none" | "authors" | "best" | "eco-r".
std::string_view AbsorbingRuleName(AbsorbingRule rule);
absl::StatusOr<AbsorbingRule> ParseAbsorbingRule(std::string_view name);

struct AbsorbingRewardOptions {
  AbsorbingRule rule = AbsorbingRule::kBest;
  // kAuthors only: the window of the absorbing stream (0 <= first_step <=
  // horizon).
  int32_t authors_first_step = 20;
  int32_t authors_horizon = 100;
  // kBest only: r_abs = r_max + margin (r_max - r_min), margin >= 0.
  double margin = 1.0;
  // InvalidArgument naming "absorbing.<field>".
  absl::Status Validate() const;
};

// The terminal rewards of `model` (built over the samples of `dataset`,
// episodes stacked in order, model.rewards() the recovered reward there) by
// options.rule; nullopt for kNone or when no episode terminated.
// InvalidArgument when the model's support does not match the dataset's
// sample count, or for kBest / kEcoR with gamma = 1 (the absorbing stream of an
// outside terminal state has no finite discounted value).
absl::StatusOr<std::optional<KnnTerminalRewards>> AbsorbingTerminalRewards(
    const KnnRewardModel& model, const ContinuousDataset& dataset,
    const AbsorbingRewardOptions& options);

}  // namespace crirl

#endif  // CRIRL_CORE_CONTINUOUS_ABSORBING_REWARD_H_
