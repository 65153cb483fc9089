#include "core/eval/fqi.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <random>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"

namespace crirl {
namespace {

absl::Status ValidateActionSet(ConstVectorRef action_set) {
  if (action_set.size() == 0) {
    return absl::InvalidArgumentError("action_set: is empty");
  }
  if (!action_set.allFinite()) {
    return absl::InvalidArgumentError("action_set: contains a non-finite value");
  }
  return absl::OkStatus();
}

// Q(s, a) for all rows s and all a in A (num_states x |A|): one batch
// prediction per action on [states, a].
Matrix AllQValues(const ExtraTreesRegressor& q, ConstMatrixRef states,
                  ConstVectorRef action_set) {
  const Eigen::Index n = states.rows(), d = states.cols();
  Matrix inputs(n, d + 1);
  inputs.leftCols(d) = states;
  Matrix values(n, action_set.size());
  for (Eigen::Index k = 0; k < action_set.size(); ++k) {
    inputs.col(d).setConstant(action_set(k));
    values.col(k) = q.Predict(inputs);
  }
  return values;
}

}  // namespace

absl::Status FqiTransitions::Validate() const {
  const int64_t n = states.rows();
  if (n == 0 || states.cols() == 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "states: ", n, " x ", states.cols(),
        ", expected at least one transition and one state dimension"));
  }
  if (next_states.rows() != n || next_states.cols() != states.cols()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "next_states: ", next_states.rows(), " x ", next_states.cols(),
        ", expected ", n, " x ", states.cols(), " like states"));
  }
  if (actions.size() != n) {
    return absl::InvalidArgumentError(
        absl::StrCat("actions: ", actions.size(), " entries, expected ", n));
  }
  if (rewards.size() != n) {
    return absl::InvalidArgumentError(
        absl::StrCat("rewards: ", rewards.size(), " entries, expected ", n));
  }
  if (static_cast<int64_t>(terminal.size()) != n) {
    return absl::InvalidArgumentError(
        absl::StrCat("terminal: ", terminal.size(), " entries, expected ", n));
  }
  if (!states.allFinite()) return absl::InvalidArgumentError("states: non-finite value");
  if (!next_states.allFinite()) {
    return absl::InvalidArgumentError("next_states: non-finite value");
  }
  if (!actions.allFinite()) return absl::InvalidArgumentError("actions: non-finite value");
  if (!rewards.allFinite()) return absl::InvalidArgumentError("rewards: non-finite value");
  return absl::OkStatus();
}

absl::Status FqiOptions::Validate() const {
  if (iterations < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("iterations: ", iterations, " is below 1"));
  }
  if (!(gamma >= 0.0 && gamma <= 1.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("gamma: ", gamma, " is outside [0, 1]"));
  }
  CRIRL_RETURN_IF_ERROR(trees.Validate());
  return absl::OkStatus();
}

absl::StatusOr<FqiResult> FittedQIteration(const FqiTransitions& transitions,
                                           ConstVectorRef action_set,
                                           const FqiOptions& options,
                                           const FqiIterationCallback& callback) {
  CRIRL_RETURN_IF_ERROR(options.Validate());
  CRIRL_RETURN_IF_ERROR(transitions.Validate());
  CRIRL_RETURN_IF_ERROR(ValidateActionSet(action_set));
  const Eigen::Index n = transitions.num_samples();
  const Eigen::Index d = transitions.states.cols();
  if (options.trees.num_candidate_attributes > d + 1) {
    return absl::InvalidArgumentError(absl::StrCat(
        "trees.num_candidate_attributes: ", options.trees.num_candidate_attributes,
        " exceeds the regressor's ", d + 1, " inputs (state, action)"));
  }

  Matrix inputs(n, d + 1);
  inputs.leftCols(d) = transitions.states;
  inputs.col(d) = transitions.actions;
  Vector bootstrap_mask(n);  // gamma for non-terminal successors, 0 otherwise
  for (Eigen::Index i = 0; i < n; ++i) {
    bootstrap_mask(i) = transitions.terminal[i] ? 0.0 : options.gamma;
  }

  std::mt19937_64 seeds(options.seed);
  std::vector<FqiIterationSummary> summaries;
  Vector targets = transitions.rewards;  // Q_0 = 0
  Vector previous_fit = Vector::Zero(n);
  std::optional<ExtraTreesRegressor> q;
  for (int32_t it = 1; it <= options.iterations; ++it) {
    if (it > 1) {
      const Vector next_max =
          AllQValues(*q, transitions.next_states, action_set).rowwise().maxCoeff();
      targets = transitions.rewards + bootstrap_mask.cwiseProduct(next_max);
    }
    ExtraTreesOptions tree_options = options.trees;
    tree_options.seed = seeds();
    CRIRL_ASSIGN_OR_RETURN(ExtraTreesRegressor fitted,
                           ExtraTreesRegressor::Fit(inputs, targets, tree_options));
    q.emplace(std::move(fitted));
    const Vector fit = q->Predict(inputs);
    FqiIterationSummary summary;
    summary.iteration = it;
    summary.mean_target = targets.mean();
    summary.max_change = (fit - previous_fit).cwiseAbs().maxCoeff();
    summary.trees = q->summary();
    summaries.push_back(summary);
    previous_fit = fit;
    if (callback) CRIRL_RETURN_IF_ERROR(callback(it, *q));
  }
  return FqiResult{std::move(*q), std::move(summaries)};
}

absl::StatusOr<GreedyPolicy> GreedyPolicy::Create(const ExtraTreesRegressor* q,
                                                  int32_t state_dim,
                                                  ConstVectorRef action_set) {
  if (q == nullptr) return absl::InvalidArgumentError("q: is null");
  if (state_dim < 1 || q->num_inputs() != state_dim + 1) {
    return absl::InvalidArgumentError(absl::StrCat(
        "q: has ", q->num_inputs(), " inputs, expected state_dim + 1 = ",
        state_dim + 1, " (state, action)"));
  }
  CRIRL_RETURN_IF_ERROR(ValidateActionSet(action_set));
  return GreedyPolicy(q, state_dim, action_set);
}

Matrix GreedyPolicy::QValues(ConstMatrixRef states) const {
  return AllQValues(*q_, states, action_set_);
}

Vector GreedyPolicy::Actions(ConstMatrixRef states) const {
  const Matrix values = QValues(states);
  Vector actions(states.rows());
  for (Eigen::Index i = 0; i < states.rows(); ++i) {
    Eigen::Index best = 0;
    values.row(i).maxCoeff(&best);  // the first maximum: ties to A's first action
    actions(i) = action_set_(best);
  }
  return actions;
}

double GreedyPolicy::Action(absl::Span<const double> state) const {
  std::vector<double> input(state.begin(), state.end());
  input.push_back(0.0);
  Eigen::Index best = 0;
  double best_value = 0.0;
  for (Eigen::Index k = 0; k < action_set_.size(); ++k) {
    input.back() = action_set_(k);
    const double value = q_->PredictOne(input);
    if (k == 0 || value > best_value) {
      best = k;
      best_value = value;
    }
  }
  return action_set_(best);
}

}  // namespace crirl
