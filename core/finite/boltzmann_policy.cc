#include "core/finite/boltzmann_policy.h"

#include <cassert>
#include <cmath>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace crirl {

absl::StatusOr<BoltzmannPolicy> BoltzmannPolicy::Create(Matrix state_features,
                                                        int32_t num_actions, double eps) {
  if (state_features.rows() == 0 || state_features.cols() == 0) {
    return absl::InvalidArgumentError("state_features: feature matrix is empty");
  }
  if (!state_features.allFinite()) {
    return absl::InvalidArgumentError("state_features: contains NaN or infinite values");
  }
  if (num_actions < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("num_actions: ", num_actions, " must be at least 1"));
  }
  if (!(eps >= 0.0 && eps < 1.0)) {
    return absl::InvalidArgumentError(absl::StrCat("eps: ", eps, " is outside [0, 1)"));
  }
  return BoltzmannPolicy(std::move(state_features), num_actions, eps);
}

absl::StatusOr<BoltzmannPolicy> BoltzmannPolicy::CreateTabular(int32_t num_states,
                                                               int32_t num_actions,
                                                               double eps) {
  if (num_states < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("num_states: ", num_states, " must be at least 1"));
  }
  return Create(Matrix::Identity(num_states, num_states), num_actions, eps);
}

Vector BoltzmannPolicy::Softmax(ConstVectorRef theta, int32_t s) const {
  assert(theta.size() == num_params());
  const int32_t nf = num_features();
  // theta viewed as num_features x num_actions (column a = theta_a).
  Eigen::Map<const Matrix> theta_mat(theta.data(), nf, num_actions_);
  Vector logits = theta_mat.transpose() * features_.row(s).transpose();
  logits.array() -= logits.maxCoeff();
  Vector p = logits.array().exp();
  p /= p.sum();
  return p;
}

Vector BoltzmannPolicy::Probabilities(ConstVectorRef theta, int32_t s) const {
  Vector p = Softmax(theta, s);
  return ((1.0 - eps_) * p.array() + eps_ / num_actions_).matrix();
}

Matrix BoltzmannPolicy::ProbabilityTable(ConstVectorRef theta) const {
  Eigen::Map<const Matrix> theta_mat(theta.data(), num_features(), num_actions_);
  Matrix logits = features_ * theta_mat;  // num_states x num_actions
  Eigen::VectorXd row_max = logits.rowwise().maxCoeff();
  logits.colwise() -= row_max;
  Matrix p = logits.array().exp();
  p.array().colwise() /= p.rowwise().sum().array();
  return ((1.0 - eps_) * p.array() + eps_ / num_actions_).matrix();
}

double BoltzmannPolicy::LogProb(ConstVectorRef theta, int32_t s, int32_t a) const {
  if (eps_ == 0.0) {
    // In log space: softmax probabilities underflow to 0 for large logits.
    Eigen::Map<const Matrix> theta_mat(theta.data(), num_features(), num_actions_);
    const Vector logits = theta_mat.transpose() * features_.row(s).transpose();
    const double mx = logits.maxCoeff();
    return logits(a) - mx - std::log((logits.array() - mx).exp().sum());
  }
  return std::log(Probabilities(theta, s)(a));
}

void BoltzmannPolicy::ActionFactors(ConstVectorRef theta, int32_t s, int32_t a, Vector* c,
                                    Matrix* m) const {
  ActionFactorsFromSoftmax(Softmax(theta, s), a, c, m);
}

void BoltzmannPolicy::ActionFactorsFromSoftmax(ConstVectorRef p, int32_t a, Vector* c,
                                               Matrix* m) const {
  const double pi_a = (1.0 - eps_) * p(a) + eps_ / num_actions_;
  // u = grad W / W in action space (see header). For eps = 0, u = e_a
  // exactly; computing it as p_a / p_a would give NaN once p_a underflows.
  // u is built in c's storage and m in its own, so a caller that reuses c
  // and m across pairs (behavioural cloning's Evaluate) allocates nothing.
  Vector local;
  Vector& u = c != nullptr ? *c : local;
  if (eps_ == 0.0) {
    u.setZero(num_actions_);
    u(a) = 1.0;
  } else {
    u = (eps_ / num_actions_) * p / pi_a;
    u(a) += (1.0 - eps_) * p(a) / pi_a;
  }
  if (m != nullptr) {
    m->resize(num_actions_, num_actions_);
    m->noalias() = p * p.transpose();
    m->noalias() -= u * u.transpose();
  }
  u -= p;  // c = u - p
  if (m != nullptr) m->diagonal() += u;
}

Vector BoltzmannPolicy::Score(ConstVectorRef theta, int32_t s, int32_t a) const {
  Vector c;
  ActionFactors(theta, s, a, &c, nullptr);
  const int32_t nf = num_features();
  Vector g(num_params());
  for (int32_t b = 0; b < num_actions_; ++b) {
    g.segment(b * nf, nf) = c(b) * features_.row(s).transpose();
  }
  return g;
}

Matrix BoltzmannPolicy::LogHessian(ConstVectorRef theta, int32_t s, int32_t a) const {
  Matrix m;
  ActionFactors(theta, s, a, nullptr, &m);
  const int32_t nf = num_features();
  const Matrix zz = features_.row(s).transpose() * features_.row(s);
  Matrix h(num_params(), num_params());
  for (int32_t b = 0; b < num_actions_; ++b)
    for (int32_t d = 0; d < num_actions_; ++d) h.block(b * nf, d * nf, nf, nf) = m(b, d) * zz;
  return h;
}

}  // namespace crirl
