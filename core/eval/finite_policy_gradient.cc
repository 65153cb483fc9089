#include "core/eval/finite_policy_gradient.h"

#include <cmath>
#include <limits>
#include <random>
#include <string>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"
#include "core/base/validate.h"

namespace crirl::eval {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

absl::Status CheckTable(const FiniteMdp& mdp, ConstMatrixRef table, const std::string& name,
                        bool stochastic) {
  if (table.rows() != mdp.num_states || table.cols() != mdp.num_actions) {
    return absl::InvalidArgumentError(absl::StrCat(name, ": ", table.rows(), " x ", table.cols(),
                                                   ", expected ", mdp.num_states, " x ",
                                                   mdp.num_actions));
  }
  if (!table.allFinite()) return absl::InvalidArgumentError(name + ": not finite");
  if (stochastic) {
    for (Eigen::Index s = 0; s < table.rows(); ++s) {
      if (table.row(s).minCoeff() < 0.0 || std::abs(table.row(s).sum() - 1.0) > 1e-9) {
        return absl::InvalidArgumentError(
            absl::StrCat(name, ": row ", s, " is not a probability distribution"));
      }
    }
  }
  return absl::OkStatus();
}

// d_{t+1} = P_pi^T d_t, with the absorbing state's mass dropped (nothing
// happens after the episode ends).
Vector Propagate(const FiniteMdp& mdp, ConstMatrixRef policy, const Vector& d) {
  Vector next = Vector::Zero(mdp.num_states);
  for (int32_t s = 0; s < mdp.num_states; ++s) {
    if (d(s) == 0.0 || s == mdp.absorbing_state) continue;
    for (int32_t a = 0; a < mdp.num_actions; ++a) {
      const double w = d(s) * policy(s, a);
      if (w == 0.0) continue;
      for (const auto& [next_state, p] : mdp.transitions[s * mdp.num_actions + a]) {
        next(next_state) += w * p;
      }
    }
  }
  if (mdp.absorbing_state >= 0) next(mdp.absorbing_state) = 0.0;
  return next;
}

// n(s) = sum_{t<H} P(s_t = s) (absorbing excluded).
Vector VisitCounts(const FiniteMdp& mdp, ConstMatrixRef policy, int32_t horizon) {
  Vector d = mdp.initial;
  if (mdp.absorbing_state >= 0) d(mdp.absorbing_state) = 0.0;
  Vector counts = Vector::Zero(mdp.num_states);
  for (int32_t t = 0; t < horizon; ++t) {
    counts += d;
    if (t + 1 < horizon) d = Propagate(mdp, policy, d);
  }
  return counts;
}

}  // namespace

absl::StatusOr<FiniteHorizonReturn> ExactFiniteHorizonReturn(const FiniteMdp& mdp,
                                                             ConstMatrixRef reward,
                                                             ConstMatrixRef policy,
                                                             int32_t horizon) {
  CRIRL_RETURN_IF_ERROR(mdp.Validate());
  CRIRL_RETURN_IF_ERROR(CheckTable(mdp, reward, "reward", false));
  CRIRL_RETURN_IF_ERROR(CheckTable(mdp, policy, "policy", true));
  if (horizon < 1) return absl::InvalidArgumentError(absl::StrCat("horizon: ", horizon, " < 1"));
  Vector r_pi = reward.cwiseProduct(policy).rowwise().sum();
  if (mdp.absorbing_state >= 0) r_pi(mdp.absorbing_state) = 0.0;
  FiniteHorizonReturn out;
  Vector d = mdp.initial;
  if (mdp.absorbing_state >= 0) d(mdp.absorbing_state) = 0.0;
  double discount = 1.0;
  for (int32_t t = 0; t < horizon; ++t) {
    const double expected = d.dot(r_pi);
    out.discounted += discount * expected;
    out.undiscounted += expected;
    discount *= mdp.gamma;
    if (t + 1 < horizon) d = Propagate(mdp, policy, d);
  }
  return out;
}

absl::StatusOr<double> ExpertKlDivergence(const FiniteMdp& mdp, ConstMatrixRef expert_policy,
                                          ConstMatrixRef learned_policy, int32_t horizon) {
  CRIRL_RETURN_IF_ERROR(mdp.Validate());
  CRIRL_RETURN_IF_ERROR(CheckTable(mdp, expert_policy, "expert_policy", true));
  CRIRL_RETURN_IF_ERROR(CheckTable(mdp, learned_policy, "learned_policy", true));
  if (horizon < 1) return absl::InvalidArgumentError(absl::StrCat("horizon: ", horizon, " < 1"));
  const Vector counts = VisitCounts(mdp, expert_policy, horizon);
  double kl = 0.0;
  for (int32_t s = 0; s < mdp.num_states; ++s) {
    if (counts(s) == 0.0) continue;
    for (int32_t a = 0; a < mdp.num_actions; ++a) {
      const double pe = expert_policy(s, a);
      if (pe == 0.0) continue;  // 0 log 0 = 0
      const double pl = learned_policy(s, a);
      if (pl == 0.0) return std::numeric_limits<double>::infinity();
      kl += counts(s) * pe * std::log(pe / pl);
    }
  }
  return kl;
}

