// Reward queries on a succeeded job's stored result (EvaluateReward): finite
// table lookups, or the continuous kNN reward model (thesis 4.3.3) at query
// points. The kNN model (its kd-tree and normalisers) is built once per job
// and kept in a small cache, so a client that evaluates in many small
// batches pays the O(n log n) build once.
#ifndef CRIRL_SERVER_JOBS_REWARD_EVALUATOR_H_
#define CRIRL_SERVER_JOBS_REWARD_EVALUATOR_H_

#include <cstddef>
#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <utility>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "core/base/types.h"
#include "core/continuous/continuous_crirl.h"
#include "core/continuous/knn_reward.h"
#include "crirl/v1/crirl.pb.h"
#include "crirl/v1/store.pb.h"

namespace crirl::jobs {

class RewardEvaluator {
 public:
  // Keeps the kNN models of the `cache_size` most recently built jobs.
  explicit RewardEvaluator(size_t cache_size = 8) : cache_size_(cache_size) {}

  // The rewards of the request's (state, action) pairs under the stored
  // result of job `job_id`. InvalidArgument naming the field for a query of
  // the wrong kind, wrong lengths, out-of-range ids or non-finite values;
  // FailedPrecondition when the result has no reward of the queried kind;
  // DataLoss when the stored result is inconsistent.
  absl::StatusOr<Vector> Evaluate(const std::string& job_id,
                                  const v1::store::StoredResult& result,
                                  const v1::EvaluateRewardRequest& request);

  // The bootstrap interval of each queried pair (EvaluateRewardResponse
  // lower / upper) when the result has bootstrap intervals (issue 25), else
  // nullopt. Call after Evaluate accepted the same request. Finite: the
  // visited pair's interval (NaN for a pair outside D or one no replicate
  // visited); continuous: EvaluateRewardInterval (core/continuous/
  // continuous_crirl.h) of the job's model at the query points, with the
  // request's query_ends. DataLoss when the stored intervals do not match
  // the stored model.
  absl::StatusOr<std::optional<RewardInterval>> EvaluateInterval(
      const std::string& job_id, const v1::store::StoredResult& result,
      const v1::EvaluateRewardRequest& request);

 private:
  absl::StatusOr<std::shared_ptr<const KnnRewardModel>> Model(
      const std::string& job_id, const v1::ContinuousRewardModel& stored);

  const size_t cache_size_;
  absl::Mutex mu_;
  // Most recent last; job ids are unique, results immutable.
  std::deque<std::pair<std::string, std::shared_ptr<const KnnRewardModel>>> cache_
      ABSL_GUARDED_BY(mu_);
};

}  // namespace crirl::jobs

#endif  // CRIRL_SERVER_JOBS_REWARD_EVALUATOR_H_
