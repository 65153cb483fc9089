#include "core/eval/girl.h"

#include <string>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"

namespace crirl::eval {

absl::StatusOr<GirlResult> GirlFromScores(const std::vector<Matrix>& episode_scores,
                                          const std::vector<Matrix>& episode_features,
                                          double gamma, const GirlOptions& options) {
  CRIRL_RETURN_IF_ERROR(options.Validate());
  if (episode_scores.size() != episode_features.size()) {
    return absl::InvalidArgumentError(absl::StrCat("episode_features: ", episode_features.size(),
                                                   " episodes, expected ", episode_scores.size()));
  }
  if (episode_scores.empty()) return absl::InvalidArgumentError("episode_scores: empty");
  const Eigen::Index q = episode_features[0].cols();
  if (q < 1) return absl::InvalidArgumentError("episode_features[0]: no features");
  for (size_t i = 0; i < episode_features.size(); ++i) {
    if (episode_features[i].cols() != q || episode_features[i].rows() != episode_scores[i].rows()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "episode_features[", i, "]: ", episode_features[i].rows(), " x ",
          episode_features[i].cols(), ", expected ", episode_scores[i].rows(), " x ", q));
    }
  }
  const Eigen::Index k = episode_scores[0].cols();
  GirlResult out;
  out.feature_gradients.resize(k, q);
  out.feature_standard_errors.resize(k, q);
  std::vector<ScoredEpisode> scored(episode_scores.size());
  for (size_t i = 0; i < scored.size(); ++i) scored[i].scores = episode_scores[i];
  for (Eigen::Index f = 0; f < q; ++f) {
    for (size_t i = 0; i < scored.size(); ++i) scored[i].rewards = episode_features[i].col(f);
    absl::StatusOr<GradientEstimate> g = EstimateGradient(scored, gamma, options.estimator);
    if (!g.ok()) {
      return absl::Status(g.status().code(), absl::StrCat("feature ", f, ": ", g.status().message()));
    }
    out.feature_gradients.col(f) = g->gradient;
    out.feature_standard_errors.col(f) = g->standard_error;
  }
  const Matrix h = out.feature_gradients.transpose() * out.feature_gradients;
  CRIRL_ASSIGN_OR_RETURN(out.qp, MinimiseOnSimplex(0.5 * (h + h.transpose()), options.qp));
  out.weights = out.qp.w;
  out.residual_gradient = out.feature_gradients * out.weights;
  out.residual_gradient_norm = out.residual_gradient.norm();
  Eigen::Index total = 0;
  for (const Matrix& f : episode_features) total += f.rows();
  out.reward.resize(total);
  Eigen::Index offset = 0;
  for (const Matrix& f : episode_features) {
    out.reward.segment(offset, f.rows()) = f * out.weights;
    offset += f.rows();
  }
  return out;
}

absl::StatusOr<GirlResult> Girl(const ContinuousDataset& expert,
                                const GaussianLinearPolicy& policy, ConstVectorRef theta,
                                ConstMatrixRef features, const GirlOptions& options) {
  CRIRL_RETURN_IF_ERROR(ValidateContinuousDataset(expert));
  if (expert.state_dim != policy.state_dim() || expert.action_dim != policy.action_dim()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "policy: state/action dims ", policy.state_dim(), "/", policy.action_dim(),
        ", the data has ", expert.state_dim, "/", expert.action_dim));
  }
  if (theta.size() != policy.num_params()) {
    return absl::InvalidArgumentError(
        absl::StrCat("theta: size ", theta.size(), ", expected ", policy.num_params()));
  }
  if (features.rows() != expert.NumSteps()) {
    return absl::InvalidArgumentError(absl::StrCat("features: ", features.rows(),
                                                   " rows, expected NumSteps = ", expert.NumSteps()));
  }
  std::vector<Matrix> scores, feats;
  scores.reserve(expert.episodes.size());
  feats.reserve(expert.episodes.size());
  Eigen::Index offset = 0;
  for (const ContinuousEpisode& e : expert.episodes) {
    scores.push_back(policy.ScoreMatrix(theta, e.states, e.actions));
    feats.push_back(features.middleRows(offset, e.num_steps()));
    offset += e.num_steps();
  }
  return GirlFromScores(scores, feats, expert.gamma, options);
}

absl::StatusOr<Matrix> LqgRewardFeatures(ConstMatrixRef states, ConstMatrixRef actions,
                                         LqgGirlFeatures kind) {
  if (states.rows() != actions.rows()) {
    return absl::InvalidArgumentError(absl::StrCat("actions: ", actions.rows(),
                                                   " rows, expected ", states.rows()));
  }
  Matrix psi(states.rows(), 2);
  if (kind == LqgGirlFeatures::kSquare) {
    psi.col(0) = -states.rowwise().squaredNorm();
    psi.col(1) = -actions.rowwise().squaredNorm();
  } else {
    psi.col(0) = -states.cwiseAbs().rowwise().sum();
    psi.col(1) = -actions.cwiseAbs().rowwise().sum();
  }
  return psi;
}

}  // namespace crirl::eval
