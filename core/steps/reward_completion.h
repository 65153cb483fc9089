// Completion of a reward recovered over D to the full table, thesis 4.5
// (end) and 5.2 "Implementation issues": unvisited pairs get a penalty
// (default: the minimum over visited pairs), then the table is translated so
// the absorbing state has zero reward.
#ifndef CRIRL_CORE_STEPS_REWARD_COMPLETION_H_
#define CRIRL_CORE_STEPS_REWARD_COMPLETION_H_

#include <cstdint>
#include <optional>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/base/types.h"
#include "core/finite/visited_pairs.h"

namespace crirl {

struct CompletionOptions {
  // Reward of unvisited pairs before translation; default min over D.
  std::optional<double> unvisited_penalty;
  // The absorbing state, or -1 for none (no translation).
  int32_t absorbing_state = -1;
  absl::Status Validate(int32_t num_states) const;
};

struct CompletionSummary {
  double penalty = 0.0;   // value given to unvisited pairs (before the shift)
  double shift = 0.0;     // subtracted from every entry
  int32_t absorbing_state = -1;
  int64_t num_unvisited = 0;
};

// num_states x num_actions table. The absorbing row is zero for every
// action; shift = the absorbing state's recovered reward (the mean over its
// visited actions) when it is in D, else 0: an absorbing state outside D has
// no recovered reward and takes the value zero directly (docs/algorithm.md).
absl::StatusOr<Matrix> CompleteReward(const VisitedPairs& pairs, ConstVectorRef reward,
                                      int32_t num_states, int32_t num_actions,
                                      const CompletionOptions& options,
                                      CompletionSummary* summary);

}  // namespace crirl

#endif  // CRIRL_CORE_STEPS_REWARD_COMPLETION_H_
