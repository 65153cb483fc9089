#include "core/steps/expert_policy.h"

#include <algorithm>
#include <utility>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"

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

absl::StatusOr<ExpertData> PrepareExpertData(const FiniteDataset& dataset,
                                             const Matrix* state_features, double eps,
                                             const std::optional<Vector>& theta,
                                             const BcOptions& bc, OccupancyEstimator occupancy,
                                             const ProgressCallback& progress, Stopwatch* clock,
                                             std::map<std::string, double>* seconds) {
  CRIRL_ASSIGN_OR_RETURN(ExpertPolicy expert,
                         MakeExpertPolicy(dataset, state_features, eps, theta, bc, progress));
  (*seconds)["bc"] = clock->Lap();
  CRIRL_RETURN_IF_ERROR(ReportProgress(progress, {"occupancy", 0.1, ""}));
  VisitedPairs pairs = VisitedPairs::FromDataset(dataset);
  Matrix pi = expert.policy.ProbabilityTable(expert.theta);
  Vector delta = EstimateOccupancy(pairs, dataset, occupancy, pi);
  ScoreMatrix scores = ComputeScores(expert.policy, expert.theta, pairs);
  const int32_t num_actions = dataset.EffectiveNumActions();
  int32_t full = 0;
  for (int32_t s : pairs.states()) {
    if (static_cast<int32_t>(pairs.PairsOfState(s).size()) == num_actions) ++full;
  }
  const int32_t rank_bound =
      std::min(static_cast<int32_t>(scores.active_params.size()), pairs.size() - full);
  (*seconds)["occupancy"] = clock->Lap();
  return ExpertData{std::move(expert), std::move(pairs), std::move(pi),  std::move(delta),
                    std::move(scores), full, rank_bound};
}

void PairIds(const VisitedPairs& pairs, std::vector<int32_t>* states,
             std::vector<int32_t>* actions) {
  states->resize(pairs.size());
  actions->resize(pairs.size());
  for (int32_t j = 0; j < pairs.size(); ++j) {
    (*states)[j] = pairs.state(j);
    (*actions)[j] = pairs.action(j);
  }
}

}  // namespace crirl
