// The RBF policy of a continuous solve (thesis 5.4, eq. 5.8) from its
// options: RbfPolicyOptions::Validate and BuildRbfPolicy of
// core/continuous/continuous_crirl.h.
#include <cmath>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"
#include "core/base/validate.h"
#include "core/continuous/continuous_crirl.h"

namespace crirl {

absl::Status RbfPolicyOptions::Validate() const {
  CRIRL_RETURN_IF_ERROR(
      CheckOption(centres_per_dim >= 1, "rbf.centres_per_dim", centres_per_dim, ">= 1"));
  CRIRL_RETURN_IF_ERROR(CheckOption(FiniteNonNegative(width), "rbf.width", width,
                                    "finite and > 0 (0 = the grid default)"));
  if (lower.size() != upper.size()) {
    return absl::InvalidArgumentError(absl::StrCat("rbf.lower: ", lower.size(),
                                                   " values but rbf.upper has ", upper.size()));
  }
  if (!lower.allFinite() || !upper.allFinite()) {
    return absl::InvalidArgumentError("rbf.lower: the grid range must be finite");
  }
  for (Eigen::Index d = 0; d < lower.size(); ++d) {
    if (lower(d) > upper(d)) {
      return absl::InvalidArgumentError(absl::StrCat("rbf.lower: [", d, "] = ", lower(d),
                                                     " exceeds rbf.upper = ", upper(d)));
    }
  }
  if (max_centres < 1) return absl::InvalidArgumentError("rbf.max_centres: must be >= 1");
  return absl::OkStatus();
}

absl::StatusOr<GaussianRbfPolicy> BuildRbfPolicy(const ContinuousCrIrlOptions& options,
                                                 ConstMatrixRef states) {
  const RbfPolicyOptions& o = options.rbf;
  CRIRL_RETURN_IF_ERROR(o.Validate());
  const Eigen::Index dim = states.cols();
  if (states.rows() < 1 || dim < 1) {
    return absl::InvalidArgumentError("states: no samples to place the RBF grid on");
  }
  if (o.lower.size() != 0 && o.lower.size() != dim) {
    return absl::InvalidArgumentError(absl::StrCat("rbf.lower: ", o.lower.size(),
                                                   " values, expected state_dim = ", dim));
  }
  // centres_per_dim^state_dim, refused before it can overflow.
  double total = 1.0;
  for (Eigen::Index d = 0; d < dim; ++d) total *= o.centres_per_dim;
  if (total > static_cast<double>(o.max_centres)) {
    return absl::InvalidArgumentError(
        absl::StrCat("rbf.centres_per_dim: ", o.centres_per_dim, "^", dim, " = ", total,
                     " centres exceed rbf.max_centres = ", o.max_centres));
  }
  const Vector lower = o.lower.size() != 0 ? o.lower : Vector(states.colwise().minCoeff().transpose());
  const Vector upper = o.upper.size() != 0 ? o.upper : Vector(states.colwise().maxCoeff().transpose());
  absl::StatusOr<Matrix> centres = GaussianRbfPolicy::GridCentres(
      lower, upper, std::vector<int32_t>(static_cast<size_t>(dim), o.centres_per_dim));
  if (!centres.ok()) {
    return absl::Status(centres.status().code(), absl::StrCat("rbf: ", centres.status().message()));
  }
  double width = o.width;
  if (width == 0.0) {
    const double range = (upper - lower).maxCoeff();
    double h = o.centres_per_dim > 1 ? range / (o.centres_per_dim - 1) : range;
    if (!(h > 0.0)) h = 1.0;
    width = 1.0 / (2.0 * h * h);
  }
  double variance = 1.0;
  if (options.covariance.size() > 0) {
    if (options.covariance.rows() != 1 || options.covariance.cols() != 1) {
      return absl::InvalidArgumentError(
          absl::StrCat("covariance: ", options.covariance.rows(), " x ", options.covariance.cols(),
                       ", the RBF policy (eq. 5.8) has a scalar action: expected 1 x 1"));
    }
    variance = options.covariance(0, 0);
  }
  if (!(variance > 0.0) || !std::isfinite(variance)) {
    return absl::InvalidArgumentError(
        absl::StrCat("covariance: sigma^2 = ", variance, " must be finite and > 0"));
  }
  absl::StatusOr<GaussianRbfPolicy> policy =
      GaussianRbfPolicy::Create(*std::move(centres), Vector::Constant(1, width), variance, o.bias);
  if (!policy.ok()) {
    return absl::Status(policy.status().code(), absl::StrCat("rbf: ", policy.status().message()));
  }
  return policy;
}

}  // namespace crirl
