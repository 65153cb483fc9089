// The one place where wire/storage protobuf messages meet core types
// (core never sees a message type). Validation errors are InvalidArgument
// naming the field as the client wrote it, e.g. "header.gamma: 1.5 is outside
// (0, 1]" or "chunk.finite_steps[3].state: 512 is out of range [0, 501)".
#ifndef CRIRL_PROTO_CONVERT_CONVERT_H_
#define CRIRL_PROTO_CONVERT_CONVERT_H_

#include <cstdint>
#include <string>
#include <unordered_set>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/continuous_crirl.h"
#include "core/continuous_dataset.h"
#include "core/knn_reward.h"
#include "core/crirl.h"
#include "core/trajectory.h"
#include "core/types.h"
#include "crirl/v1/crirl.pb.h"
#include "crirl/v1/store.pb.h"
#include "google/protobuf/message_lite.h"

namespace crirl::convert {

// Checks a dataset header on its own (domain set, sizes > 0, feature rows
// consistent, gamma in (0, 1], horizon >= 0, absorbing state in range).
absl::Status ValidateHeader(const v1::DatasetHeader& header);

// Incrementally builds the canonical DatasetContent of an upload: checks every
// step against the header as it arrives (ids in range, dims, finite values,
// episode/time order: t = 0, 1, ... within an episode, an episode id may not
// reappear after another, done only on the last step of an episode,
// rewards on every step or none), renumbers episodes 0, 1, ..., and counts
// bytes so the caller can enforce a size limit.
class DatasetBuilder {
 public:
  // InvalidArgument if the header is invalid.
  static absl::StatusOr<DatasetBuilder> Create(const v1::DatasetHeader& header);
  // Appends a chunk; the first error sticks (later calls return it again).
  absl::Status Add(const v1::StepChunk& chunk);
  int64_t num_steps() const;
  int64_t num_episodes() const;
  // Serialized size so far (bytes).
  int64_t size_bytes() const;
  // Finishes: InvalidArgument if no steps. Fills `id` ("sha256:<hex>" of the
  // deterministic serialisation of the content) and the DatasetInfo counts.
  absl::StatusOr<v1::store::DatasetContent> Finish(v1::DatasetInfo* info);

 private:
  DatasetBuilder() = default;
  absl::Status AddFinite(const v1::StepChunk& chunk);
  absl::Status AddContinuous(const v1::StepChunk& chunk);
  // Episode/time-order checks shared by both step kinds; `field` names the
  // step ("chunk.finite_steps[3]"). Returns the renumbered episode id.
  absl::StatusOr<int64_t> CheckOrder(const std::string& field, int64_t episode, int32_t t,
                                     bool has_reward, bool done);
  void CountStep(const google::protobuf::MessageLite& step);

  v1::store::DatasetContent content_;
  absl::Status error_;
  int64_t last_episode_ = -1;  // the client's id of the current episode
  int64_t episodes_ = 0;
  int32_t expected_t_ = 0;
  bool last_done_ = false;
  int have_reward_ = -1;  // -1 unknown, 0 none, 1 all
  bool finite_ = true;
  bool finished_ = false;
  int64_t num_steps_ = 0;
  int64_t size_bytes_ = 0;
  std::unordered_set<int64_t> seen_episodes_;  // client ids of closed episodes
};

// sha-256 of `bytes` as "sha256:<64 lowercase hex>".
std::string ContentId(const std::string& bytes);

// The deterministic serialisation of `message` (map entries sorted by key),
// so equal messages give equal bytes whatever the map insertion order. Used
// for content ids and for comparing job specs (request_id idempotency).
std::string SerializeDeterministic(const google::protobuf::MessageLite& message);

// Content -> core datasets (content must have passed DatasetBuilder).
absl::StatusOr<FiniteDataset> ToFiniteDataset(const v1::store::DatasetContent& content);
absl::StatusOr<ContinuousDataset> ToContinuousDataset(const v1::store::DatasetContent& content);
// The header's state features as a num_states x F matrix, or an empty
// matrix when the header has none.
Matrix StateFeatures(const v1::FiniteDomain& domain);

// Job spec -> core options for a finite dataset: InvalidArgument naming
// "spec.<field>" for values out of range or a policy kind that does not fit
// the domain.
absl::StatusOr<CrIrlOptions> ToFiniteOptions(const v1::JobSpec& spec,
                                             const v1::DatasetHeader& header);

// Core result -> stored result (summary JSON, diagnostics, theta, visited
// rewards, table rows).
v1::store::StoredResult ToStoredResult(const std::string& job_id, const CrIrlResult& result);

// Finite reward lookup for EvaluateReward: InvalidArgument naming
// "states[i]" / "actions[i]" for out-of-range ids or mismatched lengths.
absl::StatusOr<Vector> EvaluateFinite(const v1::store::StoredResult& result,
                                      const v1::EvaluateRewardRequest& request);

// Job spec -> core options for a continuous dataset. gaussian_linear (or no
// policy): sigma = per-action standard deviations (empty = 1), covariance
// diag(sigma^2); knn fields at 0 take the defaults (neighbors 2, bandwidths 4,
// penalty neighbors 5, alpha 0.5). InvalidArgument naming "spec.<field>".
absl::StatusOr<ContinuousCrIrlOptions> ToContinuousOptions(const v1::JobSpec& spec,
                                                           const v1::DatasetHeader& header);

// Continuous core result -> stored result (diagnostics, theta, and the
// kNN reward model in `header.continuous_model`).
v1::store::StoredResult ToStoredResult(const std::string& job_id,
                                       const ContinuousCrIrlResult& result);

// Rebuilds the kNN reward model of a stored result (DataLoss if the stored
// fields are inconsistent).
absl::StatusOr<KnnRewardModel> ToKnnRewardModel(const v1::ContinuousRewardModel& model);

// Continuous reward at the request's query points (row-major query_states /
// query_actions). InvalidArgument naming the field for wrong lengths or
// non-finite values.
absl::StatusOr<Vector> EvaluateContinuous(const v1::store::StoredResult& result,
                                          const v1::EvaluateRewardRequest& request);

}  // namespace crirl::convert

#endif  // CRIRL_PROTO_CONVERT_CONVERT_H_
