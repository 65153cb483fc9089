#include "core/eval/car_on_hill_fqi.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"

namespace crirl::car_on_hill {
namespace {

// Portable uniform double in [0, 1) (as in car_on_hill.cc).
double Uniform01(std::mt19937_64& rng) {
  return static_cast<double>(rng() >> 11) * 0x1.0p-53;
}

struct Rollout {
  double discounted_return = 0.0;
  bool reached_goal = false;  // entered the +1 region
  std::vector<State> states;  // visited, before each step
  std::vector<double> actions, rewards;
  State end;
  bool terminated = false;
};

// The greedy policy's episode from `start` under the true dynamics and
// reward, at most `horizon` steps.
Rollout GreedyRollout(const CarOnHillSpec& spec, const GreedyPolicy& policy,
                      const State& start, int32_t horizon, bool record) {
  Rollout out;
  State s = start;
  double discount = 1.0;
  for (int32_t t = 0; t < horizon; ++t) {
    const double state[2] = {s.position, s.velocity};
    const double a = policy.Action(state);
    const Transition step = Step(spec, s, a);
    if (record) {
      out.states.push_back(s);
      out.actions.push_back(a);
      out.rewards.push_back(step.reward);
    }
    out.discounted_return += discount * step.reward;
    discount *= spec.gamma;
    s = step.next;
    if (step.terminal) {
      out.terminated = true;
      out.reached_goal = step.reward > 0.0;
      break;
    }
  }
  out.end = s;
  return out;
}

}  // namespace

TransitionRewardFunction TrueRewardFunction() {
  return [](ConstMatrixRef /*states*/, ConstMatrixRef /*actions*/,
            ConstMatrixRef next_states) -> absl::StatusOr<Vector> {
    if (next_states.cols() != 2) {
      return absl::InvalidArgumentError(absl::StrCat(
          "next_states: ", next_states.cols(), " columns, expected 2 (p, v)"));
    }
    Vector r(next_states.rows());
    for (Eigen::Index i = 0; i < r.size(); ++i) {
      r(i) = Reward({next_states(i, 0), next_states(i, 1)});
    }
    return r;
  };
}

Matrix ErnstGridInitialStates() {
  Matrix states(17 * 17, 2);
  for (int32_t i = 0; i < 17; ++i) {
    for (int32_t j = 0; j < 17; ++j) {
      states(i * 17 + j, 0) = 0.125 * (i - 8);
      states(i * 17 + j, 1) = 0.375 * (j - 8);
    }
  }
  return states;
}

absl::Status CarOnHillFqiOptions::Validate() const {
  if (num_random_episodes < 1) {
    return absl::InvalidArgumentError(absl::StrCat(
        "num_random_episodes: ", num_random_episodes, " is below 1"));
  }
  if (max_episode_steps < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("max_episode_steps: ", max_episode_steps, " is below 1"));
  }
  if (action_set.size() == 0 || !action_set.allFinite()) {
    return absl::InvalidArgumentError("action_set: is empty or not finite");
  }
  if (evaluation_initial_states.size() > 0) {
    if (evaluation_initial_states.cols() != 2) {
      return absl::InvalidArgumentError(absl::StrCat(
          "evaluation_initial_states: ", evaluation_initial_states.cols(),
          " columns, expected 2 (p, v)"));
    }
    for (Eigen::Index i = 0; i < evaluation_initial_states.rows(); ++i) {
      const State s{evaluation_initial_states(i, 0), evaluation_initial_states(i, 1)};
      if (!std::isfinite(s.position) || !std::isfinite(s.velocity) || IsTerminal(s)) {
        return absl::InvalidArgumentError(absl::StrCat(
            "evaluation_initial_states: row ", i, " (", s.position, ", ",
            s.velocity, ") is not finite or is terminal"));
      }
    }
  }
  if (eval_horizon < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("eval_horizon: ", eval_horizon, " is negative (0 = spec.horizon)"));
  }
  CRIRL_RETURN_IF_ERROR(fqi.Validate());
  return absl::OkStatus();
}

