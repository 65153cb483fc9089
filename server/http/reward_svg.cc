#include "server/http/reward_svg.h"

#include <vector>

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
    return figures::RewardSurfaceSvg(*model, surface);
  }
  if (figures::IsTaxiShaped(table.rows(), table.cols())) {
    return figures::TaxiRewardSvg(table, "", "reward table");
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
