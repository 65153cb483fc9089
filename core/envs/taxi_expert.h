// The Taxi expert of thesis 5.2: the optimal deterministic policy (value
// iteration on the exact model), fitted by maximum likelihood with an
// eps-Boltzmann policy (5.1) over the Taxi features, then sampled.
#ifndef CRIRL_CORE_ENVS_TAXI_EXPERT_H_
#define CRIRL_CORE_ENVS_TAXI_EXPERT_H_

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "core/base/types.h"
#include "core/finite/boltzmann_policy.h"
#include "core/finite/finite_mdp.h"
#include "core/finite/trajectory.h"
#include "core/steps/behavioral_cloning.h"

namespace crirl::taxi {

struct ExpertOptions {
  double eps = 0.0;       // exploration of the eps-Boltzmann expert, [0, 1)
  BcOptions fit;          // the KL fit to the optimal policy (default l2 1e-4)
  absl::Status Validate() const;
};

struct Expert {
  FiniteMdp mdp;
  // An optimal action per state: among ties, the one the features favour
  // (see MakeExpert); ValueIteration's lowest-index choice off the fitted
  // states.
  std::vector<int32_t> optimal_actions;
  double optimal_return = 0.0;           // mu^T V* of the deterministic optimum
  Matrix features;                       // Features() unless given
  Vector theta;                          // fitted expert parameters
  double eps = 0.0;
  Matrix policy;                         // pi_theta,eps table (kNumStates x kNumActions)
  double expert_return = 0.0;            // exact mu^T V^pi of the expert
  // min over the fitted states of pi(a* | s) (the notes' check that the
  // features represent the optimal policy: >= 0.95 with Features()).
  double min_greedy_probability = 0.0;
  BcSummary fit;
};

// Fits the expert on every reachable state (passenger in the taxi or waiting
// at a location other than its destination), each with weight 1, to a
// deterministic optimal policy whose ties are broken by a first fit to the
// uniform distribution over each state's optimal actions.
absl::StatusOr<Expert> MakeExpert(const ExpertOptions& options = {});
// The same with other policy features (kNumStates rows).
absl::StatusOr<Expert> MakeExpert(const ExpertOptions& options, Matrix features);

}  // namespace crirl::taxi

#endif  // CRIRL_CORE_ENVS_TAXI_EXPERT_H_
