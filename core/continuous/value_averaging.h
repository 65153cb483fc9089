// The kNN averaging operator of the continuous V estimate (4.14): the
// row-stochastic T with T[j, i] proportional to pi(a_i | s_j) over the
// value_neighbors nearest states of s_j, from the whitened samples of a
// Gaussian policy (linear or RBF). ValueAveragingOperator
// (continuous_crirl.h) is its public entry point; SolveContinuous builds it
// through StateAveragingOperator directly. Private to core/continuous.
#ifndef CRIRL_CORE_CONTINUOUS_VALUE_AVERAGING_H_
#define CRIRL_CORE_CONTINUOUS_VALUE_AVERAGING_H_

#include <cstdint>
#include <vector>

#include "absl/status/status.h"
#include "core/base/progress.h"
#include "core/base/types.h"
#include "core/continuous/continuous_crirl.h"
#include "core/continuous/gaussian_policy.h"

namespace crirl::continuous_internal {

// A Gaussian policy's log pi(a_i | s_j) for any (i, j) from per-sample
// columns: log_norm - ||actions.col(i) - means.col(j)||^2 / 2, whitened by the
// noise's Cholesky factor (linear) or by sigma (RBF), computed once so the
// averaging operator allocates nothing per neighbour.
struct WhitenedSamples {
  Matrix actions;  // action_dim x n
  Matrix means;    // action_dim x n
  double log_norm = 0.0;
};

WhitenedSamples Whitened(const GaussianLinearPolicy& policy, ConstVectorRef theta,
                         ConstMatrixRef states, ConstMatrixRef actions);

// Eq. (5.8): the mean is w^T phi(s_j), the noise sigma^2 (B.6).
WhitenedSamples Whitened(const GaussianRbfPolicy& policy, ConstVectorRef theta,
                         ConstMatrixRef states, ConstMatrixRef actions);

inline int32_t ActionDim(const GaussianLinearPolicy& policy) { return policy.action_dim(); }
inline int32_t ActionDim(const GaussianRbfPolicy&) { return 1; }

// pi_tilde (header) in compressed rows, written to *averaging: what the
// projector takes as T. (An out-parameter: Eigen 3.4's SparseMatrix has no
// move constructor, so returning it through StatusOr would copy it twice.)
// With `state_order` (may be null) in 1D, T is built relabelled by the
// samples sorted by state: row and column p are sample (*state_order)[p],
// the order in which T is banded; otherwise (and *state_order left empty)
// in sample order. The entries are the same numbers either way.
absl::Status StateAveragingOperator(WhitenedSamples whitened, ConstMatrixRef states,
                                    ConstVectorRef own_log_density_in,
                                    const ContinuousCrIrlOptions& options, double* bandwidth_used,
                                    const ProgressCallback& progress,
                                    RowSparseMatrix* averaging,
                                    std::vector<uint32_t>* state_order);

}  // namespace crirl::continuous_internal

#endif  // CRIRL_CORE_CONTINUOUS_VALUE_AVERAGING_H_
