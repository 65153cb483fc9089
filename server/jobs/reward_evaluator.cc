#include "server/jobs/reward_evaluator.h"

#include <algorithm>
#include <limits>
#include <map>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"
#include "proto/convert/field_error.h"
#include "proto/convert/stored_result.h"

namespace crirl::jobs {
namespace {

using convert::Invalid;
using convert::Range;

absl::StatusOr<Vector> LookUpTable(const v1::store::StoredResult& result,
                                   const v1::EvaluateRewardRequest& request) {
  if (request.states_size() != request.actions_size()) {
    return Invalid("actions", absl::StrCat(request.actions_size(), " values but states has ",
                                           request.states_size()));
  }
  const int32_t num_states = result.header().num_states();
  const int32_t num_actions = result.header().num_actions();
  if (result.table_size() != num_states || num_states == 0) {
    return absl::FailedPreconditionError("the result has no finite reward table");
  }
  Vector out(request.states_size());
  for (int i = 0; i < request.states_size(); ++i) {
    const int32_t s = request.states(i);
    const int32_t a = request.actions(i);
    if (s < 0 || s >= num_states) {
      return Invalid(absl::StrCat("states[", i, "]"),
                     absl::StrCat(s, " is out of range ", Range(0, num_states)));
    }
    if (a < 0 || a >= num_actions) {
      return Invalid(absl::StrCat("actions[", i, "]"),
                     absl::StrCat(a, " is out of range ", Range(0, num_actions)));
    }
    const v1::FeatureRow& row = result.table(s);
    if (a >= row.values_size()) {
      return absl::DataLossError(absl::StrCat("stored reward table row ", s, " has ",
                                              row.values_size(), " values, expected ",
                                              num_actions));
    }
    out(i) = row.values(a);
  }
  return out;
}

// How each queried transition ends (issue 23): empty = every one continues,
// the plain R(s, a); else one per query point, each 0-2 (INVALID_ARGUMENT
// naming query_ends otherwise).
absl::StatusOr<std::vector<TransitionEnd>> QueryEnds(const v1::EvaluateRewardRequest& request,
                                                     int64_t m) {
  if (request.query_ends_size() != 0 && request.query_ends_size() != m) {
    return Invalid("query_ends", absl::StrCat(request.query_ends_size(), " values, expected 0 or ",
                                              m, " (one per query point)"));
  }
  std::vector<TransitionEnd> ends;
  ends.reserve(static_cast<size_t>(request.query_ends_size()));
  for (int i = 0; i < request.query_ends_size(); ++i) {
    // An open proto3 enum: any int32 arrives.
    const int value = request.query_ends(i);
    if (value < 0 || value > 2) {
      return Invalid(absl::StrCat("query_ends[", i, "]"),
                     absl::StrCat(value, " is out of range ", Range(0, 3),
                                  " (0 continues, 1 enters the absorbing state, 2 another "
                                  "terminal state)"));
    }
    ends.push_back(static_cast<TransitionEnd>(value));
  }
  return ends;
}

}  // namespace

absl::StatusOr<std::shared_ptr<const KnnRewardModel>> RewardEvaluator::Model(
    const std::string& job_id, const v1::ContinuousRewardModel& stored) {
  {
    absl::MutexLock lock(&mu_);
    for (const auto& [id, model] : cache_) {
      if (id == job_id) return model;
    }
  }
  // Built outside the lock: two first queries of one job may both build it.
  CRIRL_ASSIGN_OR_RETURN(KnnRewardModel built, convert::ToKnnRewardModel(stored));
  auto model = std::make_shared<const KnnRewardModel>(std::move(built));
  absl::MutexLock lock(&mu_);
  cache_.emplace_back(job_id, model);
  while (cache_.size() > std::max<size_t>(1, cache_size_)) cache_.pop_front();
  return model;
}

absl::StatusOr<Vector> RewardEvaluator::Evaluate(const std::string& job_id,
                                                 const v1::store::StoredResult& result,
                                                 const v1::EvaluateRewardRequest& request) {
  const bool finite_query = request.states_size() > 0 || request.actions_size() > 0;
  const bool continuous_query = request.query_states_size() > 0 || request.query_actions_size() > 0;
  if (finite_query && continuous_query) {
    return Invalid("query_states",
                   "give states/actions (finite) or query_states/query_actions (continuous), "
                   "not both");
  }
  const bool finite_result = result.table_size() > 0;
  const bool continuous_result = result.header().has_continuous_model();
  if (request.query_ends_size() > 0 && !continuous_query) {
    return Invalid("query_ends",
                   "says how continuous transitions end; give it with query_states and "
                   "query_actions (a finite query has no transitions to end)");
  }
  if (!continuous_query) {
    if (!finite_result) {
      if (continuous_result) {
        return Invalid("states", absl::StrCat("job ", job_id,
                                              " has a continuous reward; query it with "
                                              "query_states and query_actions"));
      }
      return absl::FailedPreconditionError(
          absl::StrCat("job ", job_id, " has no reward table to evaluate"));
    }
    return LookUpTable(result, request);
  }
  if (finite_result) {
    return Invalid("query_states",
                   absl::StrCat("job ", job_id,
                                " has a finite reward table; query it with states and actions"));
  }
  if (!continuous_result) {
    return absl::FailedPreconditionError(
        absl::StrCat("job ", job_id, " has no continuous reward model to evaluate"));
  }
  const v1::ContinuousRewardModel& c = result.header().continuous_model();
  if (c.state_dim() <= 0 || c.action_dim() <= 0) {
    return absl::DataLossError("stored continuous reward model has inconsistent sizes");
  }
  if (request.query_states_size() % c.state_dim() != 0) {
    return Invalid("query_states", absl::StrCat(request.query_states_size(),
                                                " values is not a multiple of state_dim = ",
                                                c.state_dim()));
  }
  const int64_t m = request.query_states_size() / c.state_dim();
  if (request.query_actions_size() != m * c.action_dim()) {
    return Invalid("query_actions",
                   absl::StrCat(request.query_actions_size(), " values, expected ", m, " x ",
                                c.action_dim(), " for ", m, " query states"));
  }
  CRIRL_ASSIGN_OR_RETURN(const std::vector<TransitionEnd> ends, QueryEnds(request, m));
  Matrix states(m, c.state_dim());
  Matrix actions(m, c.action_dim());
  for (int64_t r = 0; r < m; ++r) {
    for (int q = 0; q < c.state_dim(); ++q) {
      states(r, q) = request.query_states(r * c.state_dim() + q);
    }
    for (int q = 0; q < c.action_dim(); ++q) {
      actions(r, q) = request.query_actions(r * c.action_dim() + q);
    }
  }
  CRIRL_ASSIGN_OR_RETURN(const std::shared_ptr<const KnnRewardModel> model, Model(job_id, c));
  // The same calls as `crirl reward eval --model` (client/cli/continuous.cc),
  // so remote and local answers agree.
  absl::StatusOr<Vector> values = ends.empty()
                                      ? model->Evaluate(states, actions)
                                      : model->EvaluateTransitions(states, actions, ends);
  if (!values.ok() && absl::IsInvalidArgument(values.status())) {
    return Invalid("query", std::string(values.status().message()));
  }
  return values;
}

absl::StatusOr<std::optional<RewardInterval>> RewardEvaluator::EvaluateInterval(
    const std::string& job_id, const v1::store::StoredResult& result,
    const v1::EvaluateRewardRequest& request) {
  if (!result.header().has_bootstrap()) return std::nullopt;
  const v1::BootstrapResult& b = result.header().bootstrap();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (!result.header().has_continuous_model()) {
    std::map<std::pair<int32_t, int32_t>, int> index;
    for (int i = 0; i < b.pairs_size(); ++i) index[{b.pairs(i).state(), b.pairs(i).action()}] = i;
    const int m = std::min(request.states_size(), request.actions_size());
    RewardInterval out{Vector::Constant(m, nan), Vector::Constant(m, nan)};
    for (int j = 0; j < m; ++j) {
      const auto it = index.find({request.states(j), request.actions(j)});
      if (it == index.end()) continue;
      out.lower(j) = b.pairs(it->second).lower();
      out.upper(j) = b.pairs(it->second).upper();
    }
    return out;
  }
  const v1::ContinuousRewardModel& c = result.header().continuous_model();
  if (c.state_dim() <= 0 || c.action_dim() <= 0) {
    return absl::DataLossError("stored continuous reward model has inconsistent sizes");
  }
  const int64_t m = request.query_states_size() / c.state_dim();
  if (request.query_actions_size() != m * c.action_dim()) {
    return Invalid("query_actions", absl::StrCat(request.query_actions_size(), " values, expected ",
                                                 m * c.action_dim()));
  }
  const Matrix states = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic,
                                                       Eigen::RowMajor>>(
      request.query_states().data(), m, c.state_dim());
  const Matrix actions = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic,
                                                        Eigen::RowMajor>>(
      request.query_actions().data(), m, c.action_dim());
  CRIRL_ASSIGN_OR_RETURN(const std::vector<TransitionEnd> ends, QueryEnds(request, m));
  CRIRL_ASSIGN_OR_RETURN(const std::shared_ptr<const KnnRewardModel> model, Model(job_id, c));
  absl::StatusOr<RewardInterval> interval = EvaluateRewardInterval(
      *model, convert::FromBootstrapProto(b), states, actions, ends);
  if (!interval.ok() && absl::IsInvalidArgument(interval.status())) {
    if (absl::StartsWith(interval.status().message(), "bootstrap")) {
      return absl::DataLossError(absl::StrCat("stored result: ", interval.status().message()));
    }
    return Invalid("query", std::string(interval.status().message()));
  }
  CRIRL_RETURN_IF_ERROR(interval.status());
  return *std::move(interval);
}

}  // namespace crirl::jobs
