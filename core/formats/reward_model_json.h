// JSON forms of the continuous-domain outputs: the kNN reward model of
// core/continuous/knn_reward.h (`crirl solve --model`, read by `crirl reward
// eval-model`) and the continuous CR-IRL result (`crirl solve --out` on
// continuous data).
//
// Reward model:
//   {
//     "format": "crirl.knn_reward_model.v1",
//     "state_dim": d, "action_dim": m,
//     "support_states":  [[s_0 ... s_{d-1}], ...],   n rows
//     "support_actions": [[a_0 ... a_{m-1}], ...],   n rows
//     "values": [r_0, ..., r_{n-1}],
//     "kernel":  {"num_neighbors": k, "state_bandwidth": sigma_S,
//                 "action_bandwidth": sigma_A},
//     "penalty": {"enabled": bool, "alpha": alpha, "bandwidth": sigma_p,
//                 "num_neighbors": k_p},
//     "terminal": {"continuing_offset": c, "absorbing_constant": b,       optional
//                  "absorbing_replaces_pair_reward": bool,
//                  "other_terminal_constant": o}                          o optional
//   }
// Every key is required except "terminal" (KnnTerminalRewards of
// core/knn_reward.h, issue 23: a model written before it has none and
// rewards every transition R(s, a)) and its "other_terminal_constant";
// unknown keys are ignored. Numbers are written in
// shortest round-trip form, so a model read back evaluates bit-identically.
// P_max (KnnRewardModel::penalty_normalizer) is derived and not stored.
//
// Continuous result:
//   {
//     "format": "crirl.continuous_result.v1",
//     "summary": SummaryToJson(summary) (result_json.h), with "policy"
//                describing the Gaussian linear policy,
//     "theta": [...]  (vec(K), column-major: theta[i + j m] = K(i, j)),
//     "value_bandwidth": h,
//     "model": <the reward model object above>
//   }
#ifndef CRIRL_CORE_FORMATS_REWARD_MODEL_JSON_H_
#define CRIRL_CORE_FORMATS_REWARD_MODEL_JSON_H_

#include <istream>
#include <optional>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/continuous/continuous_crirl.h"
#include "core/continuous/knn_reward.h"

namespace crirl::formats {

inline constexpr std::string_view kRewardModelFormat = "crirl.knn_reward_model.v1";
inline constexpr std::string_view kContinuousResultFormat = "crirl.continuous_result.v1";

nlohmann::json RewardModelToJson(const KnnRewardModel& model);

// Validates `json` as a reward model object and rebuilds the model with
// KnnRewardModel::Create. InvalidArgument naming the JSON path, rooted at
// `path`, e.g. "model.kernel.state_bandwidth: must be > 0, got 0" or
// "model.support_states[3]: 1 values, expected state_dim = 2".
absl::StatusOr<KnnRewardModel> RewardModelFromJson(const nlohmann::json& json,
                                                   std::string_view path = "model");

// Writes RewardModelToJson (2-space indent). NotFound if the file cannot be
// created, Internal if writing fails.
absl::Status WriteRewardModelJson(const KnnRewardModel& model, const std::string& path);

// Reads a reward model document, or a continuous result document (its
// "model" member is used; the JSON paths in errors are then literal paths
// in that document). Errors start with "<source>: "; InvalidArgument for
// malformed JSON (with its line and column), a wrong "format" or a bad
// model; NotFound if the file cannot be opened.
absl::StatusOr<KnnRewardModel> ReadRewardModelJson(std::istream& in,
                                                   std::string_view source_name);
absl::StatusOr<KnnRewardModel> ReadRewardModelJson(const std::string& path);

// What `crirl reward eval --model` reads: the model, and, from a continuous
// result document with a "bootstrap" block (BootstrapToJson's continuous
// form, one entry per support point), the support intervals (lower / upper;
// null reads as NaN, "no replicate gave one"; visited as given). A reward
// model document, or a result without the block, has no intervals. Errors as
// ReadRewardModelJson, and InvalidArgument naming the path for a bad block
// ("bootstrap.support: 3 entries, expected 4 (one per support point)",
// "bootstrap.support[2].lower: expected a number or null, got ...").
struct RewardModelFile {
  KnnRewardModel model;
  std::optional<BootstrapIntervals> bootstrap;
};
absl::StatusOr<RewardModelFile> ReadRewardModelFile(std::istream& in,
                                                    std::string_view source_name);
absl::StatusOr<RewardModelFile> ReadRewardModelFile(const std::string& path);

// The summary of a continuous run: SummaryToJson (result_json.h) with the
// "policy" block describing the Gaussian linear policy a ~ N(K s, Sigma).
// Used for `crirl solve --out` and for a job's stored summary alike.
nlohmann::json ContinuousSummaryToJson(const CrIrlSummary& summary);

// The crirl.continuous_result.v1 document from its parts (an in-process
// result, or a job's stored result fetched by the remote CLI): the one
// writer of this format.
struct ContinuousResultDocument {
  std::string job_id;  // "" = no "job_id" key (in-process results)
  nlohmann::json summary;
  Vector theta;
  std::optional<double> value_bandwidth;  // unset = no "value_bandwidth" key
  const KnnRewardModel* model = nullptr;  // borrowed; null = "model": null
  // Borrowed; null = no "bootstrap" (result_json.h BootstrapToJson, the
  // continuous form: one entry per support point of `model`).
  const BootstrapIntervals* bootstrap = nullptr;
};
nlohmann::json ContinuousResultToJson(const ContinuousResultDocument& document);

// The continuous result document of an in-process result. `model` is null
// when result.model is unset (SolveContinuous always sets it).
nlohmann::json ContinuousResultToJson(const ContinuousCrIrlResult& result);
// InvalidArgument if result.model is unset; otherwise as WriteRewardModelJson.
absl::Status WriteContinuousResultJson(const ContinuousCrIrlResult& result,
                                       const std::string& path);

}  // namespace crirl::formats

#endif  // CRIRL_CORE_FORMATS_REWARD_MODEL_JSON_H_
