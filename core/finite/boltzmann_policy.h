// The eps-Boltzmann policy over state features, thesis eq. (5.1) and B.3:
//
//   pi(a|s) = (1 - eps) exp(theta_a^T zeta_s) / sum_b exp(theta_b^T zeta_s)
//             + eps / |A|
//
// Parameters are laid out action-major: theta[a * num_features + f] is the
// weight of feature f for action a (k = |A| * num_features). Writing
// p = softmax(theta^T zeta_s) and
//   u_b = ((1 - eps) p_a [b == a] + (eps / |A|) p_b) / pi(a|s)
// (the "W" terms of B.3 divided by W), the derivatives are Kronecker products
// with zeta_s:
//   grad log pi(a|s) = (u - p) (x) zeta_s                              (B.4)
//   Hess log pi(a|s) = [diag(u) - u u^T - diag(p) + p p^T] (x) zeta_s zeta_s^T
// The second part is -(Hessian of log sum exp) = -(diag(p) - p p^T): the
// thesis's (B.5) adds it with a plus sign, which is wrong (the finite-
// difference tests in tests/core/finite/boltzmann_policy_test.cc fail with it).
#ifndef CRIRL_CORE_FINITE_BOLTZMANN_POLICY_H_
#define CRIRL_CORE_FINITE_BOLTZMANN_POLICY_H_

#include <cstdint>

#include "absl/status/statusor.h"
#include "core/base/types.h"

namespace crirl {

class BoltzmannPolicy {
 public:
  // `state_features` is num_states x num_features (row s = zeta_s);
  // 0 <= eps < 1. InvalidArgument for empty/non-finite features or bad eps.
  static absl::StatusOr<BoltzmannPolicy> Create(Matrix state_features,
                                                int32_t num_actions, double eps);
  // Tabular (one-hot) features: zeta_s = e_s, k = num_states * num_actions.
  static absl::StatusOr<BoltzmannPolicy> CreateTabular(int32_t num_states,
                                                       int32_t num_actions, double eps);

  int32_t num_states() const { return static_cast<int32_t>(features_.rows()); }
  int32_t num_actions() const { return num_actions_; }
  int32_t num_features() const { return static_cast<int32_t>(features_.cols()); }
  int32_t num_params() const { return num_actions_ * num_features(); }
  double eps() const { return eps_; }
  const Matrix& features() const { return features_; }

  // Action probabilities pi(.|s) (size num_actions). Preconditions (checked
  // by callers, asserted in debug): theta.size() == num_params(),
  // 0 <= s < num_states().
  Vector Probabilities(ConstVectorRef theta, int32_t s) const;
  // All probabilities, num_states x num_actions.
  Matrix ProbabilityTable(ConstVectorRef theta) const;
  double LogProb(ConstVectorRef theta, int32_t s, int32_t a) const;
  // grad_theta log pi(a|s), size num_params().
  Vector Score(ConstVectorRef theta, int32_t s, int32_t a) const;
  // Hess_theta log pi(a|s), num_params() x num_params().
  Matrix LogHessian(ConstVectorRef theta, int32_t s, int32_t a) const;

  // The action-space factors of the Kronecker forms above: `c = u - p`
  // (size |A|) and `m = diag(u) - u u^T - diag(p) + p p^T` (|A| x |A|), so
  // that Score = kron(c, zeta_s) and LogHessian = kron(m, zeta_s zeta_s^T).
  // Lets callers accumulate sums without forming k x k matrices per pair.
  void ActionFactors(ConstVectorRef theta, int32_t s, int32_t a, Vector* c,
                     Matrix* m) const;
  // The same factors from softmax(theta^T zeta_s) = `softmax` (size
  // num_actions, e.g. one row of a batched logits product), for callers that
  // evaluate many states at once (behavioural cloning).
  void ActionFactorsFromSoftmax(ConstVectorRef softmax, int32_t a, Vector* c, Matrix* m) const;

 private:
  BoltzmannPolicy(Matrix features, int32_t num_actions, double eps)
      : features_(std::move(features)), num_actions_(num_actions), eps_(eps) {}
  // softmax(theta^T zeta_s), computed with the max subtracted.
  Vector Softmax(ConstVectorRef theta, int32_t s) const;

  Matrix features_;
  int32_t num_actions_;
  double eps_;
};

}  // namespace crirl

#endif  // CRIRL_CORE_FINITE_BOLTZMANN_POLICY_H_
