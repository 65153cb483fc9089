#include "server/http/reward_svg.h"

#include <cstdint>
#include <optional>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/continuous/knn_reward.h"
#include "core/figures/reward_figures.h"
#include "proto/convert/stored_result.h"

namespace crirl::http {

absl::StatusOr<std::string> RewardSvg(const v1::ResultHeader& header, const Matrix& table,
                                      const RewardSvgRequest& request) {
  if (header.has_continuous_model()) {
    absl::StatusOr<KnnRewardModel> model = convert::ToKnnRewardModel(header.continuous_model());
    if (!model.ok()) return model.status();
    figures::SurfaceRequest surface;
    surface.x = request.x;
    surface.y = request.y;
    surface.x_flag = "x";
    surface.y_flag = "y";
    surface.resolution = request.resolution;
    std::optional<BootstrapIntervals> bootstrap;
    if (request.interval_width) {
      if (!header.has_bootstrap()) {
        return absl::InvalidArgumentError(
            "width: the job's result has no bootstrap intervals (submit with --bootstrap N)");
      }
      bootstrap = convert::FromBootstrapProto(header.bootstrap());
      surface.interval_width = &*bootstrap;
    }
    return figures::RewardSurfaceSvg(*model, surface);
  }
  if (request.interval_width) {
    return absl::InvalidArgumentError("width: only for continuous results");
  }
  if (figures::IsTaxiShaped(table.rows(), table.cols())) {
    // The intervals are stored in reward units; the table is shifted by the
    // completion (summary.completion.shift), as `crirl plot taxi --job` reads.
    std::vector<bool> unstable;
    if (header.has_bootstrap() && header.bootstrap().pairs_size() > 0) {
      const nlohmann::json summary =
          nlohmann::json::parse(header.diagnostics().summary_json(), nullptr, false);
      double shift = 0.0;
      if (!summary.is_discarded() && summary.is_object() && summary.contains("completion") &&
          summary["completion"].is_object()) {
        shift = summary["completion"].value("shift", 0.0);
      }
      std::vector<figures::PairInterval> pairs;
      for (const v1::BootstrapInterval& p : header.bootstrap().pairs()) {
        pairs.push_back({p.state(), p.action(), p.lower() - shift, p.upper() - shift});
      }
      unstable = figures::UnstableGreedy(table, pairs);
    }
    // The visited pairs draw the colour scale (as `crirl plot taxi --job`).
    std::vector<std::pair<int32_t, int32_t>> visited;
    for (const v1::VisitedReward& v : header.visited_rewards()) visited.push_back({v.state(), v.action()});
    return figures::TaxiRewardSvg(
        table, "", "reward table", unstable,
        visited.empty() ? std::vector<bool>()
                        : figures::VisitedPairFlags(table.rows(), table.cols(), visited));
  }
  return figures::StateActionRewardSvg(table, "");
}

absl::StatusOr<std::string> DiagnosticsSvg(const v1::ResultHeader& header) {
  const v1::Diagnostics& d = header.diagnostics();
  const std::vector<double> singular(d.singular_values().begin(), d.singular_values().end());
  const std::vector<double> eigen(d.hessian_eigenvalues().begin(), d.hessian_eigenvalues().end());
  return figures::DiagnosticsSvg(singular, singular.empty() ? -1 : d.policy_rank(), eigen);
}

}  // namespace crirl::http
