#include "core/expert_policy.h"

#include "absl/strings/str_cat.h"
#include "core/status_macros.h"

namespace crirl {

absl::StatusOr<ExpertPolicy> MakeExpertPolicy(const FiniteDataset& dataset,
                                              const Matrix* state_features, double eps,
                                              const std::optional<Vector>& theta,
                                              const BcOptions& bc,
                                              const ProgressCallback& progress) {
  const int32_t num_states = dataset.EffectiveNumStates();
  const int32_t num_actions = dataset.EffectiveNumActions();
  if (state_features != nullptr && state_features->rows() < num_states) {
    return absl::InvalidArgumentError(
        absl::StrCat("state_features: ", state_features->rows(), " rows but the data needs ",
                     num_states, " states"));
  }
  CRIRL_ASSIGN_OR_RETURN(
      BoltzmannPolicy policy,
      state_features != nullptr
          ? BoltzmannPolicy::Create(*state_features, num_actions, eps)
          : BoltzmannPolicy::CreateTabular(num_states, num_actions, eps));
  CRIRL_RETURN_IF_ERROR(ReportProgress(progress, {"bc", 0.0, ""}));
  if (theta.has_value()) {
    if (theta->size() != policy.num_params()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "theta: size ", theta->size(), " but the policy has ", policy.num_params(),
          " parameters (", num_actions, " actions x ", policy.num_features(), " features)"));
    }
    return ExpertPolicy{std::move(policy), *theta, std::nullopt};
  }
  CRIRL_ASSIGN_OR_RETURN(BcResult fit, FitBoltzmann(policy, SamplesFromDataset(dataset), bc, progress));
  return ExpertPolicy{std::move(policy), std::move(fit.theta), fit.summary};
}

}  // namespace crirl
