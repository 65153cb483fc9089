#include "core/baselines/maxent_irl.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <utility>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"

namespace crirl {
namespace {

absl::Status CheckShapes(const FiniteMdp& model, ConstMatrixRef features,
                         ConstVectorRef expert_features) {
  CRIRL_RETURN_IF_ERROR(model.Validate());
  const int64_t rows = static_cast<int64_t>(model.num_states) * model.num_actions;
  if (features.rows() != rows || features.cols() == 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "features: ", features.rows(), " x ", features.cols(), ", expected ", rows,
        " rows (num_states * num_actions) and at least one column"));
  }
  if (!features.allFinite()) {
    return absl::InvalidArgumentError("features: contains NaN or infinite values");
  }
  if (expert_features.size() != features.cols() || !expert_features.allFinite()) {
    return absl::InvalidArgumentError(
        absl::StrCat("expert_features: ", expert_features.size(),
                     " entries (or non-finite), expected ", features.cols()));
  }
  return absl::OkStatus();
}

// vec of an num_states x num_actions table in the features' row order.
Vector RowMajorVec(const Matrix& table) {
  Vector v(table.size());
  for (Eigen::Index s = 0; s < table.rows(); ++s)
    v.segment(s * table.cols(), table.cols()) = table.row(s).transpose();
  return v;
}

}  // namespace

absl::Status SoftValueIterationOptions::Validate() const {
  if (!(tolerance > 0.0)) return absl::InvalidArgumentError("soft_vi.tolerance: must be > 0");
  if (max_iterations < 1) return absl::InvalidArgumentError("soft_vi.max_iterations: must be >= 1");
  return absl::OkStatus();
}

absl::Status MaxEntIrlOptions::Validate() const {
  if (!(l2 >= 0.0) || !std::isfinite(l2)) return absl::InvalidArgumentError("l2: must be >= 0");
  if (max_iterations < 0) return absl::InvalidArgumentError("max_iterations: must be >= 0");
  if (!(gradient_tolerance > 0.0)) {
    return absl::InvalidArgumentError("gradient_tolerance: must be > 0");
  }
  if (memory < 1) return absl::InvalidArgumentError("memory: must be >= 1");
  if (max_line_search_steps < 1) {
    return absl::InvalidArgumentError("max_line_search_steps: must be >= 1");
  }
  if (initial_weights.has_value() && !initial_weights->allFinite()) {
    return absl::InvalidArgumentError("initial_weights: contains NaN or infinite values");
  }
  return soft_vi.Validate();
}

absl::StatusOr<SoftValueResult> SoftValueIteration(const FiniteMdp& model,
                                                   ConstMatrixRef reward,
                                                   const SoftValueIterationOptions& options,
                                                   const Vector* warm_start) {
  CRIRL_RETURN_IF_ERROR(options.Validate());
  const int32_t ns = model.num_states, na = model.num_actions;
  if (reward.rows() != ns || reward.cols() != na || !reward.allFinite()) {
    return absl::InvalidArgumentError(absl::StrCat("reward: ", reward.rows(), " x ", reward.cols(),
                                                   " (or non-finite), expected ", ns, " x ", na));
  }
  if (warm_start != nullptr && (warm_start->size() != ns || !warm_start->allFinite())) {
    return absl::InvalidArgumentError("warm_start: wrong size or non-finite");
  }
  const int32_t absorbing = model.absorbing_state;
  SoftValueResult r;
  r.v = warm_start != nullptr ? *warm_start : Vector::Zero(ns);
  if (absorbing >= 0) r.v(absorbing) = 0.0;
  r.q.resize(ns, na);
  Vector v_next(ns);
  for (r.iterations = 1; r.iterations <= options.max_iterations; ++r.iterations) {
    for (int32_t s = 0; s < ns; ++s) {
      if (s == absorbing) {
        r.q.row(s).setZero();
        v_next(s) = 0.0;
        continue;
      }
      for (int32_t a = 0; a < na; ++a) {
        double ev = 0.0;
        for (const auto& [sp, p] : model.transitions[static_cast<size_t>(s) * na + a])
          ev += p * r.v(sp);
        r.q(s, a) = reward(s, a) + model.gamma * ev;
      }
      const double m = r.q.row(s).maxCoeff();
      v_next(s) = m + std::log((r.q.row(s).array() - m).exp().sum());
    }
    r.residual = (v_next - r.v).cwiseAbs().maxCoeff();
    const double scale = std::max(1.0, r.v.cwiseAbs().maxCoeff());
    r.v.swap(v_next);
    if (!std::isfinite(r.residual)) break;
    if (r.residual < options.tolerance * scale) break;
  }
  if (!(r.iterations <= options.max_iterations) || !std::isfinite(r.residual)) {
    return absl::FailedPreconditionError(absl::StrCat(
        "soft value iteration: not converged after ", options.max_iterations,
        " iterations (residual ", r.residual, ", tolerance ", options.tolerance,
        "); with gamma = 1 every policy must reach the absorbing state"));
  }
  // Q from the final V, so that pi and V are consistent to the tolerance.
  r.policy.resize(ns, na);
  for (int32_t s = 0; s < ns; ++s) {
    if (s == absorbing) {
      r.policy.row(s).setConstant(1.0 / na);
      continue;
    }
    r.policy.row(s) = (r.q.row(s).array() - r.v(s)).exp();
    r.policy.row(s) /= r.policy.row(s).sum();
  }
  return r;
}

