// Gradient Inverse Reinforcement Learning (GIRL, thesis 3.6.1, [94]) with a
// linear reward R_w(s, a) = sum_i w_i psi_i(s, a) on the simplex:
//
//   grad J(theta, w) = sum_i w_i grad J_i(theta)                    (3.22)
//   w^A = argmin_{w in simplex} || sum_i w_i grad J_i(theta^E) ||_2   (3.23)
//
// grad J_i is estimated from the expert's episodes with the policy-gradient
// estimators of core/eval/policy_gradient.h (reward r_t = psi_i(s_t, a_t)),
// at the expert's ML policy parameters. With G = [grad J_1 ... grad J_q]
// (num_params x q), the problem is the convex QP min_{w in simplex}
// w^T G^T G w, solved exactly (core/eval/simplex_qp.h).
//
// The thesis's "GIRL-square" and "GIRL-abs-val" (5.3) are two choices of
// the features psi, R = w1 s^2 + w2 a^2 and R = w1 |s| + w2 |a|, both with w
// on the simplex; LqgGirlFeatures builds them (negated, see there).
#ifndef CRIRL_CORE_EVAL_GIRL_H_
#define CRIRL_CORE_EVAL_GIRL_H_

#include <cstdint>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/base/types.h"
#include "core/continuous/continuous_dataset.h"
#include "core/continuous/gaussian_policy.h"
#include "core/eval/policy_gradient.h"
#include "core/eval/simplex_qp.h"

namespace crirl::eval {

struct GirlOptions {
  GradientEstimator estimator = GradientEstimator::kGpomdp;
  SimplexQpOptions qp;
  absl::Status Validate() const { return qp.Validate(); }
};

struct GirlResult {
  Vector weights;                 // q, on the simplex
  Matrix feature_gradients;       // num_params x q, column i = grad J_i estimate
  Matrix feature_standard_errors; // num_params x q
  Vector residual_gradient;       // G w, num_params
  double residual_gradient_norm = 0.0;  // || G w ||_2
  Vector reward;                  // per sample, psi w (episodes in order)
  SimplexQpResult qp;
};

// GIRL from per-episode scores (T_i x num_params) and features (T_i x q),
// gamma in (0, 1]. InvalidArgument on mismatched shapes / fewer than 2
// episodes / non-finite values (EstimateGradient's checks).
absl::StatusOr<GirlResult> GirlFromScores(const std::vector<Matrix>& episode_scores,
                                          const std::vector<Matrix>& episode_features,
                                          double gamma, const GirlOptions& options = {});

// GIRL on continuous expert data with the Gaussian linear policy at its ML
// parameters theta (FitGaussianLinearPolicy). `features` is
// dataset.NumSteps() x q, rows in the order of StackedStates().
absl::StatusOr<GirlResult> Girl(const ContinuousDataset& expert,
                                const GaussianLinearPolicy& policy, ConstVectorRef theta,
                                ConstMatrixRef features, const GirlOptions& options = {});

enum class LqgGirlFeatures {
  kSquare,         // psi = (-||s||_2^2, -||a||_2^2)   (GIRL-square)
  kAbsoluteValue,  // psi = (-||s||_1,   -||a||_1)     (GIRL-abs-val)
};

// The q = 2 LQG reward features for samples (rows): states n x state_dim,
// actions n x action_dim. Negated with respect to the thesis's
// w1 s^2 + w2 a^2 so that simplex weights give a penalty, as the LQG reward
// -q s^2 - r a^2 (planted weights (q, r) / (q + r)); the GIRL objective is
// invariant under negating all features, so the recovered w is the same.
// InvalidArgument if the row counts differ.
absl::StatusOr<Matrix> LqgRewardFeatures(ConstMatrixRef states, ConstMatrixRef actions,
                                         LqgGirlFeatures kind);

}  // namespace crirl::eval

#endif  // CRIRL_CORE_EVAL_GIRL_H_
