// Gaussian policies for the continuous domains of the thesis (5.3 LQG, 5.4
// Car on the Hill) and their closed-form behavioural cloning (B.7).
//
// GaussianLinearPolicy, eq. (5.3) / (B.6):
//
//   pi_K(a|s) = N(a; K s, Sigma),   log pi = -1/2 r^T P r - 1/2 log det(2 pi Sigma)
//
// with r = a - K s, P = Sigma^{-1}, Sigma fixed and SPD (action_dim x
// action_dim), K action_dim x state_dim.
//
//   kFull:     theta = vec(K), COLUMN-major (Eigen's default):
//              theta[i + j * action_dim] = K(i, j), k = action_dim * state_dim.
//              grad log pi = vec(P r s^T)                             (B.4)
//              Hess log pi = -(s s^T) (x) P      (k x k, Kronecker product)
//              The Hessian is the matrix form of the thesis's tensor (B.7),
//              -P J^{ij} s s^T; it depends on neither theta nor a.
//   kDiagonal: K = diag(theta) (thesis 5.3.5, eq. (5.4)), k = m =
//              min(action_dim, state_dim); K(i, i) = theta[i], other entries 0.
//              grad_i = s_i (P r)_i,  Hess_ii' = -s_i s_i' P_ii'
//              (i.e. -(s s^T) o P restricted to the first m indices).
//
// GaussianRbfPolicy, eq. (5.8) / B.6 (scalar action):
//
//   pi_w(a|s) = N(a; w^T phi(s), sigma^2),
//   phi_i(s) = exp(-delta_i ||s - c_i||^2)  (i < num_centres),
//   plus, optionally, a constant bias feature phi_last(s) = 1.
//
//   grad log pi = (a - w^T phi(s)) phi(s) / sigma^2
//   Hess log pi = -phi(s) phi(s)^T / sigma^2
//
// The thesis's B.6 writes the Hessian as (a - y) phi phi^T / sigma^2, which is
// wrong: differentiating (a - w^T phi) phi / sigma^2 w.r.t. w gives
// -phi phi^T / sigma^2 (independent of a; the finite-difference tests in
// tests/core/continuous/gaussian_policy_test.cc check this).
//
// Per-sample methods have preconditions (sizes) that callers check; they are
// asserted in debug builds. Create() and the Fit*() functions validate their
// inputs and return InvalidArgument naming the offending field.
#ifndef CRIRL_CORE_CONTINUOUS_GAUSSIAN_POLICY_H_
#define CRIRL_CORE_CONTINUOUS_GAUSSIAN_POLICY_H_

#include <cstdint>
#include <random>
#include <vector>

#include "absl/status/statusor.h"
#include "core/base/types.h"
#include "core/continuous/continuous_dataset.h"

namespace crirl {

enum class GainStructure {
  kFull,      // theta = vec(K), column-major, action_dim * state_dim entries
  kDiagonal,  // theta = diag(K), min(action_dim, state_dim) entries
};

class GaussianLinearPolicy {
 public:
  // `covariance` is Sigma (action_dim x action_dim, symmetric to 1e-12
  // relative, positive definite, finite); state_dim >= 1. Errors name the
  // field: "covariance: ...", "state_dim: ...".
  static absl::StatusOr<GaussianLinearPolicy> Create(
      Matrix covariance, int32_t state_dim, GainStructure structure = GainStructure::kFull);

  int32_t state_dim() const { return state_dim_; }
  int32_t action_dim() const { return static_cast<int32_t>(covariance_.rows()); }
  GainStructure structure() const { return structure_; }
  int32_t num_params() const;
  const Matrix& covariance() const { return covariance_; }
  const Matrix& precision() const { return precision_; }  // Sigma^{-1}

  // theta <-> K (action_dim x state_dim) in the layout described above.
  // ThetaFromGain ignores off-diagonal entries of K for kDiagonal.
  Matrix Gain(ConstVectorRef theta) const;
  Vector ThetaFromGain(ConstMatrixRef gain) const;

