// JSON form of a CR-IRL result (summary + reward over D + optional table),
// the format `crirl solve --out` writes (docs/file-formats.md).
#ifndef CRIRL_CORE_FORMATS_RESULT_JSON_H_
#define CRIRL_CORE_FORMATS_RESULT_JSON_H_

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "absl/status/status.h"
#include "core/crirl.h"

namespace crirl::formats {

nlohmann::json SummaryToJson(const CrIrlSummary& summary);

// The "bootstrap" block of both result documents (issue 25):
//   {"replicates", "level", "seed", "failed_replicates", "stable_sign_fraction",
//    finite:     "pairs": [{"state", "action", "lower", "upper", "visited"}]
//                (the pairs of "visited_rewards", in their order),
//    continuous: "support": [{"lower", "upper", "visited"}]
//                (the model's support points, in their order)}
// with null for a bound no replicate gave. `pair_state` / `pair_action`
// null = the continuous form.
nlohmann::json BootstrapToJson(const BootstrapIntervals& bootstrap,
                               const std::vector<int32_t>* pair_state,
                               const std::vector<int32_t>* pair_action);

// The crirl.finite_result.v1 document, from wherever its parts come (an
// in-process CrIrlResult, or a job's stored result fetched by the remote
// CLI): the one writer of this format. Non-finite numbers become null.
struct FiniteResultDocument {
  std::string job_id;  // "" = no "job_id" key (in-process results)
  nlohmann::json summary;
  Vector theta;
  std::vector<int32_t> pair_state;
  std::vector<int32_t> pair_action;
  Vector pair_reward;
  const Matrix* table = nullptr;  // borrowed; null = no "reward_table"
  const BootstrapIntervals* bootstrap = nullptr;  // borrowed; null = no "bootstrap"
};
nlohmann::json FiniteResultToJson(const FiniteResultDocument& document);

nlohmann::json ResultToJson(const CrIrlResult& result);
// Writes ResultToJson(result) (2-space indent). NotFound if the file cannot
// be created.
absl::Status WriteResultJson(const CrIrlResult& result, const std::string& path);

}  // namespace crirl::formats

#endif  // CRIRL_CORE_FORMATS_RESULT_JSON_H_
