// Reward features over the visited pairs D (ECO-R, PVF) as full
// state-action feature matrices for the model-based baselines (thesis 5.2.1:
// "ECO-R features fed to ME-IRL and LPAL").
#ifndef CRIRL_CORE_BASELINES_PAIR_FEATURES_H_
#define CRIRL_CORE_BASELINES_PAIR_FEATURES_H_

#include <cstdint>

#include "absl/status/statusor.h"
#include "core/base/types.h"
#include "core/finite/visited_pairs.h"

namespace crirl {

// (num_states * num_actions) x p: row s * num_actions + a is psi's row of
// (s, a) when (s, a) is in D, zero otherwise. InvalidArgument when psi does
// not have |D| rows or a pair falls outside num_states x num_actions.
absl::StatusOr<Matrix> ExtendPairFeatures(const VisitedPairs& pairs, ConstMatrixRef psi,
                                          int32_t num_states, int32_t num_actions);

}  // namespace crirl

#endif  // CRIRL_CORE_BASELINES_PAIR_FEATURES_H_
