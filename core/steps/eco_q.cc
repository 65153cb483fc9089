#include "core/steps/eco_q.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <utility>

#include <Eigen/SVD>

#include "absl/strings/str_cat.h"
#include "core/linalg/pivoted_qr.h"
#include "core/linalg/thin_householder_q.h"
#include "core/linalg/triangular_inverse.h"

namespace crirl {

absl::Status EcoQOptions::Validate() const {
  if (!(relative_tolerance > 0.0 && relative_tolerance < 1.0)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "eco_q.relative_tolerance: ", relative_tolerance, " is outside (0, 1)"));
  }
  return absl::OkStatus();
}

namespace {

absl::Status CheckInputs(ConstMatrixRef scores, ConstVectorRef delta) {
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
  return absl::OkStatus();
}

// The rank rule shared by both paths; fills everything but `seconds`.
EcoQSummary RankSummary(const Vector& sv, Eigen::Index n, Eigen::Index k, int32_t rank_bound,
                        const EcoQOptions& options) {
  const double sigma_max = sv.size() > 0 ? sv(0) : 0.0;
  const double threshold = options.relative_tolerance * sigma_max;
  int32_t rank = 0;
  while (rank < sv.size() && sv(rank) > threshold && sv(rank) > 0.0) ++rank;
  EcoQSummary s;
  s.num_pairs = static_cast<int32_t>(n);
  s.num_params = static_cast<int32_t>(k);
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
  return s;
}

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// W (H (x) I) for W = D G with num_blocks column blocks of equal width w
// (block a = the parameters of action a) and H the num_blocks x
// (num_blocks - 1) Helmert basis of 1^perp (column b: 1 / sqrt((b+1)(b+2))
// on rows 0..b, -(b+1) / sqrt((b+1)(b+2)) on row b + 1), and the Frobenius
// norm of the rest W - W (H H^T (x) I) = W (11^T / num_blocks (x) I), whose
// every block is the mean block: sqrt(num_blocks) ||mean block||_F. W is
// formed one block at a time (its |D| x k copy was the replicate's largest
// fresh allocation); its Frobenius norm comes out too.
struct ShiftReduced {
  Matrix w;
  double rest_norm = 0.0;
  double weighted_norm = 0.0;  // ||W||_F
};
ShiftReduced ReduceShiftInvariance(ConstMatrixRef scores, ConstVectorRef delta,
                                   Eigen::Index num_blocks) {
  const Eigen::Index n = scores.rows();
  const Eigen::Index w = scores.cols() / num_blocks;
  ShiftReduced out;
  out.w.resize(n, (num_blocks - 1) * w);
  // Running sum of blocks 0..b: column block b is (prefix_b - (b+1) block_{b+1})
  // / sqrt((b+1)(b+2)).
  Matrix prefix = delta.asDiagonal() * scores.leftCols(w);
  double squared = prefix.squaredNorm();
  Matrix next(n, w);
  for (Eigen::Index b = 0; b + 1 < num_blocks; ++b) {
    const double count = static_cast<double>(b + 1);
    next.noalias() = delta.asDiagonal() * scores.middleCols((b + 1) * w, w);
    squared += next.squaredNorm();
    out.w.middleCols(b * w, w) = (prefix - count * next) / std::sqrt(count * (count + 1.0));
    prefix += next;
  }
  out.rest_norm = prefix.norm() / std::sqrt(static_cast<double>(num_blocks));
  out.weighted_norm = std::sqrt(squared);
  return out;
}

}  // namespace

absl::StatusOr<EcoQResult> ComputeEcoQ(ConstMatrixRef scores, ConstVectorRef delta,
                                       int32_t rank_bound, const EcoQOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  if (absl::Status st = options.Validate(); !st.ok()) return st;
  if (absl::Status st = CheckInputs(scores, delta); !st.ok()) return st;
  const Eigen::Index n = scores.rows();
  const Matrix weighted = delta.asDiagonal() * scores;
  Eigen::BDCSVD<Matrix> svd(weighted, Eigen::ComputeFullU);
  EcoQResult result;
  result.summary = RankSummary(svd.singularValues(), n, scores.cols(), rank_bound, options);
  result.phi = svd.matrixU().rightCols(n - result.summary.policy_rank);
  result.summary.seconds = SecondsSince(start);
  return result;
}

absl::StatusOr<ScoreRangeResult> ComputeScoreRange(ConstMatrixRef scores, ConstVectorRef delta,
                                                   int32_t rank_bound,
                                                   const EcoQOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  if (absl::Status st = options.Validate(); !st.ok()) return st;
  if (absl::Status st = CheckInputs(scores, delta); !st.ok()) return st;
  const Matrix weighted = delta.asDiagonal() * scores;
  Eigen::BDCSVD<Matrix> svd(weighted, Eigen::ComputeThinU);
  ScoreRangeResult result;
  result.summary =
      RankSummary(svd.singularValues(), scores.rows(), scores.cols(), rank_bound, options);
  result.range = svd.matrixU().leftCols(result.summary.policy_rank);
  result.summary.seconds = SecondsSince(start);
  return result;
}

