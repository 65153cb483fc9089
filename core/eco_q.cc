#include "core/eco_q.h"

#include <chrono>
#include <cmath>
#include <limits>

#include <Eigen/SVD>

#include "absl/strings/str_cat.h"

namespace crirl {

absl::Status EcoQOptions::Validate() const {
  if (!(relative_tolerance > 0.0 && relative_tolerance < 1.0)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "eco_q.relative_tolerance: ", relative_tolerance, " is outside (0, 1)"));
  }
  return absl::OkStatus();
}

absl::StatusOr<EcoQResult> ComputeEcoQ(ConstMatrixRef scores, ConstVectorRef delta,
                                       int32_t rank_bound, const EcoQOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  if (absl::Status st = options.Validate(); !st.ok()) return st;
  const Eigen::Index n = scores.rows();
  if (n == 0) return absl::InvalidArgumentError("scores: no visited pairs");
  if (delta.size() != n) {
    return absl::InvalidArgumentError(absl::StrCat("delta: size ", delta.size(),
                                                   " does not match |D| = ", n));
  }
  if (!delta.allFinite() || (delta.array() < 0.0).any()) {
    return absl::InvalidArgumentError("delta: occupancy weights must be finite and >= 0");
  }
  if (!scores.allFinite()) return absl::InvalidArgumentError("scores: NaN or infinite score");
  const Matrix weighted = delta.asDiagonal() * scores;
  Eigen::BDCSVD<Matrix> svd(weighted, Eigen::ComputeFullU);
  const Vector& sv = svd.singularValues();
  const double sigma_max = sv.size() > 0 ? sv(0) : 0.0;
  const double threshold = options.relative_tolerance * sigma_max;
  int32_t rank = 0;
  while (rank < sv.size() && sv(rank) > threshold && sv(rank) > 0.0) ++rank;

  EcoQResult result;
  result.phi = svd.matrixU().rightCols(n - rank);
  EcoQSummary& s = result.summary;
  s.num_pairs = static_cast<int32_t>(n);
  s.num_params = static_cast<int32_t>(scores.cols());
  s.policy_rank = rank;
  s.rank_bound = rank_bound;
  s.dimension = static_cast<int32_t>(n - rank);
  s.relative_tolerance = options.relative_tolerance;
  s.absolute_threshold = threshold;
  s.spectrum_gap = (rank > 0 && rank < sv.size())
                       ? (sv(rank) > 0.0 ? sv(rank - 1) / sv(rank)
                                         : std::numeric_limits<double>::infinity())
                       : std::numeric_limits<double>::infinity();
  s.singular_values = sv;
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace crirl
