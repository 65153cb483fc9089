#include "proto/convert/result_document.h"

#include <utility>

#include "core/continuous/knn_reward.h"
#include "core/formats/result_json.h"
#include "core/formats/reward_model_json.h"
#include "proto/convert/stored_result.h"

namespace crirl::convert {

absl::StatusOr<nlohmann::json> ResultDocumentJson(const std::string& job_id,
                                                  const v1::ResultHeader& h,
                                                  const Matrix& table) {
  const std::string& summary_text = h.diagnostics().summary_json();
  nlohmann::json summary = summary_text.empty()
                               ? nlohmann::json(nullptr)
                               : nlohmann::json::parse(summary_text, nullptr, false);
  Vector theta(h.theta_size());
  for (int i = 0; i < h.theta_size(); ++i) theta(i) = h.theta(i);
  if (h.has_continuous_model()) {
    absl::StatusOr<KnnRewardModel> model = ToKnnRewardModel(h.continuous_model());
    if (!model.ok()) return model.status();
    formats::ContinuousResultDocument d;
    d.job_id = job_id;
    d.summary = std::move(summary);
    d.theta = std::move(theta);
    d.model = &*model;
    return formats::ContinuousResultToJson(d);
  }
  formats::FiniteResultDocument d;
  d.job_id = job_id;
  d.summary = std::move(summary);
  d.theta = std::move(theta);
  d.pair_reward.resize(h.visited_rewards_size());
  for (int i = 0; i < h.visited_rewards_size(); ++i) {
    d.pair_state.push_back(h.visited_rewards(i).state());
    d.pair_action.push_back(h.visited_rewards(i).action());
    d.pair_reward(i) = h.visited_rewards(i).reward();
  }
  if (table.size() > 0) d.table = &table;
  return formats::FiniteResultToJson(d);
}

}  // namespace crirl::convert
