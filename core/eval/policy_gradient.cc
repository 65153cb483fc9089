#include "core/eval/policy_gradient.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"
#include "core/base/validate.h"

namespace crirl::eval {
namespace {

absl::Status ValidateEpisodes(const std::vector<ScoredEpisode>& episodes, double gamma) {
  CRIRL_RETURN_IF_ERROR(CheckDiscount(gamma));
  if (episodes.size() < 2) {
    return absl::InvalidArgumentError(
        absl::StrCat("episodes: ", episodes.size(), " given, at least 2 are needed"));
  }
  const Eigen::Index num_params = episodes[0].scores.cols();
  if (num_params < 1) return absl::InvalidArgumentError("episodes[0].scores: no columns");
  for (size_t i = 0; i < episodes.size(); ++i) {
    const ScoredEpisode& e = episodes[i];
    const std::string name = absl::StrCat("episodes[", i, "]");
    if (e.scores.rows() == 0) return absl::InvalidArgumentError(name + ": empty episode");
    if (e.scores.cols() != num_params) {
      return absl::InvalidArgumentError(absl::StrCat(name, ".scores: ", e.scores.cols(),
                                                     " columns, expected ", num_params));
    }
    if (e.rewards.size() != e.scores.rows()) {
      return absl::InvalidArgumentError(absl::StrCat(name, ".rewards: size ", e.rewards.size(),
                                                     ", expected ", e.scores.rows()));
    }
    if (!e.scores.allFinite()) return absl::InvalidArgumentError(name + ".scores: not finite");
    if (!e.rewards.allFinite()) return absl::InvalidArgumentError(name + ".rewards: not finite");
  }
  return absl::OkStatus();
}

// Baseline numerator / denominator with 0 where the denominator vanishes.
Vector SafeRatio(const Vector& num, const Vector& den) {
  Vector out(num.size());
  for (Eigen::Index j = 0; j < num.size(); ++j) out(j) = den(j) > 0.0 ? num(j) / den(j) : 0.0;
  return out;
}

}  // namespace

absl::StatusOr<GradientEstimate> EstimateGradient(const std::vector<ScoredEpisode>& episodes,
                                                  double gamma, GradientEstimator estimator) {
  if (absl::Status s = ValidateEpisodes(episodes, gamma); !s.ok()) return s;
  const Eigen::Index n = static_cast<Eigen::Index>(episodes.size());
  const Eigen::Index k = episodes[0].scores.cols();

  Vector returns(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Vector& r = episodes[i].rewards;
    double g = 0.0, discount = 1.0;
    for (Eigen::Index t = 0; t < r.size(); ++t) {
      g += discount * r(t);
      discount *= gamma;
    }
    returns(i) = g;
  }

  GradientEstimate out;
  out.num_episodes = static_cast<int32_t>(n);
  out.mean_discounted_return = returns.mean();
  Matrix terms(n, k);  // row i = x_i

  if (estimator == GradientEstimator::kReinforce) {
    Matrix g(n, k);
    for (Eigen::Index i = 0; i < n; ++i) g.row(i) = episodes[i].scores.colwise().sum();
    const Matrix g2 = g.array().square().matrix();
    out.baseline = SafeRatio(g2.transpose() * returns, g2.colwise().sum().transpose());
    for (Eigen::Index i = 0; i < n; ++i) {
      terms.row(i) = g.row(i).array() * (returns(i) - out.baseline.transpose().array());
    }
  } else {
    Eigen::Index horizon = 0;
    for (const ScoredEpisode& e : episodes) horizon = std::max(horizon, e.scores.rows());
    Matrix cumulative = Matrix::Zero(n, k);  // row i = G_i,t
    Vector discounted_reward(n);
    terms.setZero();
    double discount = 1.0;
    for (Eigen::Index t = 0; t < horizon; ++t) {
      for (Eigen::Index i = 0; i < n; ++i) {
        const ScoredEpisode& e = episodes[i];
        if (t < e.scores.rows()) {
          cumulative.row(i) += e.scores.row(t);
          discounted_reward(i) = discount * e.rewards(t);
        } else {
          discounted_reward(i) = 0.0;  // padding, see the header
        }
      }
      const Matrix c2 = cumulative.array().square().matrix();
      const Vector b = SafeRatio(c2.transpose() * discounted_reward, c2.colwise().sum().transpose());
      for (Eigen::Index i = 0; i < n; ++i) {
        terms.row(i).array() +=
            cumulative.row(i).array() * (discounted_reward(i) - b.transpose().array());
      }
      discount *= gamma;
    }
  }

  out.gradient = terms.colwise().mean().transpose();
  const Matrix centred = terms.rowwise() - out.gradient.transpose();
  const Vector variance = centred.array().square().colwise().sum().transpose() /
                          static_cast<double>(n - 1);
  out.standard_error = (variance / static_cast<double>(n)).array().sqrt().matrix();
  if (!out.gradient.allFinite() || !out.standard_error.allFinite()) {
    return absl::FailedPreconditionError(
        "policy gradient: the estimate overflowed (scores or rewards too large)");
  }
  return out;
}

absl::Status AdamOptions::Validate() const {
  if (!(learning_rate > 0.0) || !std::isfinite(learning_rate)) {
    return absl::InvalidArgumentError(absl::StrCat("learning_rate: ", learning_rate, " must be > 0"));
  }
  if (!(beta1 >= 0.0 && beta1 < 1.0)) {
    return absl::InvalidArgumentError(absl::StrCat("beta1: ", beta1, " is outside [0, 1)"));
  }
  if (!(beta2 >= 0.0 && beta2 < 1.0)) {
    return absl::InvalidArgumentError(absl::StrCat("beta2: ", beta2, " is outside [0, 1)"));
  }
  if (!(epsilon > 0.0) || !std::isfinite(epsilon)) {
    return absl::InvalidArgumentError(absl::StrCat("epsilon: ", epsilon, " must be > 0"));
  }
  return absl::OkStatus();
}

absl::StatusOr<Adam> Adam::Create(int32_t num_params, const AdamOptions& options) {
  if (absl::Status s = options.Validate(); !s.ok()) return s;
  if (num_params < 1) {
    return absl::InvalidArgumentError(absl::StrCat("num_params: ", num_params, " must be >= 1"));
  }
  return Adam(num_params, options);
}

absl::Status Adam::Ascend(ConstVectorRef gradient, Vector* theta) {
  if (gradient.size() != m_.size() || theta == nullptr || theta->size() != m_.size()) {
    return absl::InvalidArgumentError(absl::StrCat("Adam: gradient/theta size, expected ", m_.size()));
  }
  if (!gradient.allFinite()) return absl::InvalidArgumentError("Adam: gradient is not finite");
  ++num_steps_;
  m_ = options_.beta1 * m_ + (1.0 - options_.beta1) * gradient;
  v_ = options_.beta2 * v_ + (1.0 - options_.beta2) * gradient.cwiseAbs2();
  const double c1 = options_.bias_correction ? 1.0 - std::pow(options_.beta1, num_steps_) : 1.0;
  const double c2 = options_.bias_correction ? 1.0 - std::pow(options_.beta2, num_steps_) : 1.0;
  *theta += (options_.learning_rate * (m_ / c1).array() /
             ((v_ / c2).array().sqrt() + options_.epsilon))
                .matrix();
  return absl::OkStatus();
}

}  // namespace crirl::eval
