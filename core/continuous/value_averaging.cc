#include "core/continuous/value_averaging.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <span>
#include <utility>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"
#include "core/continuous/knn_search.h"

namespace crirl {
namespace continuous_internal {

WhitenedSamples Whitened(const GaussianLinearPolicy& policy, ConstVectorRef theta,
                         ConstMatrixRef states, ConstMatrixRef actions) {
  return {policy.Whiten(actions.transpose()), policy.Whiten(policy.Gain(theta) * states.transpose()),
          policy.log_normalizer()};
}

// Eq. (5.8): the mean is w^T phi(s_j), the noise sigma^2 (B.6).
WhitenedSamples Whitened(const GaussianRbfPolicy& policy, ConstVectorRef theta,
                         ConstMatrixRef states, ConstMatrixRef actions) {
  const double inv_sigma = 1.0 / std::sqrt(policy.variance());
  return {actions.transpose() * inv_sigma,
          (policy.FeatureMatrix(states) * theta).transpose() * inv_sigma,
          -0.5 * std::log(2.0 * std::numbers::pi * policy.variance())};
}

absl::Status StateAveragingOperator(WhitenedSamples whitened, ConstMatrixRef states,
                                    ConstVectorRef own_log_density_in,
                                    const ContinuousCrIrlOptions& options, double* bandwidth_used,
                                    const ProgressCallback& progress,
                                    RowSparseMatrix* averaging,
                                    std::vector<uint32_t>* state_order) {
  const Eigen::Index n = states.rows();
  const size_t dim = static_cast<size_t>(states.cols());
  const size_t k =
      std::min<size_t>(static_cast<size_t>(options.value_neighbors), static_cast<size_t>(n));
  // Every row has exactly k entries, so the neighbour lists are searched
  // straight into the CSR arrays (row j at j * k) and each row is turned into
  // weights in place: no separate n x k index and distance arrays.
  const size_t total = static_cast<size_t>(n) * k;
  *averaging = RowSparseMatrix(n, n);
  averaging->resizeNonZeros(static_cast<Eigen::Index>(total));
  int* outer = averaging->outerIndexPtr();
  int* inner = averaging->innerIndexPtr();
  double* value = averaging->valuePtr();
  // int and uint32_t may alias (signed / unsigned variants of one type).
  uint32_t* idx = reinterpret_cast<uint32_t*>(inner);
  double* d2 = value;
  const bool sorted = state_order != nullptr && dim == 1;
  if (state_order != nullptr) state_order->clear();
  {
    // Ties at the k-th neighbour go to the lowest sample index (1D LQG
    // starts every episode at the same state), whichever search runs.
    const auto poll = [&progress] {
      return ReportProgress(progress, {"eco_r", 0.35, "neighbours"});
    };
    if (sorted) {
      CRIRL_RETURN_IF_ERROR(SortedNearestNeighbours1D(
          std::span<const double>(states.col(0).data(), static_cast<size_t>(n)), k, idx, d2,
          state_order, poll));
    } else {
      std::vector<double> points(static_cast<size_t>(n) * dim);
      for (Eigen::Index j = 0; j < n; ++j)
        for (size_t d = 0; d < dim; ++d) points[j * dim + d] = states(j, d);
      CRIRL_RETURN_IF_ERROR(
          AllNearestNeighbours(points, dim, k, AllNeighboursMethod::kAuto, idx, d2, poll));
    }
  }
  // The per-sample inputs of the weights in the lists' labels, so that the
  // loop below reads its neighbours' columns from nearby memory.
  Vector sorted_log_density;
  if (sorted) {
    const std::vector<uint32_t>& order = *state_order;
    const auto permuted = [&order, n](const Matrix& m) {
      Matrix out(m.rows(), n);
      for (Eigen::Index p = 0; p < n; ++p) out.col(p) = m.col(order[p]);
      return out;
    };
    whitened.actions = permuted(whitened.actions);
    whitened.means = permuted(whitened.means);
    sorted_log_density.resize(n);
    for (Eigen::Index p = 0; p < n; ++p) sorted_log_density(p) = own_log_density_in(order[p]);
  }
  const double* own_log_density =
      sorted ? sorted_log_density.data() : own_log_density_in.data();
  const auto sample = [sorted, state_order](Eigen::Index j) -> int64_t {
    return sorted ? (*state_order)[j] : j;
  };

  // Per-row bandwidth h_j.
  std::vector<double> h(static_cast<size_t>(n), options.value_bandwidth);
  *bandwidth_used = 0.0;
  const bool authors = options.value_estimator == ValueEstimator::kAuthors;
  if (!authors && !(options.value_bandwidth > 0.0)) {
    std::vector<double> far(n);
    for (Eigen::Index j = 0; j < n; ++j) far[j] = std::sqrt(d2[j * k + k - 1]);
    std::vector<double> sorted = far;
    std::nth_element(sorted.begin(), sorted.begin() + n / 2, sorted.end());
    const double median = sorted[n / 2] > 0.0 ? sorted[n / 2] : 1.0;
    switch (options.value_bandwidth_rule) {
      case ValueBandwidthRule::kMedianNeighbour:
        std::fill(h.begin(), h.end(), median);
        break;
      case ValueBandwidthRule::kAdaptive:
        // A sample whose k_S neighbours all coincide with it gets the median.
        for (Eigen::Index j = 0; j < n; ++j) h[j] = far[j] > 0.0 ? far[j] : median;
        break;
      case ValueBandwidthRule::kStateScale: {
        const Matrix centred = states.rowwise() - states.colwise().mean();
        const double var = centred.squaredNorm() / (static_cast<double>(n) * dim);
        const double d = static_cast<double>(dim);
        double scale = std::sqrt(var) * std::pow(4.0 / ((d + 2.0) * static_cast<double>(n)),
                                                 1.0 / (d + 4.0));
        if (!(scale > 0.0)) scale = median;
        std::fill(h.begin(), h.end(), scale);
        break;
      }
    }
    *bandwidth_used = median;
    if (options.value_bandwidth_rule != ValueBandwidthRule::kAdaptive) *bandwidth_used = h[0];
  } else if (!authors) {
    *bandwidth_used = options.value_bandwidth;
  }
  // log pi(a_i | s_j) = log_norm - ||L^{-1} a_i - L^{-1} K s_j||^2 / 2 (linear;
  // RBF: L = sigma, K s_j = w^T phi(s_j)) from whitened columns.
  const Matrix& white_actions = whitened.actions;  // da x n
  const Matrix& white_means = whitened.means;      // da x n
  const Eigen::Index da = white_actions.rows();
  const double log_norm = whitened.log_norm;
  // The row-stochastic operator, assembled row by row (CSR with sorted
  // columns), the form the projector takes. Row j's neighbours are read
  // into logw / row before its entries are overwritten; they come in
  // (distance, sample index) order in both labellings, so the sums below
  // add the same terms in the same order.
  std::vector<double> logw(k);
  std::vector<std::pair<uint32_t, double>> row(k);
  size_t pos = 0;
  for (Eigen::Index j = 0; j < n; ++j) {
    if (j % 4096 == 0) CRIRL_RETURN_IF_ERROR(ReportProgress(progress, {"eco_r", 0.35, ""}));
    outer[j] = static_cast<int>(pos);
    double mx = -std::numeric_limits<double>::infinity();
    for (size_t q = 0; q < k; ++q) {
      const uint32_t i = idx[j * k + q];
      if (authors) {
        // The authors' weight: neighbour i's own action density at its own
        // state, pi(a_i | s_i).
        logw[q] = own_log_density[i];
      } else {
        // log K_S + log pi(a_i | s_j) - log pi(a_i | s_i)
        double r2 = 0.0;
        for (Eigen::Index d = 0; d < da; ++d) {
          const double r = white_actions(d, i) - white_means(d, j);
          r2 += r * r;
        }
        logw[q] = -0.5 * d2[j * k + q] / (h[j] * h[j]) + (log_norm - 0.5 * r2) -
                  own_log_density[i];
      }
      mx = std::max(mx, logw[q]);
    }
    // Each exponential once (the same values as taking it again below).
    double sum = 0.0;
    for (size_t q = 0; q < k; ++q) {
      logw[q] = std::exp(logw[q] - mx);
      sum += logw[q];
    }
    if (!(sum > 0.0) || !std::isfinite(sum)) {
      return absl::InternalError(
          absl::StrCat("value estimate: no usable neighbour weight at sample ", sample(j)));
    }
    for (size_t q = 0; q < k; ++q) row[q] = {idx[j * k + q], logw[q] / sum};
    std::sort(row.begin(), row.begin() + static_cast<std::ptrdiff_t>(k));
    for (size_t q = 0; q < k; ++q, ++pos) {
      inner[pos] = static_cast<int>(row[q].first);
      value[pos] = row[q].second;
    }
  }
  outer[n] = static_cast<int>(pos);
  return absl::OkStatus();
}

}  // namespace continuous_internal

using continuous_internal::ActionDim;
using continuous_internal::StateAveragingOperator;
using continuous_internal::Whitened;

template <typename Policy>
  requires std::same_as<Policy, GaussianLinearPolicy> || std::same_as<Policy, GaussianRbfPolicy>
absl::StatusOr<SparseMatrix> ValueAveragingOperator(const Policy& policy, ConstVectorRef theta,
                                                    ConstMatrixRef states, ConstMatrixRef actions,
                                                    const ContinuousCrIrlOptions& options,
                                                    double* bandwidth_used) {
  if (states.rows() != actions.rows() || states.rows() < 1 ||
      states.cols() != policy.state_dim() || actions.cols() != ActionDim(policy) ||
      theta.size() != policy.num_params()) {
    return absl::InvalidArgumentError("states/actions/theta: shapes do not match the policy");
  }
  if (options.value_neighbors < 1) {
    return absl::InvalidArgumentError("value_neighbors: must be >= 1");
  }
  double unused = 0.0;
  const Vector own = policy.LogDensities(theta, states, actions);
  RowSparseMatrix rows;
  CRIRL_RETURN_IF_ERROR(
      StateAveragingOperator(Whitened(policy, theta, states, actions), states, own, options,
                             bandwidth_used != nullptr ? bandwidth_used : &unused, {}, &rows,
                             nullptr));
  return SparseMatrix(rows);
}

template absl::StatusOr<SparseMatrix> ValueAveragingOperator(
    const GaussianLinearPolicy&, ConstVectorRef, ConstMatrixRef, ConstMatrixRef,
    const ContinuousCrIrlOptions&, double*);
template absl::StatusOr<SparseMatrix> ValueAveragingOperator(
    const GaussianRbfPolicy&, ConstVectorRef, ConstMatrixRef, ConstMatrixRef,
    const ContinuousCrIrlOptions&, double*);

}  // namespace crirl
