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
#ifndef CRIRL_CORE_STEPS_POLICY_HESSIAN_H_
#define CRIRL_CORE_STEPS_POLICY_HESSIAN_H_

#include <cstdint>
#include <functional>
#include <vector>

#include "absl/status/statusor.h"
#include "core/base/progress.h"
#include "core/base/types.h"
#include "core/finite/boltzmann_policy.h"
#include "core/finite/trajectory.h"
#include "core/finite/visited_pairs.h"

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

// How HessianEstimator::Create forms the finite estimator's per-episode terms.
enum class HessianConstruction { kStructured, kPerEpisode };

class HessianEstimator {
 public:
  // The finite (eps-Boltzmann) estimator. The per-step score and log-policy
  // Hessian depend only on the pair, so every per-episode sum is a
  // count-weighted sum over the visited pairs (docs/algorithm.md, choice 6,
  // "Structured estimator"): g_e = S^T c_e, tr(M_e) and w_e = ||M_e||_F^2 come
  // from per-state factors without forming M_e, and
  //   sum_e coeffs_e M_e = G diag(coeffs) G^T
  //                        + sum_s kron(sum_{j in s} (C coeffs)_j m_j, z_s z_s^T)
  // (C the |D| x N visit counts). Cost O(steps + N k + sum_e sum_s nnz(z_s)^2
  // |A|^2) to build, O(N k^2 + |S| k^2) per Hessian. The M_e are also stored
  // (for batched Hessians: tr-heu, SDP criteria) when N k^2 doubles fit in
  // `max_cached_doubles`; pass 0 when only a few Hessians are needed.
  // `scores` is borrowed (its per-pair m_j) and must outlive the estimator.
  // Reports the phase-local fraction (wrap the callback with SubProgress).
  // CancelledError if the callback asks to stop.
  // HessianConstruction::kPerEpisode is the reference construction the
  // structured one replaced: it forms every M_e (O(steps k^2)) and takes
  // tr(M_e), ||M_e||^2 from it; Combine sums the cached or rebuilt M_e. Kept
  // so tests can compare the two to round-off.
  static absl::StatusOr<HessianEstimator> Create(
      const BoltzmannPolicy& policy, const VisitedPairs& pairs, const FiniteDataset& dataset,
      const ScoreMatrix& scores, int64_t max_cached_doubles, const ProgressCallback& progress,
      HessianConstruction construction = HessianConstruction::kStructured);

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
  // The same product in blocks of `block_cols` columns of psi, calling
  // `poll` before each block and returning its first error (a cancel); the
  // blocks are independent, so the result equals the one-shot product.
  absl::StatusOr<Matrix> HTransposeTimes(ConstMatrixRef psi, Eigen::Index block_cols,
                                         const std::function<absl::Status()>& poll) const;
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

  // The maps v -> H_i v, H_i = sum_e coeffs(e, i) M_e, for the b columns of
  // an N x b coefficient block (coeffs = h^T psi: H_i = H(psi_i)), for
  // iterative eigensolvers. On the structured estimator the products are
  // matrix-free:
  //   H_i v = S^T C diag(coeffs_i) C^T S v
  //           + sum_s kron(m_s(coeffs_i), z_s z_s^T) v
  // (G = S^T C; m_s(c) = sum_{j in s} (C c)_j m_j), O(sum_s nnz(z_s) |A|
  // + |S_D| |A|^2 + |D| |A| + nnz(C)) per product instead of O(k^2) for a
  // formed H_i and O(N k^2) to form it. Other estimators form the b
  // Hessians once (Combine) and multiply. Borrows the estimator.
  class Products {
   public:
    int32_t size() const { return static_cast<int32_t>(coeffs_.cols()); }
    int32_t num_params() const { return est_->k_; }
    // out = H_i v (k).
    void Apply(int32_t i, ConstVectorRef v, Eigen::Ref<Vector> out);

   private:
    friend class HessianEstimator;
    explicit Products(const HessianEstimator* est) : est_(est) {}
    const HessianEstimator* est_;
    Matrix coeffs_;           // N x b
    // Structured: m_s(coeffs_i) as |A|^2 x (num visited states) per i,
    // column-major |A| x |A|; the action factors c_j as |A| x |D|.
    std::vector<Matrix> state_hessians_;
    Matrix action_scores_;
    // Scratch of Apply: S v (|D|), C^T S v (N), per-state G_s^T v (|A| x
    // num visited states).
    Vector pair_values_, episode_values_, work_;
    Matrix state_values_;
    std::vector<Matrix> formed_;  // other estimators: the b Hessians
  };
  Products MakeProducts(ConstMatrixRef coeffs) const;

  // REINFORCE gradient estimate (2.36) with the scalar optimal baseline
  // b = sum ||g_e||^2 R_e / sum ||g_e||^2, for a reward over D.
  Vector Gradient(ConstVectorRef psi) const;

 private:
  HessianEstimator() = default;
  int32_t num_episodes_from_counts() const { return static_cast<int32_t>(counts_.cols()); }
  // Shared set-up of both finite constructions: counts, g_e, feature rows.
  static HessianEstimator Prepare(const BoltzmannPolicy& policy, const VisitedPairs& pairs,
                                  const FiniteDataset& dataset, const ScoreMatrix& scores);
  Matrix BuildEpisodeMatrix(int32_t e) const;
  // Forms every M_e, polling every `poll_every` episodes (message `label` e
  // "of" N); keeps tr(M_e), ||M_e||_F^2 in trace_m_, w_ if `norms`, and the
  // M_e themselves in m_all_ if `cache`.
  absl::Status FormEpisodeMatrices(const ProgressCallback& progress, int32_t poll_every,
                                   const char* label, bool cache, bool norms);
  // tr(M_e) and ||M_e||_F^2 of the structured form (fills trace_m_, w_).
  absl::Status StructuredEpisodeNorms(const ProgressCallback& progress);
  // sum_e coeffs_e M_e from the structured form.
  Matrix StructuredCombine(ConstVectorRef coeffs) const;
  // Fills mean_visits_, t_ and the gradient baseline weights from g_,
  // trace_m_, w_ and gamma_.
  void FinishBaseline();
  const ScoreMatrix* scores_ = nullptr;  // borrowed: action_hessian per pair
  bool structured_ = false;             // Combine via StructuredCombine
  int32_t num_actions_ = 0;
  // Finite data: visit counts C (|D| x N) and, per visited state v (in
  // pairs.states() order), its pairs [state_begin_[v], state_begin_[v+1])
  // and its active feature row as a sparse support (feature_index_,
  // feature_value_ in [feature_begin_[v], feature_begin_[v+1])).
  SparseMatrix counts_;
  std::vector<int32_t> pair_vstate_;
  std::vector<int32_t> state_begin_;
  std::vector<int32_t> feature_begin_;
  std::vector<int32_t> feature_index_;
  std::vector<double> feature_value_;
  int32_t num_active_features_ = 0;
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

#endif  // CRIRL_CORE_STEPS_POLICY_HESSIAN_H_