absl::StatusOr<ScoreRangeResult> ComputeScoreRangeByQr(ConstMatrixRef scores,
                                                       ConstVectorRef delta, int32_t rank_bound,
                                                       const EcoQOptions& options,
                                                       int32_t num_action_blocks) {
  const auto start = std::chrono::steady_clock::now();
  if (absl::Status st = options.Validate(); !st.ok()) return st;
  if (absl::Status st = CheckInputs(scores, delta); !st.ok()) return st;
  if (num_action_blocks < 1 || scores.cols() % num_action_blocks != 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "num_action_blocks: ", num_action_blocks, " does not divide the ", scores.cols(),
        " score columns"));
  }
  const Eigen::Index n = scores.rows();
  const Eigen::Index k = scores.cols();
  // W = W' (H (x) I)^T + E with W' = W (H (x) I) (orthonormal columns, so
  // range(W') is in range(W)) and E the blocks' mean, round-off for a
  // softmax's scores. The QR runs on W' (k - k / |A| columns, about 30 %
  // fewer flops on Taxi-100) and the bounds below absorb ||E||_F (Weyl).
  ShiftReduced reduced;
  double rest = 0.0;
  double weighted_norm = 0.0;
  if (num_action_blocks > 1) {
    reduced = ReduceShiftInvariance(scores, delta, num_action_blocks);
    rest = reduced.rest_norm;
    weighted_norm = reduced.weighted_norm;
  } else {
    reduced.w = delta.asDiagonal() * scores;  // W itself
    weighted_norm = reduced.w.norm();
  }
  const Eigen::Index m = std::min(n, reduced.w.cols());
  // Blocked (core/linalg/pivoted_qr.h): ColPivHouseholderQR's pivoting with
  // the trailing updates as GEMMs.
  const PivotedQr qr = BlockedPivotedQr(std::move(reduced.w));
  const Matrix& packed = qr.packed;
  const double r11 = m > 0 ? std::abs(packed(0, 0)) : 0.0;
  const double tol = options.relative_tolerance;
  Eigen::Index p = 0;
  while (p < m && std::abs(packed(p, p)) > tol * r11) ++p;
  bool certified = p > 0;
  double lower = 0.0, trailing = 0.0;
  if (certified) {
    // ||R22||_F: the rows below p of the upper triangle (the rest of the
    // packed matrix below the diagonal holds the Householder vectors).
    for (Eigen::Index j = p; j < packed.cols(); ++j) {
      const Eigen::Index rows = std::min(j + 1, m) - p;
      if (rows > 0) trailing += packed.col(j).segment(p, rows).squaredNorm();
    }
    trailing = std::sqrt(trailing);
    Matrix r11_inverse = packed.topLeftCorner(p, p).triangularView<Eigen::Upper>();
    InvertUpperTriangular(&r11_inverse);
    const double inv_norm = r11_inverse.norm();
    lower = std::isfinite(inv_norm) && inv_norm > 0.0 ? 1.0 / inv_norm : 0.0;
    // sigma_p(W) >= sigma_p(W') - ||E|| and sigma_{p+1}(W) <= ||R22|| + ||E||,
    // against tol ||W||_F >= tol sigma_max(W) and tol (|r'_11| - ||E||) <=
    // tol sigma_max(W) (|r'_11| <= sigma_max(W') <= sigma_max(W) + ||E||).
    certified = lower - rest > tol * weighted_norm && trailing + rest <= tol * (r11 - rest);
  }
  if (!certified) return ComputeScoreRange(scores, delta, rank_bound, options);
  ScoreRangeResult result;
  result.range = ThinHouseholderQ(packed, qr.tau, p);
  EcoQSummary& s = result.summary;
  s.num_pairs = static_cast<int32_t>(n);
  s.num_params = static_cast<int32_t>(k);
  s.policy_rank = static_cast<int32_t>(p);
  s.rank_bound = rank_bound;
  s.dimension = static_cast<int32_t>(n - p);
  s.relative_tolerance = tol;
  s.absolute_threshold = tol * r11;
  s.spectrum_gap = trailing + rest > 0.0 ? (lower - rest) / (trailing + rest)
                                         : std::numeric_limits<double>::infinity();
  s.rank_from_qr = true;
  s.seconds = SecondsSince(start);
  return result;
}

}  // namespace crirl