absl::StatusOr<Vector> EmpiricalFeatureExpectations(const FiniteDataset& dataset,
                                                    int32_t num_actions,
                                                    ConstMatrixRef features) {
  CRIRL_RETURN_IF_ERROR(ValidateDataset(dataset));
  if (num_actions <= 0 || dataset.EffectiveNumActions() > num_actions) {
    return absl::InvalidArgumentError(absl::StrCat("num_actions: ", num_actions,
                                                   " but the data needs ",
                                                   dataset.EffectiveNumActions()));
  }
  Vector mu = Vector::Zero(features.cols());
  for (size_t i = 0; i < dataset.episodes.size(); ++i) {
    double discount = 1.0;
    const auto& steps = dataset.episodes[i].steps;
    for (size_t t = 0; t < steps.size(); ++t) {
      const int64_t row = static_cast<int64_t>(steps[t].state) * num_actions + steps[t].action;
      if (row >= features.rows()) {
        return absl::InvalidArgumentError(absl::StrCat("episodes[", i, "].steps[", t,
                                                       "]: pair row ", row, " but features has ",
                                                       features.rows(), " rows"));
      }
      mu += discount * features.row(row).transpose();
      discount *= dataset.gamma;
    }
  }
  return Vector(mu / static_cast<double>(dataset.episodes.size()));
}

Matrix LinearRewardTable(const FiniteMdp& model, ConstMatrixRef features, ConstVectorRef w) {
  const Vector flat = features * w;
  Matrix table(model.num_states, model.num_actions);
  for (int32_t s = 0; s < model.num_states; ++s)
    table.row(s) = flat.segment(static_cast<Eigen::Index>(s) * model.num_actions,
                                model.num_actions).transpose();
  if (model.absorbing_state >= 0) table.row(model.absorbing_state).setZero();
  return table;
}

absl::StatusOr<MaxEntObjective> EvaluateMaxEntObjective(
    const FiniteMdp& model, ConstMatrixRef features, ConstVectorRef expert_features,
    ConstVectorRef w, double l2, const SoftValueIterationOptions& soft_vi,
    const Vector* warm_start) {
  CRIRL_RETURN_IF_ERROR(CheckShapes(model, features, expert_features));
  if (w.size() != features.cols() || !w.allFinite()) {
    return absl::InvalidArgumentError(absl::StrCat("w: ", w.size(), " entries (or non-finite), expected ",
                                                   features.cols()));
  }
  MaxEntObjective out;
  const Matrix reward = LinearRewardTable(model, features, w);
  CRIRL_ASSIGN_OR_RETURN(out.soft, SoftValueIteration(model, reward, soft_vi, warm_start));
  CRIRL_ASSIGN_OR_RETURN(Vector d, DiscountedStateOccupancy(model, out.soft.policy));
  const Matrix occupancy = d.asDiagonal() * out.soft.policy;  // zero row at the absorbing state
  out.expected_features = features.transpose() * RowMajorVec(occupancy);
  out.value = w.dot(expert_features) - model.initial.dot(out.soft.v) - 0.5 * l2 * w.squaredNorm();
  out.gradient = expert_features - out.expected_features - l2 * w;
  return out;
}

