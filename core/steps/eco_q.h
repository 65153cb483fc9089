// Expert's COmpatible Q-features (ECO-Q), thesis 4.3.2 and Alg. 4.1 step 3:
// an orthonormal basis Phi of null(G^T D), G the |D| x k score matrix and
// D = diag(delta), computed by SVD of D G (null(G^T D) = range(D G)^perp).
#ifndef CRIRL_CORE_STEPS_ECO_Q_H_
#define CRIRL_CORE_STEPS_ECO_Q_H_

#include <cstdint>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/base/types.h"

namespace crirl {

struct EcoQOptions {
  // Singular values of D G above relative_tolerance * sigma_max count towards
  // the policy rank; the left singular vectors of the others (and the
  // complement of the column space) span the ECO-Q. See docs/algorithm.md for
  // how the default was chosen.
  double relative_tolerance = 1e-10;
  absl::Status Validate() const;
};

struct EcoQSummary {
  int32_t num_pairs = 0;        // |D|
  int32_t num_params = 0;       // k (active parameters)
  int32_t policy_rank = 0;      // rank of D G at the tolerance
  int32_t rank_bound = 0;       // Prop. 4.1 on D: min(k, |D| - fully visited states)
  int32_t dimension = 0;        // |D| - policy_rank
  double relative_tolerance = 0.0;
  double absolute_threshold = 0.0;  // relative_tolerance * sigma_max
  // sigma_rank / sigma_{rank+1} (inf when nothing falls below the threshold):
  // how clear the rank decision was.
  double spectrum_gap = 0.0;
  Vector singular_values;       // all min(|D|, k), decreasing
  // ComputeScoreRangeByQr: the rank was certified by the pivoted QR (no
  // SVD ran, singular_values is empty).
  bool rank_from_qr = false;
  double seconds = 0.0;
};

struct EcoQResult {
  Matrix phi;  // |D| x dimension, orthonormal columns
  EcoQSummary summary;
};

// `scores` is |D| x k (row j = grad log pi at pair j), `delta` the occupancy
// weights (size |D|, non-negative); `rank_bound` is reported as given.
// InvalidArgument on size mismatch or negative / non-finite weights.
absl::StatusOr<EcoQResult> ComputeEcoQ(ConstMatrixRef scores, ConstVectorRef delta,
                                       int32_t rank_bound, const EcoQOptions& options = {});

// The reduced solver's half of the same step: an orthonormal basis U of
// range(D G) (|D| x policy_rank, same rank rule and summary as ComputeEcoQ),
// from a thin SVD: O(|D| k^2) time, no |D| x |D| matrix. ECO-Q = range(U)^perp.
struct ScoreRangeResult {
  Matrix range;  // |D| x policy_rank, orthonormal columns
  EcoQSummary summary;
};
absl::StatusOr<ScoreRangeResult> ComputeScoreRange(ConstMatrixRef scores, ConstVectorRef delta,
                                                   int32_t rank_bound,
                                                   const EcoQOptions& options = {});

// The same rank and range as ComputeScoreRange, from a column-pivoted QR of
// D G = Q R P^T (about 3x cheaper than the SVD on Taxi-100's 327 x 234)
// whenever the QR proves that the SVD's rank rule gives the same rank p:
// with R = [R11 R12; 0 R22] (R11 p x p, p = the pivots above
// relative_tolerance |r_11|) and tau = relative_tolerance sigma_max,
//   sigma_p(D G) >= sigma_min(R11) >= 1 / ||R11^-1||_F > relative_tolerance ||D G||_F >= tau,
//   sigma_{p+1}(D G) <= ||R22||_2 <= ||R22||_F <= relative_tolerance |r_11| <= tau
// (|r_11| is the largest column norm, <= sigma_max <= ||D G||_F). Then
// range = the first p columns of Q, the same subspace as the SVD's U_p up
// to an angle of at most ||R22||_2 / sigma_p (Wedin): round-off. When the
// bounds do not separate (a singular value near the threshold) it returns
// ComputeScoreRange's answer. The bootstrap's replicates use it
// (core/crirl.cc): they need the range, not the spectrum, so the summary's
// singular_values are empty and spectrum_gap is
// sigma_min(R11)'s lower bound over ||R22||_F (a lower bound of the gap's)
// when the QR decided (rank_from_qr = true).
//
// num_action_blocks = |A| > 1 says the columns are |A| equal blocks (block a
// = action a's parameters, ScoreMatrix's layout) that sum to zero, as a
// softmax's scores do (sum_a grad_{theta_a} log pi = (sum_a c_a) zeta = 0):
// the QR then factors W' = W (H (x) I), H an orthonormal basis of 1^perp
// (|A| - 1 columns), which has W's nonzero singular values and range up to
// the blocks' mean E (round-off); the bounds above are widened by ||E||_F
// (sigma_p(W) >= sigma_p(W') - ||E||, sigma_{p+1}(W) <= ||R22|| + ||E||), so
// a wrong claim only sends the call to the SVD. InvalidArgument when it does
// not divide the number of columns.
absl::StatusOr<ScoreRangeResult> ComputeScoreRangeByQr(ConstMatrixRef scores,
                                                       ConstVectorRef delta, int32_t rank_bound,
                                                       const EcoQOptions& options = {},
                                                       int32_t num_action_blocks = 1);

}  // namespace crirl

#endif  // CRIRL_CORE_STEPS_ECO_Q_H_