absl::StatusOr<CarOnHillFqiResult> RunCarOnHillFqi(
    const CarOnHillSpec& spec, const TransitionRewardFunction& reward,
    const CarOnHillFqiOptions& options, const ProgressCallback& progress) {
  CRIRL_RETURN_IF_ERROR(spec.Validate());
  CRIRL_RETURN_IF_ERROR(options.Validate());
  if (!reward) return absl::InvalidArgumentError("reward: is empty");

  // Random episodes from s0, actions uniform on the action set.
  std::mt19937_64 rng(options.seed);
  std::vector<State> from, to;
  std::vector<double> actions;
  std::vector<bool> terminal;
  CarOnHillFqiResult result;
  const Eigen::Index num_actions = options.action_set.size();
  for (int32_t e = 0; e < options.num_random_episodes; ++e) {
    State s = spec.initial_state;
    for (int32_t t = 0; t < options.max_episode_steps; ++t) {
      const Eigen::Index k = std::min<Eigen::Index>(
          static_cast<Eigen::Index>(Uniform01(rng) * num_actions), num_actions - 1);
      const double a = options.action_set(k);
      const Transition step = Step(spec, s, a);
      from.push_back(s);
      to.push_back(step.next);
      actions.push_back(a);
      terminal.push_back(step.terminal);
      if (step.reward > 0.0) ++result.num_goal_transitions;
      if (step.terminal) {
        ++result.num_terminated_episodes;
        break;
      }
      s = step.next;
    }
  }
  const Eigen::Index n = static_cast<Eigen::Index>(from.size());
  result.num_transitions = n;

  FqiTransitions batch;
  batch.states.resize(n, 2);
  batch.next_states.resize(n, 2);
  batch.actions = Eigen::Map<const Vector>(actions.data(), n);
  batch.terminal = std::move(terminal);
  for (Eigen::Index i = 0; i < n; ++i) {
    batch.states(i, 0) = from[i].position;
    batch.states(i, 1) = from[i].velocity;
    batch.next_states(i, 0) = to[i].position;
    batch.next_states(i, 1) = to[i].velocity;
  }
  CRIRL_ASSIGN_OR_RETURN(batch.rewards,
                         reward(batch.states, batch.actions, batch.next_states));
  if (batch.rewards.size() != n) {
    return absl::InvalidArgumentError(absl::StrCat(
        "reward: returned ", batch.rewards.size(), " values for ", n, " transitions"));
  }
  if (!batch.rewards.allFinite()) {
    return absl::InvalidArgumentError("reward: returned a non-finite value");
  }

  Matrix eval_states = options.evaluation_initial_states;
  if (eval_states.size() == 0) {
    eval_states.resize(1, 2);
    eval_states << spec.initial_state.position, spec.initial_state.velocity;
  }
  result.num_evaluation_states = static_cast<int32_t>(eval_states.rows());
  const int32_t horizon = options.eval_horizon > 0 ? options.eval_horizon : spec.horizon;

  FqiOptions fqi = options.fqi;
  fqi.gamma = spec.gamma;
  auto evaluate = [&](int32_t iteration, const ExtraTreesRegressor& q) -> absl::Status {
    CRIRL_ASSIGN_OR_RETURN(const GreedyPolicy policy,
                           GreedyPolicy::Create(&q, 2, options.action_set));
    double total = 0.0;
    int32_t successes = 0;
    for (Eigen::Index i = 0; i < eval_states.rows(); ++i) {
      const Rollout r = GreedyRollout(spec, policy, {eval_states(i, 0), eval_states(i, 1)},
                                      horizon, /*record=*/false);
      total += r.discounted_return;
      successes += r.reached_goal ? 1 : 0;
    }
    result.average_return.push_back(total / static_cast<double>(eval_states.rows()));
    result.success_fraction.push_back(static_cast<double>(successes) /
                                      static_cast<double>(eval_states.rows()));
    const bool last = iteration == fqi.iterations;
    const Rollout from_s0 = GreedyRollout(spec, policy, spec.initial_state, horizon, last);
    result.initial_state_return.push_back(from_s0.discounted_return);
    if (last) {
      const Eigen::Index steps = static_cast<Eigen::Index>(from_s0.states.size());
      ContinuousEpisode& episode = result.greedy_trajectory;
      episode.states.resize(steps, 2);
      episode.actions.resize(steps, 1);
      episode.rewards.resize(steps);
      for (Eigen::Index t = 0; t < steps; ++t) {
        episode.states(t, 0) = from_s0.states[t].position;
        episode.states(t, 1) = from_s0.states[t].velocity;
        episode.actions(t, 0) = from_s0.actions[t];
        episode.rewards(t) = from_s0.rewards[t];
      }
      episode.terminated = from_s0.terminated;
      result.greedy_trajectory_end = from_s0.end;
    }
    return ReportProgress(
        progress, {"fqi", static_cast<double>(iteration) / fqi.iterations,
                   absl::StrCat("iteration ", iteration, ": average return ",
                                result.average_return.back())});
  };
  CRIRL_ASSIGN_OR_RETURN(FqiResult fitted,
                         FittedQIteration(batch, options.action_set, fqi, evaluate));
  result.fqi = std::move(fitted.iterations);
  return result;
}

}  // namespace crirl::car_on_hill