  // Preconditions: theta.size() == num_params(), s.size() == state_dim(),
  // a.size() == action_dim().
  Vector Mean(ConstVectorRef theta, ConstVectorRef s) const;  // K s
  double LogDensity(ConstVectorRef theta, ConstVectorRef s, ConstVectorRef a) const;
  Vector Score(ConstVectorRef theta, ConstVectorRef s, ConstVectorRef a) const;       // size k
  Matrix LogHessian(ConstVectorRef theta, ConstVectorRef s, ConstVectorRef a) const;  // k x k
  // a = K s + L z with Sigma = L L^T, z ~ N(0, I).
  Vector Sample(ConstVectorRef theta, ConstVectorRef s, std::mt19937_64* rng) const;

  // L^{-1} x for Sigma = L L^T, per column of x (action_dim x m): then
  // log pi(a|s) = log_normalizer() - ||L^{-1} a - L^{-1} K s||^2 / 2, which
  // lets callers evaluate many (s, a) combinations from whitened columns.
  Matrix Whiten(ConstMatrixRef x) const;
  double log_normalizer() const { return log_norm_; }

  // Batch versions over n samples: states n x state_dim, actions n x
  // action_dim (row j = sample j).
  Vector LogDensities(ConstVectorRef theta, ConstMatrixRef states, ConstMatrixRef actions) const;
  Matrix ScoreMatrix(ConstVectorRef theta, ConstMatrixRef states,
                     ConstMatrixRef actions) const;  // n x k
  // sum_j Hess log pi(a_j|s_j) (the Hessian is action- and theta-free).
  Matrix LogHessianSum(ConstMatrixRef states) const;  // k x k

 private:
  GaussianLinearPolicy(Matrix covariance, Matrix precision, Matrix cholesky, double log_norm,
                       int32_t state_dim, GainStructure structure)
      : covariance_(std::move(covariance)),
        precision_(std::move(precision)),
        cholesky_(std::move(cholesky)),
        log_norm_(log_norm),
        state_dim_(state_dim),
        structure_(structure) {}
  int32_t num_diagonal() const;

  Matrix covariance_;
  Matrix precision_;
  Matrix cholesky_;  // lower L, Sigma = L L^T
  double log_norm_;  // -1/2 log det(2 pi Sigma)
  int32_t state_dim_;
  GainStructure structure_;
};

class GaussianRbfPolicy {
 public:
  // `centres` is num_centres x state_dim (row i = c_i, finite, non-empty);
  // `deltas` has size 1 (shared) or num_centres, each > 0 and finite (the
  // thesis uses delta = 0.01); `variance` = sigma^2 > 0 (thesis: 0.01);
  // `bias_feature` appends phi = 1 as the last feature.
  static absl::StatusOr<GaussianRbfPolicy> Create(Matrix centres, Vector deltas, double variance,
                                                  bool bias_feature = false);
  // A regular grid of centres: counts[d] >= 1 points per dimension, evenly
  // spaced on [lower[d], upper[d]] (the midpoint when counts[d] == 1); the
  // last dimension varies fastest. Thesis 5.4: lower = (-4, -3), upper =
  // (4, 3), counts = {40, 40}.
  static absl::StatusOr<Matrix> GridCentres(ConstVectorRef lower, ConstVectorRef upper,
                                            const std::vector<int32_t>& counts);

  int32_t state_dim() const { return static_cast<int32_t>(centres_.cols()); }
  int32_t num_centres() const { return static_cast<int32_t>(centres_.rows()); }
  int32_t num_params() const { return num_centres() + (bias_feature_ ? 1 : 0); }
  bool bias_feature() const { return bias_feature_; }
  double variance() const { return variance_; }
  const Matrix& centres() const { return centres_; }
  const Vector& deltas() const { return deltas_; }  // size num_centres

