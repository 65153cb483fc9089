#include "core/envs/taxi_expert.h"

#include "absl/strings/str_cat.h"
#include "core/envs/taxi.h"
#include "core/status_macros.h"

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
  std::vector<WeightedPair> targets;
  for (int32_t s = 0; s < kNumGridStates; ++s) {
    const TaxiState ts = Decode(s);
    if (ts.passenger == kPassengerInTaxi || ts.passenger != ts.destination) {
      targets.push_back({s, vi.greedy[s], 1.0});
    }
  }
  CRIRL_ASSIGN_OR_RETURN(BcResult fit, FitBoltzmann(policy, targets, options.fit));
  ex.theta = std::move(fit.theta);
  ex.fit = fit.summary;
  ex.policy = policy.ProbabilityTable(ex.theta);
  CRIRL_ASSIGN_OR_RETURN(PolicyEvaluation pe, EvaluatePolicy(ex.mdp, ex.mdp.reward, ex.policy));
  ex.expert_return = pe.expected_return;
  return ex;
}

}  // namespace crirl::taxi
