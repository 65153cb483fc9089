#include "core/baselines/advantage.h"

#include "core/base/status_macros.h"

namespace crirl {

absl::StatusOr<AdvantageResult> ExpertAdvantage(const FiniteMdp& mdp, ConstMatrixRef policy) {
  CRIRL_ASSIGN_OR_RETURN(PolicyEvaluation eval, EvaluatePolicy(mdp, mdp.reward, policy));
  AdvantageResult result;
  result.advantage = eval.q.colwise() - eval.v;
  // Q and V are both zero there already; set it explicitly so round-off in
  // the solve cannot leave a residue in the one row that must be exactly 0.
  if (mdp.absorbing_state >= 0) result.advantage.row(mdp.absorbing_state).setZero();
  result.expected_return = eval.expected_return;
  result.max_advantage = result.advantage.maxCoeff();
  return result;
}

}  // namespace crirl