  // Preconditions: theta.size() == num_params(), s.size() == state_dim().
  Vector Features(ConstVectorRef s) const;                    // phi(s), size k
  Matrix FeatureMatrix(ConstMatrixRef states) const;          // n x k, row j = phi(s_j)^T
  double Mean(ConstVectorRef theta, ConstVectorRef s) const;  // w^T phi(s)
  double LogDensity(ConstVectorRef theta, ConstVectorRef s, double a) const;
  Vector Score(ConstVectorRef theta, ConstVectorRef s, double a) const;
  Matrix LogHessian(ConstVectorRef theta, ConstVectorRef s,
                    double a) const;  // -phi phi^T / sigma^2
  double Sample(ConstVectorRef theta, ConstVectorRef s, std::mt19937_64* rng) const;

  // Batch versions: states n x state_dim, actions n x 1.
  Vector LogDensities(ConstVectorRef theta, ConstMatrixRef states, ConstMatrixRef actions) const;
  Matrix ScoreMatrix(ConstVectorRef theta, ConstMatrixRef states,
                     ConstMatrixRef actions) const;   // n x k
  Matrix LogHessianSum(ConstMatrixRef states) const;  // -Phi^T Phi / sigma^2

 private:
  GaussianRbfPolicy(Matrix centres, Vector deltas, double variance, bool bias_feature)
      : centres_(std::move(centres)),
        deltas_(std::move(deltas)),
        variance_(variance),
        bias_feature_(bias_feature) {}

  Matrix centres_;
  Vector deltas_;
  double variance_;
  bool bias_feature_;
};

// Closed-form behavioural cloning (maximum likelihood, thesis B.7) with a
// ridge term: the MAP estimate under the prior "each column of K ~ N(0,
// Sigma / ridge)", i.e. theta minimises
//
//   sum_j (a_j - K s_j)^T Sigma^{-1} (a_j - K s_j) + ridge * tr(K^T Sigma^{-1} K)
//
// (-2 x log-likelihood + penalty). Scaling the penalty by Sigma^{-1} makes
// `ridge` act exactly as in ordinary ridge regression:
//   kFull:      K^T = (S^T S + ridge I)^{-1} S^T A   (ridge = 0: the ML
//               estimate, independent of Sigma as OLS = GLS here);
//   kDiagonal:  (P_m o G_m + ridge diag(P_m)) k = diag(S^T A P)_m with
//               G = S^T S, P = Sigma^{-1} and o the elementwise product. For a
//               diagonal Sigma (the thesis's 5.3.5 setting) this decouples into
//               the per-component k_i = sum_j s_ji a_ji / (sum_j s_ji^2 + ridge);
//               for a correlated Sigma it is the exact (coupled) ML estimate.
//   RBF:        w = (Phi^T Phi + ridge I)^{-1} Phi^T a  (B.7 plus ridge).
//
// ridge >= 0. The normal equations are solved by Cholesky (LDL^T); when they
// are numerically singular (reciprocal condition estimate < 1e-15 or a
// pivot below 1e-15 * dim * the largest pivot, e.g.
// nearly collinear RBF features and ridge = 0) the fit fails with
// InvalidArgument "ridge: ..." suggesting a positive ridge. Other errors name
// the field: "states", "actions", "ridge".
absl::StatusOr<Vector> FitGaussianLinearPolicy(const GaussianLinearPolicy& policy,
                                               ConstMatrixRef states, ConstMatrixRef actions,
                                               double ridge = 0.0);
absl::StatusOr<Vector> FitGaussianRbfPolicy(const GaussianRbfPolicy& policy, ConstMatrixRef states,
                                            ConstMatrixRef actions, double ridge = 0.0);
// Every step of every episode (ValidateContinuousDataset'd first).
absl::StatusOr<Vector> FitGaussianLinearPolicy(const GaussianLinearPolicy& policy,
                                               const ContinuousDataset& dataset,
                                               double ridge = 0.0);
absl::StatusOr<Vector> FitGaussianRbfPolicy(const GaussianRbfPolicy& policy,
                                            const ContinuousDataset& dataset, double ridge = 0.0);

}  // namespace crirl

#endif  // CRIRL_CORE_CONTINUOUS_GAUSSIAN_POLICY_H_
