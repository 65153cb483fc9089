#include "core/envs/taxi_expert.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"
#include "core/envs/taxi.h"

namespace crirl::taxi {

absl::Status ExpertOptions::Validate() const {
  if (!(eps >= 0.0 && eps < 1.0)) {
    return absl::InvalidArgumentError(absl::StrCat("eps: ", eps, " is outside [0, 1)"));
  }
  return fit.Validate();
}

absl::StatusOr<Expert> MakeExpert(const ExpertOptions& options) {
  return MakeExpert(options, Features());
}

absl::StatusOr<Expert> MakeExpert(const ExpertOptions& options, Matrix features) {
  CRIRL_RETURN_IF_ERROR(options.Validate());
  if (features.rows() != kNumStates) {
    return absl::InvalidArgumentError(absl::StrCat("features: ", features.rows(),
                                                   " rows, expected ", kNumStates));
  }
  Expert ex;
  ex.mdp = Mdp();
  ex.features = std::move(features);
  ex.eps = options.eps;
  CRIRL_ASSIGN_OR_RETURN(ValueIterationResult vi, ValueIteration(ex.mdp, ex.mdp.reward));
  ex.optimal_actions = vi.greedy;
  ex.optimal_return = ex.mdp.initial.dot(vi.v);
  CRIRL_ASSIGN_OR_RETURN(BoltzmannPolicy policy,
                         BoltzmannPolicy::Create(ex.features, kNumActions, options.eps));
  // The optimal policy is not unique: many states have two shortest-path
  // moves. Breaking ties by action index (ValueIteration's greedy) can ask
  // for a policy the features cannot represent (e.g. north at (1,1) but
  // south at (1,2) for the same direction to the target, because of the
  // walls), so the fit goes in two steps: fit the uniform distribution over
  // each state's optimal actions, then break each tie by that fit's
  // preference and fit the resulting deterministic optimal policy.
  std::vector<int32_t> states;
  std::vector<std::vector<int32_t>> optimal_sets;
  std::vector<WeightedPair> soft;
  for (int32_t s = 0; s < kNumGridStates; ++s) {
    const TaxiState ts = Decode(s);
    if (ts.passenger != kPassengerInTaxi && ts.passenger == ts.destination) continue;
    const double best = vi.q.row(s).maxCoeff();
    std::vector<int32_t> set;
    for (int32_t a = 0; a < kNumActions; ++a) {
      if (vi.q(s, a) >= best - 1e-9 * (1.0 + std::abs(best))) set.push_back(a);
    }
    for (int32_t a : set) soft.push_back({s, a, 1.0 / static_cast<double>(set.size())});
    states.push_back(s);
    optimal_sets.push_back(std::move(set));
  }
  CRIRL_ASSIGN_OR_RETURN(BcResult soft_fit, FitBoltzmann(policy, soft, options.fit));
  const Matrix soft_policy = policy.ProbabilityTable(soft_fit.theta);
  std::vector<WeightedPair> targets;
  for (size_t i = 0; i < states.size(); ++i) {
    int32_t choice = optimal_sets[i][0];
    for (int32_t a : optimal_sets[i]) {
      if (soft_policy(states[i], a) > soft_policy(states[i], choice)) choice = a;
    }
    ex.optimal_actions[states[i]] = choice;
    targets.push_back({states[i], choice, 1.0});
  }
  CRIRL_ASSIGN_OR_RETURN(BcResult fit, FitBoltzmann(policy, targets, options.fit));
  ex.theta = std::move(fit.theta);
  ex.fit = fit.summary;
  ex.policy = policy.ProbabilityTable(ex.theta);
  ex.min_greedy_probability = 1.0;
  for (const WeightedPair& t : targets) {
    ex.min_greedy_probability = std::min(ex.min_greedy_probability, ex.policy(t.state, t.action));
  }
  CRIRL_ASSIGN_OR_RETURN(PolicyEvaluation pe, EvaluatePolicy(ex.mdp, ex.mdp.reward, ex.policy));
  ex.expert_return = pe.expected_return;
  return ex;
}

}  // namespace crirl::taxi
