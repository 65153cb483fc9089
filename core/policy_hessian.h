// Per-trajectory terms of the REINFORCE-like policy-Hessian estimator with the
// optimal baseline, thesis eq. (2.39) and Alg. 4.1 step 6:
//
//   H(psi) = (1/N) sum_e M_e (R_e(psi) - b(psi)),
//   M_e = g_e g_e^T + sum_t Hess log pi(a_t|s_t),   g_e = sum_t grad log pi,
//   R_e(psi) = sum_t gamma^t psi(s_t, a_t) = Gamma[:, e]^T psi,
//   b(psi) = sum_e w_e R_e(psi) / sum_e w_e,        w_e = ||vec M_e||^2
//
// (the scalar optimal baseline of 2.39). Both R_e and b are linear in psi, so
// H(psi) = sum_e (h_e^T psi) M_e with h_e = (Gamma[:, e] - sum_i w_i Gamma[:, i]
// / sum w) / N: psi enters only through the |D| x N matrix h
// (docs/algorithm.md). tr H(psi) = t^T psi with t = h tr(M).
#ifndef CRIRL_CORE_POLICY_HESSIAN_H_
#define CRIRL_CORE_POLICY_HESSIAN_H_

#include <cstdint>
#include <functional>
#include <vector>

#include "absl/status/statusor.h"
#include "core/boltzmann_policy.h"
#include "core/progress.h"
#include "core/trajectory.h"
#include "core/types.h"
#include "core/visited_pairs.h"

namespace crirl {

// Scores on D restricted to the "active" parameters: theta_a[f] for features
// f that are non-zero in some visited state. The other parameters have zero
// score and zero Hessian on every visited pair, so dropping them changes no
// ECO-Q/ECO-R and no non-zero Hessian eigenvalue (docs/algorithm.md).
struct ScoreMatrix {
  Matrix scores;                     // |D| x k_active, row j = grad log pi at pair j
  std::vector<int32_t> active_params;  // indices into theta, increasing
  std::vector<int32_t> active_features;
  std::vector<Vector> action_score;  // per pair, c_j (|A|) with score = kron(c_j, zeta)
  std::vector<Matrix> action_hessian;  // per pair, m_j (|A| x |A|)
};
ScoreMatrix ComputeScores(const BoltzmannPolicy& policy, ConstVectorRef theta,
                          const VisitedPairs& pairs);

class HessianEstimator {
 public:
  // Builds g_e, tr(M_e), w_e and h. M_e are cached when N k^2 doubles fit in
  // `max_cached_doubles`, otherwise rebuilt on demand. Reports the phase-local
  // fraction (wrap the callback with SubProgress). CancelledError if the
  // callback asks to stop.
  static absl::StatusOr<HessianEstimator> Create(const BoltzmannPolicy& policy,
                                                 const VisitedPairs& pairs,
                                                 const FiniteDataset& dataset,
                                                 const ScoreMatrix& scores,
                                                 int64_t max_cached_doubles,
                                                 const ProgressCallback& progress);

  // Generic form for any policy model: `episode_scores` is k x N (g_e),
  // `episode_matrices[e]` = M_e (k x k), `discounted_visits` is Gamma
  // (|D| x N). Used by continuous CR-IRL, where each sample is a pair.
  static absl::StatusOr<HessianEstimator> FromEpisodeTerms(
      Matrix episode_scores, const std::vector<Matrix>& episode_matrices,
      const SparseMatrix& discounted_visits);

  int32_t num_params() const { return k_; }
  int32_t num_episodes() const { return static_cast<int32_t>(trace_m_.size()); }
  int32_t num_pairs() const { return static_cast<int32_t>(gamma_.rows()); }
  bool cached() const { return m_all_.size() > 0; }
  // h (|D| x N) is kept factored, h = (Gamma - m 1^T) / N with Gamma sparse
  // and m = Gamma w / sum w, so no dense |D| x N matrix is ever held.
  // h^T psi (N x p): H(psi.col(i)) = sum_e (h^T psi)(e, i) M_e.
  Matrix HTransposeTimes(ConstMatrixRef psi) const;
  // h c (|D| x p) for N x p coefficients c.
  Matrix HTimes(ConstMatrixRef c) const;
  // Gamma (|D| x N) and m (|D|).
  const SparseMatrix& discounted_visits() const { return gamma_; }
  const Vector& mean_visits() const { return mean_visits_; }
  // The trace functional t (|D|): tr H(psi) = t^T psi.
  const Vector& trace_functional() const { return t_; }
  const Vector& episode_weights() const { return w_; }
  // g_e as columns (k x N).
  const Matrix& episode_scores() const { return g_; }

  // M_e, from the cache or rebuilt.
  Matrix EpisodeMatrix(int32_t e) const;
  // sum_e coeffs[e] M_e (k x k).
  Matrix Combine(ConstVectorRef coeffs) const;
  // H(psi) for one reward over D.
  Matrix Hessian(ConstVectorRef psi) const { return Combine(HTransposeTimes(psi)); }
  // Calls visit(i, H(psi.col(i))) for every column of psi, batching the
  // products when M_e are cached. Stops early and returns false if visit
  // returns false.
  bool ForEachHessian(ConstMatrixRef psi,
                      const std::function<bool(int32_t, const Matrix&)>& visit) const;

  // REINFORCE gradient estimate (2.36) with the scalar optimal baseline
  // b = sum ||g_e||^2 R_e / sum ||g_e||^2, for a reward over D.
  Vector Gradient(ConstVectorRef psi) const;

 private:
  HessianEstimator() = default;
  Matrix BuildEpisodeMatrix(int32_t e) const;
  // Fills mean_visits_, t_ and the gradient baseline weights from g_,
  // trace_m_, w_ and gamma_.
  void FinishBaseline();
  const BoltzmannPolicy* policy_ = nullptr;  // borrowed for rebuilds
  const ScoreMatrix* scores_ = nullptr;
  // Per episode: (pair index, visit count) for rebuilding M_e.
  std::vector<std::vector<std::pair<int32_t, int32_t>>> visits_;
  std::vector<int32_t> pair_state_;
  int32_t k_ = 0;
  Matrix g_;
  Vector trace_m_;
  Vector w_;
  Vector gradient_baseline_weights_;
  SparseMatrix gamma_;  // |D| x N
  Vector mean_visits_;  // Gamma w / sum w
  Vector t_;
  Matrix m_all_;  // k*k x N, column e = vec(M_e), when cached
};

}  // namespace crirl

#endif  // CRIRL_CORE_POLICY_HESSIAN_H_