absl::Status FinitePolicyGradientOptions::Validate() const {
  CRIRL_RETURN_IF_ERROR(CheckAtLeast(iterations, 0, "iterations"));
  CRIRL_RETURN_IF_ERROR(CheckAtLeast(episodes_per_iteration, 2, "episodes_per_iteration"));
  CRIRL_RETURN_IF_ERROR(CheckAtLeast(horizon, 1, "horizon"));
  CRIRL_RETURN_IF_ERROR(CheckAtLeast(eval_every, 1, "eval_every"));
  CRIRL_RETURN_IF_ERROR(CheckPositiveFinite(learning_rate, "learning_rate"));
  if (!theta0.allFinite()) return absl::InvalidArgumentError("theta0: not finite");
  return absl::OkStatus();
}

absl::StatusOr<FinitePolicyGradientResult> TrainFinitePolicyGradient(
    const FiniteMdp& env, ConstMatrixRef training_reward, const BoltzmannPolicy& policy,
    const Matrix* expert_policy, const FinitePolicyGradientOptions& options,
    const ProgressCallback& progress) {
  CRIRL_RETURN_IF_ERROR(options.Validate());
  CRIRL_RETURN_IF_ERROR(env.Validate());
  CRIRL_RETURN_IF_ERROR(CheckTable(env, training_reward, "training_reward", false));
  if (policy.num_states() != env.num_states || policy.num_actions() != env.num_actions) {
    return absl::InvalidArgumentError(absl::StrCat(
        "policy: ", policy.num_states(), " states x ", policy.num_actions(),
        " actions, expected the env's ", env.num_states, " x ", env.num_actions));
  }
  if (expert_policy != nullptr) {
    CRIRL_RETURN_IF_ERROR(CheckTable(env, *expert_policy, "expert_policy", true));
  }
  const int32_t k = policy.num_params();
  Vector theta = options.theta0.size() == 0 ? Vector::Zero(k) : options.theta0;
  if (theta.size() != k) {
    return absl::InvalidArgumentError(
        absl::StrCat("theta0: size ", theta.size(), ", expected num_params = ", k));
  }
  AdamOptions adam_options;
  adam_options.learning_rate = options.learning_rate;
  adam_options.bias_correction = options.adam_bias_correction;
  CRIRL_ASSIGN_OR_RETURN(Adam adam, Adam::Create(k, adam_options));

  FinitePolicyGradientResult result;
  std::mt19937_64 seeder(options.seed);
  const auto evaluate = [&](int32_t iteration, const Matrix& table) -> absl::Status {
    FiniteIterationRecord record;
    record.iteration = iteration;
    CRIRL_ASSIGN_OR_RETURN(record.true_return,
                           ExactFiniteHorizonReturn(env, env.reward, table, options.horizon));
    record.kl_to_expert = kNaN;
    if (expert_policy != nullptr) {
      CRIRL_ASSIGN_OR_RETURN(record.kl_to_expert,
                             ExpertKlDivergence(env, *expert_policy, table, options.horizon));
    }
    record.sampled_training_return = kNaN;
    record.gradient_norm = kNaN;
    result.curve.push_back(record);
    return absl::OkStatus();
  };

  for (int32_t it = 0; it < options.iterations; ++it) {
    const Matrix table = policy.ProbabilityTable(theta);
    const bool eval_now = it % options.eval_every == 0;
    if (eval_now) CRIRL_RETURN_IF_ERROR(evaluate(it, table));

    SamplingOptions sampling;
    sampling.num_episodes = options.episodes_per_iteration;
    sampling.horizon = options.horizon;
    sampling.seed = seeder();
    CRIRL_ASSIGN_OR_RETURN(FiniteDataset data, SampleEpisodes(env, table, sampling));
    result.episodes_sampled += static_cast<int64_t>(data.episodes.size());
    std::vector<ScoredEpisode> scored(data.episodes.size());
    for (size_t i = 0; i < data.episodes.size(); ++i) {
      const std::vector<Step>& steps = data.episodes[i].steps;
      ScoredEpisode& e = scored[i];
      e.scores.resize(static_cast<Eigen::Index>(steps.size()), k);
      e.rewards.resize(static_cast<Eigen::Index>(steps.size()));
      for (size_t t = 0; t < steps.size(); ++t) {
        e.scores.row(t) = policy.Score(theta, steps[t].state, steps[t].action).transpose();
        e.rewards(t) = training_reward(steps[t].state, steps[t].action);
      }
    }
    CRIRL_ASSIGN_OR_RETURN(GradientEstimate estimate,
                           EstimateGradient(scored, env.gamma, options.estimator));
    if (eval_now) {
      result.curve.back().sampled_training_return = estimate.mean_discounted_return;
      result.curve.back().gradient_norm = estimate.gradient.norm();
    }
    CRIRL_RETURN_IF_ERROR(adam.Ascend(estimate.gradient, &theta));
    result.iterations = it + 1;
    CRIRL_RETURN_IF_ERROR(ReportProgress(
        progress, {"policy_gradient", static_cast<double>(it + 1) / options.iterations,
                   absl::StrCat("iteration ", it + 1, " of ", options.iterations)}));
  }
  CRIRL_RETURN_IF_ERROR(evaluate(options.iterations, policy.ProbabilityTable(theta)));
  result.theta = std::move(theta);
  return result;
}

}  // namespace crirl::eval
