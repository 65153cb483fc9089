// Likelihood-ratio policy-gradient estimators over sampled episodes and the
// Adam step used by the forward-RL evaluator (thesis 2.5.2, 2.5.3).
//
// Input is generic: per episode, per step t, the score vector
// grad_theta log pi(a_t|s_t) (row t of `scores`) and the reward r_t. The
// estimators are
//
//   REINFORCE, Alg. 2.7 (eq. 2.36) with the optimal component-wise baseline
//     g_i   = sum_t grad log pi(a_t|s_t),    R_i = sum_t gamma^t r_t
//     b_j   = sum_i g_ij^2 R_i / sum_i g_ij^2
//     x_ij  = g_ij (R_i - b_j),              grad_j = mean_i x_ij
//
//   G(PO)MDP, Alg. 2.8 with the optimal time-variant component-wise baseline
//     G_ijt = sum_{t' <= t} d/dtheta_j log pi(a_t'|s_t')
//     b_jt  = sum_i G_ijt^2 gamma^t r_it / sum_i G_ijt^2
//     x_ij  = sum_t G_ijt (gamma^t r_it - b_jt),   grad_j = mean_i x_ij
//
// Episodes of different lengths: G(PO)MDP runs t over 0..H-1 with H the
// longest episode, and a shorter episode i (length T_i) is padded with
// r_it = 0 and G_ijt = G_ij,T_i-1 for t >= T_i (the episode has ended:
// no more rewards and no more actions). Padding rather than dropping ended
// episodes from the time-t baseline keeps the estimator unbiased: E[G_ijt] = 0
// holds for the padded sum, while E[G_ijt | episode still running at t] does
// not in general (survival depends on past actions).
//
// Standard errors: the per-episode terms x_i are treated as i.i.d. and
// se_j = std_i(x_ij) / sqrt(N) (sample standard deviation, N - 1). The
// baseline is estimated from the same N episodes (as in Alg. 2.7/2.8 with
// n = N), which adds an O(1/N) bias the standard error does not include.
#ifndef CRIRL_CORE_EVAL_POLICY_GRADIENT_H_
#define CRIRL_CORE_EVAL_POLICY_GRADIENT_H_

#include <cstdint>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/base/types.h"

namespace crirl::eval {

enum class GradientEstimator {
  kReinforce,  // Alg. 2.7, optimal component-wise baseline
  kGpomdp,     // Alg. 2.8, optimal time-variant component-wise baseline
};

// One sampled episode as the estimators see it.
struct ScoredEpisode {
  Matrix scores;   // T x num_params, row t = grad log pi(a_t|s_t)
  Vector rewards;  // T, r_t
};

struct GradientEstimate {
  Vector gradient;        // num_params
  Vector standard_error;  // num_params, std of the per-episode terms / sqrt(N)
  // REINFORCE: the baseline b (num_params). G(PO)MDP: empty (the baseline is
  // time-variant, num_params x H, and is not kept).
  Vector baseline;
  int32_t num_episodes = 0;
  double mean_discounted_return = 0.0;  // mean_i sum_t gamma^t r_it
};

// The gradient estimate of `estimator` over `episodes`. InvalidArgument if
// there are fewer than 2 episodes (no standard error), an episode is empty,
// the score widths differ, scores rows != rewards size, a value is not
// finite, or gamma is outside (0, 1]. A zero baseline denominator (a
// component whose score is 0 on every episode) gives b = 0 there.
absl::StatusOr<GradientEstimate> EstimateGradient(const std::vector<ScoredEpisode>& episodes,
                                                  double gamma, GradientEstimator estimator);

struct AdamOptions {
  double learning_rate = 0.001;  // alpha
  double beta1 = 0.9;
  double beta2 = 0.999;
  double epsilon = 1e-8;
  // Kingma & Ba's bias correction of the moment estimates. The thesis
  // authors' Adam has none (m_hat = m, v_hat = v), so its first steps are
  // (1 - beta1) / sqrt(1 - beta2) = 3.16 x learning_rate per component.
  bool bias_correction = true;
  // learning_rate > 0, betas in [0, 1), epsilon > 0, all finite.
  absl::Status Validate() const;
};

// Adam (thesis 2.5.3, Kingma & Ba) as gradient ASCENT:
//   m <- beta1 m + (1 - beta1) g,   v <- beta2 v + (1 - beta2) g^2,
//   theta <- theta + alpha m_hat / (sqrt(v_hat) + eps),
//   m_hat = m / (1 - beta1^t), v_hat = v / (1 - beta2^t)
// (m_hat = m, v_hat = v without bias_correction).
// To minimise f, pass g = -grad f.
class Adam {
 public:
  static absl::StatusOr<Adam> Create(int32_t num_params, const AdamOptions& options = {});

  // One step on *theta. InvalidArgument on size mismatch or a non-finite
  // gradient (theta is then left unchanged).
  absl::Status Ascend(ConstVectorRef gradient, Vector* theta);

  int32_t num_steps() const { return num_steps_; }
  const AdamOptions& options() const { return options_; }

 private:
  Adam(int32_t num_params, const AdamOptions& options)
      : options_(options),
        m_(Vector::Zero(num_params)),
        v_(Vector::Zero(num_params)) {}

  AdamOptions options_;
  Vector m_;
  Vector v_;
  int32_t num_steps_ = 0;
};

}  // namespace crirl::eval

#endif  // CRIRL_CORE_EVAL_POLICY_GRADIENT_H_
