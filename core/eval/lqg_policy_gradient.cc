#include "core/eval/lqg_policy_gradient.h"

#include <cmath>
#include <limits>
#include <random>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"
#include "core/base/validate.h"

namespace crirl::eval {

BatchReward LqgTrueReward(const lqg::LqgSpec& spec) {
  return [spec](ConstMatrixRef states, ConstMatrixRef actions) -> absl::StatusOr<Vector> {
    if (states.cols() != spec.state_dim() || actions.cols() != spec.action_dim() ||
        states.rows() != actions.rows()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "LqgTrueReward: states ", states.rows(), " x ", states.cols(), ", actions ",
          actions.rows(), " x ", actions.cols(), ", expected n x ", spec.state_dim(),
          " and n x ", spec.action_dim()));
    }
    Vector r(states.rows());
    for (Eigen::Index j = 0; j < states.rows(); ++j) {
      r(j) = lqg::Reward(spec, states.row(j).transpose(), actions.row(j).transpose());
    }
    return r;
  };
}

absl::Status LqgPolicyGradientOptions::Validate() const {
  CRIRL_RETURN_IF_ERROR(CheckAtLeast(iterations, 0, "iterations"));
  CRIRL_RETURN_IF_ERROR(CheckAtLeast(episodes_per_iteration, 2, "episodes_per_iteration"));
  CRIRL_RETURN_IF_ERROR(CheckPositiveFinite(learning_rate, "learning_rate"));
  CRIRL_RETURN_IF_ERROR(CheckPositiveFinite(policy_variance, "policy_variance"));
  if (!k0.allFinite()) return absl::InvalidArgumentError("k0: not finite");
  return absl::OkStatus();
}

absl::StatusOr<LqgPolicyGradientResult> TrainLqgPolicyGradient(
    const lqg::LqgSpec& spec, const BatchReward& training_reward,
    const LqgPolicyGradientOptions& options, const ProgressCallback& progress) {
  CRIRL_RETURN_IF_ERROR(options.Validate());
  CRIRL_RETURN_IF_ERROR(spec.Validate());
  if (!training_reward) return absl::InvalidArgumentError("training_reward: empty callback");
  const int32_t n = spec.state_dim(), m = spec.action_dim();
  Matrix k0 = options.k0.size() == 0 ? Matrix(-0.2 * Matrix::Identity(m, n)) : options.k0;
  if (k0.rows() != m || k0.cols() != n) {
    return absl::InvalidArgumentError(
        absl::StrCat("k0: ", k0.rows(), " x ", k0.cols(), ", expected ", m, " x ", n));
  }
  const Matrix sigma = options.policy_variance * Matrix::Identity(m, m);
  CRIRL_ASSIGN_OR_RETURN(GaussianLinearPolicy policy,
                         GaussianLinearPolicy::Create(sigma, n, options.structure));
  Vector theta = policy.ThetaFromGain(k0);
  AdamOptions adam_options;
  adam_options.learning_rate = options.learning_rate;
  adam_options.bias_correction = options.adam_bias_correction;
  CRIRL_ASSIGN_OR_RETURN(Adam adam, Adam::Create(policy.num_params(), adam_options));

  LqgPolicyGradientResult result;
  CRIRL_ASSIGN_OR_RETURN(result.optimal_gain, lqg::OptimalGain(spec));
  CRIRL_ASSIGN_OR_RETURN(result.optimal_return,
                         lqg::ExpectedReturn(spec, result.optimal_gain, sigma));

  const auto record = [&](int32_t iteration) -> absl::Status {
    LqgIterationRecord r;
    r.iteration = iteration;
    r.gain = policy.Gain(theta);
    CRIRL_ASSIGN_OR_RETURN(r.expected_return, lqg::ExpectedReturn(spec, r.gain, sigma));
    r.gain_error = (r.gain - result.optimal_gain).norm();
    r.sampled_training_return = std::numeric_limits<double>::quiet_NaN();
    r.gradient_norm = std::numeric_limits<double>::quiet_NaN();
    result.curve.push_back(std::move(r));
    return absl::OkStatus();
  };

  std::mt19937_64 seeder(options.seed);
  for (int32_t it = 0; it < options.iterations; ++it) {
    CRIRL_RETURN_IF_ERROR(record(it));
    lqg::SamplingOptions sampling;
    sampling.num_episodes = options.episodes_per_iteration;
    sampling.seed = seeder();
    CRIRL_ASSIGN_OR_RETURN(ContinuousDataset data,
                           lqg::SampleEpisodes(spec, policy.Gain(theta), sigma, sampling));
    // One callback call per iteration: batch models (kNN) amortise their
    // setup over all samples.
    const Matrix states = data.StackedStates();
    const Matrix actions = data.StackedActions();
    CRIRL_ASSIGN_OR_RETURN(Vector rewards, training_reward(states, actions));
    if (rewards.size() != states.rows()) {
      return absl::InvalidArgumentError(absl::StrCat("training_reward: returned ", rewards.size(),
                                                     " rewards for ", states.rows(), " samples"));
    }
    const Matrix scores = policy.ScoreMatrix(theta, states, actions);
    std::vector<ScoredEpisode> scored(data.episodes.size());
    Eigen::Index offset = 0;
    for (size_t i = 0; i < data.episodes.size(); ++i) {
      const Eigen::Index len = data.episodes[i].num_steps();
      scored[i].scores = scores.middleRows(offset, len);
      scored[i].rewards = rewards.segment(offset, len);
      offset += len;
    }
    CRIRL_ASSIGN_OR_RETURN(GradientEstimate estimate,
                           EstimateGradient(scored, spec.gamma, options.estimator));
    result.curve.back().sampled_training_return = estimate.mean_discounted_return;
    result.curve.back().gradient_norm = estimate.gradient.norm();
    CRIRL_RETURN_IF_ERROR(adam.Ascend(estimate.gradient, &theta));
    CRIRL_RETURN_IF_ERROR(ReportProgress(
        progress, {"policy_gradient", static_cast<double>(it + 1) / options.iterations,
                   absl::StrCat("iteration ", it + 1, " of ", options.iterations)}));
  }
  CRIRL_RETURN_IF_ERROR(record(options.iterations));
  result.theta = std::move(theta);
  return result;
}

}  // namespace crirl::eval
