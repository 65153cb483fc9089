// The "advantage function" baseline of thesis 5.2: the expert's advantage
// A^piE(s, a) = Q^piE(s, a) - V^piE(s) under the true reward, used as a reward
// table. For an optimal expert A <= 0, with equality on the expert's actions
// (and on every other optimal action): the reward that penalises exactly the
// suboptimality of each action.
#ifndef CRIRL_CORE_BASELINES_ADVANTAGE_H_
#define CRIRL_CORE_BASELINES_ADVANTAGE_H_

#include "absl/status/statusor.h"
#include "core/base/types.h"
#include "core/finite/finite_mdp.h"

namespace crirl {

struct AdvantageResult {
  Matrix advantage;              // num_states x num_actions; zero at the absorbing state
  double expected_return = 0.0;  // J(piE) = mu^T V^piE under mdp.reward
  // max_{s,a} A(s, a): <= 0 up to round-off iff piE is greedy w.r.t. its own
  // Q, i.e. optimal; positive values show where it is not.
  double max_advantage = 0.0;
};

// A^pi under mdp.reward by one exact policy evaluation (EvaluatePolicy).
// Errors: those of EvaluatePolicy (InvalidArgument for a bad model or policy,
// FailedPrecondition for a singular system).
absl::StatusOr<AdvantageResult> ExpertAdvantage(const FiniteMdp& mdp, ConstMatrixRef policy);

}  // namespace crirl

#endif  // CRIRL_CORE_BASELINES_ADVANTAGE_H_
