// Core results -> the stored result of a job (diagnostics with the summary
// JSON built once, theta, visited rewards, the finite reward table or the
// continuous kNN reward model), and the stored model back to core.
#ifndef CRIRL_PROTO_CONVERT_STORED_RESULT_H_
#define CRIRL_PROTO_CONVERT_STORED_RESULT_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/continuous/continuous_crirl.h"
#include "core/continuous/knn_reward.h"
#include "core/crirl.h"
#include "crirl/v1/crirl.pb.h"
#include "crirl/v1/store.pb.h"

namespace crirl::convert {

v1::store::StoredResult ToStoredResult(const std::string& job_id, const CrIrlResult& result);
v1::store::StoredResult ToStoredResult(const std::string& job_id,
                                       const ContinuousCrIrlResult& result);

// Bootstrap intervals <-> their wire form (ResultHeader.bootstrap). Finite
// results carry one BootstrapInterval per visited pair (pair_state /
// pair_action give their ids; null = the continuous form, the per-support
// lists lower / upper / visited). The inverse reads either form; values
// round-trip bit for bit.
v1::BootstrapResult ToBootstrapProto(const BootstrapIntervals& bootstrap,
                                     const std::vector<int32_t>* pair_state,
                                     const std::vector<int32_t>* pair_action);
BootstrapIntervals FromBootstrapProto(const v1::BootstrapResult& bootstrap);

// Rebuilds the kNN reward model of a stored result (DataLoss if the stored
// fields are inconsistent).
absl::StatusOr<KnnRewardModel> ToKnnRewardModel(const v1::ContinuousRewardModel& model);

}  // namespace crirl::convert

#endif  // CRIRL_PROTO_CONVERT_STORED_RESULT_H_