absl::StatusOr<MaxEntIrlResult> SolveMaxEntIrl(const FiniteMdp& model, ConstMatrixRef features,
                                               ConstVectorRef expert_features,
                                               const MaxEntIrlOptions& options,
                                               const ProgressCallback& progress) {
  const auto start = std::chrono::steady_clock::now();
  CRIRL_RETURN_IF_ERROR(options.Validate());
  CRIRL_RETURN_IF_ERROR(CheckShapes(model, features, expert_features));
  const Eigen::Index nf = features.cols();
  if (options.initial_weights.has_value() && options.initial_weights->size() != nf) {
    return absl::InvalidArgumentError(absl::StrCat(
        "initial_weights: ", options.initial_weights->size(), " entries, expected ", nf));
  }
  MaxEntIrlResult result;
  MaxEntIrlSummary& sum = result.summary;
  sum.num_features = static_cast<int32_t>(nf);
  const double gtol = options.gradient_tolerance *
                      std::max(1.0, expert_features.cwiseAbs().maxCoeff());

  auto evaluate = [&](const Vector& w, const Vector* warm) -> absl::StatusOr<MaxEntObjective> {
    CRIRL_ASSIGN_OR_RETURN(MaxEntObjective o,
                           EvaluateMaxEntObjective(model, features, expert_features, w,
                                                   options.l2, options.soft_vi, warm));
    sum.soft_vi_iterations += o.soft.iterations;
    ++sum.evaluations;
    return o;
  };

  Vector w = options.initial_weights.value_or(Vector::Zero(nf));
  CRIRL_ASSIGN_OR_RETURN(MaxEntObjective cur, evaluate(w, nullptr));
  sum.initial_objective = cur.value;
  // L-BFGS on f = -L: history of (s_k, y_k) with y_k = grad f_{k+1} - grad f_k.
  std::deque<std::pair<Vector, Vector>> history;
  sum.stop_reason = "max iterations reached";
  for (sum.iterations = 0; sum.iterations < options.max_iterations; ++sum.iterations) {
    if (cur.gradient.cwiseAbs().maxCoeff() <= gtol) {
      sum.converged = true;
      sum.stop_reason = "gradient tolerance reached";
      break;
    }
    CRIRL_RETURN_IF_ERROR(ReportProgress(
        progress, {"maxent", static_cast<double>(sum.iterations) / options.max_iterations,
                   absl::StrCat("L = ", cur.value)}));
    // Two-loop recursion for the ascent direction H * grad L.
    Vector q = cur.gradient;
    std::vector<double> alpha(history.size());
    for (size_t i = history.size(); i-- > 0;) {
      const auto& [s, y] = history[i];
      alpha[i] = s.dot(q) / y.dot(s);
      q -= alpha[i] * y;
    }
    if (!history.empty()) {
      const auto& [s, y] = history.back();
      q *= s.dot(y) / y.squaredNorm();
    } else {
      q /= std::max(1.0, cur.gradient.norm());  // first step of length <= 1
    }
    for (size_t i = 0; i < history.size(); ++i) {
      const auto& [s, y] = history[i];
      const double beta = y.dot(q) / y.dot(s);
      q += (alpha[i] - beta) * s;
    }
    Vector direction = q;
    double slope = direction.dot(cur.gradient);
    if (!(slope > 0.0)) {  // not an ascent direction: restart from the gradient
      history.clear();
      direction = cur.gradient / std::max(1.0, cur.gradient.norm());
      slope = direction.dot(cur.gradient);
    }
    double step = 1.0;
    bool accepted = false;
    MaxEntObjective next;
    Vector w_next;
    for (int32_t k = 0; k < options.max_line_search_steps; ++k, step *= 0.5) {
      w_next = w + step * direction;
      CRIRL_ASSIGN_OR_RETURN(next, evaluate(w_next, &cur.soft.v));
      if (next.value >= cur.value + 1e-4 * step * slope) {
        accepted = true;
        break;
      }
    }
    if (!accepted && !history.empty()) {
      // Noisy curvature pairs can spoil the quasi-Newton direction near the
      // optimum: retry along the gradient before giving up.
      history.clear();
      continue;
    }
    if (!accepted) {
      sum.stop_reason = "line search failed";
      break;
    }
    Vector s = w_next - w;
    Vector y = cur.gradient - next.gradient;  // = grad f(next) - grad f(cur)
    if (s.dot(y) > 1e-12 * s.norm() * y.norm()) {
      history.emplace_back(std::move(s), std::move(y));
      if (static_cast<int32_t>(history.size()) > options.memory) history.pop_front();
    }
    w = std::move(w_next);
    cur = std::move(next);
  }
  if (!sum.converged && cur.gradient.cwiseAbs().maxCoeff() <= gtol) {
    sum.converged = true;
    sum.stop_reason = "gradient tolerance reached";
  }
  sum.objective = cur.value;
  sum.gradient_norm = cur.gradient.cwiseAbs().maxCoeff();
  sum.feature_gap = (expert_features - cur.expected_features).cwiseAbs().maxCoeff();
  sum.weight_norm = w.norm();
  result.reward = LinearRewardTable(model, features, w);
  result.weights = std::move(w);
  result.policy = std::move(cur.soft.policy);
  result.expert_features = expert_features;
  result.expected_features = std::move(cur.expected_features);
  sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace crirl
