// Alg. 4.1 for continuous data: the dense reference path next to the
// reduced one (projector, penalised extension), so that each step of one
// can be compared with the other's; the kNN averaging operator of the V
// estimate is in value_averaging.cc.
#include "core/continuous/continuous_crirl.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"
#include "core/base/validate.h"
#include "core/continuous/knn_search.h"
#include "core/continuous/value_averaging.h"
#include "core/steps/policy_hessian.h"

namespace crirl {
namespace {

using continuous_internal::StateAveragingOperator;
using continuous_internal::Whitened;
using continuous_internal::WhitenedSamples;

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

absl::StatusOr<Vector> FitPolicy(const GaussianLinearPolicy& policy, ConstMatrixRef states,
                                 ConstMatrixRef actions, double ridge) {
  return FitGaussianLinearPolicy(policy, states, actions, ridge);
}

absl::StatusOr<Vector> FitPolicy(const GaussianRbfPolicy& policy, ConstMatrixRef states,
                                 ConstMatrixRef actions, double ridge) {
  return FitGaussianRbfPolicy(policy, states, actions, ridge);
}

// The action noise's standard deviation: sqrt of the mean diagonal of Sigma
// (linear), sigma (RBF).
double PolicyNoiseScale(const GaussianLinearPolicy& policy) {
  return std::sqrt(policy.covariance().diagonal().mean());
}
double PolicyNoiseScale(const GaussianRbfPolicy& policy) { return std::sqrt(policy.variance()); }

}  // namespace

std::string_view ContinuousPolicyModelName(ContinuousPolicyModel m) {
  return m == ContinuousPolicyModel::kGaussianRbf ? "rbf" : "linear";
}

absl::StatusOr<ContinuousPolicyModel> ParseContinuousPolicyModel(std::string_view name) {
  for (ContinuousPolicyModel m :
       {ContinuousPolicyModel::kGaussianLinear, ContinuousPolicyModel::kGaussianRbf}) {
    if (name == ContinuousPolicyModelName(m)) return m;
  }
  return absl::InvalidArgumentError(
      absl::StrCat("policy: unknown \"", std::string(name), "\" (expected linear or rbf)"));
}

std::string_view ValueEstimatorName(ValueEstimator e) {
  return e == ValueEstimator::kAuthors ? "authors" : "kernel-importance";
}

absl::StatusOr<ValueEstimator> ParseValueEstimator(std::string_view name) {
  for (ValueEstimator e : {ValueEstimator::kKernelImportance, ValueEstimator::kAuthors}) {
    if (name == ValueEstimatorName(e)) return e;
  }
  return absl::InvalidArgumentError(absl::StrCat("value_estimator: unknown \"", std::string(name),
                                                 "\" (expected kernel-importance or authors)"));
}

std::string_view ValueBandwidthRuleName(ValueBandwidthRule r) {
  switch (r) {
    case ValueBandwidthRule::kMedianNeighbour: return "median";
    case ValueBandwidthRule::kAdaptive: return "adaptive";
    case ValueBandwidthRule::kStateScale: return "scale";
  }
  return "?";
}

absl::StatusOr<ValueBandwidthRule> ParseValueBandwidthRule(std::string_view name) {
  for (ValueBandwidthRule r : {ValueBandwidthRule::kMedianNeighbour, ValueBandwidthRule::kAdaptive,
                               ValueBandwidthRule::kStateScale}) {
    if (name == ValueBandwidthRuleName(r)) return r;
  }
  return absl::InvalidArgumentError(absl::StrCat("value_bandwidth_rule: unknown \"",
                                                 std::string(name),
                                                 "\" (expected median, adaptive or scale)"));
}

absl::Status ContinuousCrIrlOptions::Validate() const {
  if (covariance.size() > 0 && (covariance.rows() != covariance.cols() || !covariance.allFinite())) {
    return absl::InvalidArgumentError("covariance: must be a finite square matrix");
  }
  if (policy == ContinuousPolicyModel::kGaussianRbf) {
    if (gain != GainStructure::kFull) {
      return absl::InvalidArgumentError("gain: the diagonal gain applies to the linear policy only");
    }
    CRIRL_RETURN_IF_ERROR(rbf.Validate());
  }
  if (theta.has_value() && !theta->allFinite()) {
    return absl::InvalidArgumentError("theta: contains NaN or infinite values");
  }
  CRIRL_RETURN_IF_ERROR(
      CheckOption(FiniteNonNegative(bc_ridge), "bc_ridge", bc_ridge, "finite and >= 0"));
  if (eco_r.mode != EcoRMode::kModelFree) {
    return absl::InvalidArgumentError(
        "eco_r.mode: continuous data supports model-free ECO-R only (the model-based "
        "operator needs a transition model over the samples)");
  }
  CRIRL_RETURN_IF_ERROR(
      CheckOption(value_neighbors >= 1, "value_neighbors", value_neighbors, ">= 1"));
  CRIRL_RETURN_IF_ERROR(CheckOption(FiniteNonNegative(value_bandwidth), "value_bandwidth",
                                    value_bandwidth, "finite and >= 0"));
  if (max_samples < 1) return absl::InvalidArgumentError("max_samples: must be >= 1");
  CRIRL_RETURN_IF_ERROR(absorbing.Validate());
  CRIRL_RETURN_IF_ERROR(bootstrap.Validate());
  if (max_reduced_samples < 1) {
    return absl::InvalidArgumentError("max_reduced_samples: must be >= 1");
  }
  if (solver == SolverPath::kReduced && selection.criterion == Criterion::kTraceHeuristic) {
    return absl::InvalidArgumentError(
        "solver: tr-heu filters individual ECO-R basis vectors and needs solver dense (or auto)");
  }
  CRIRL_RETURN_IF_ERROR(projector.Validate());
  CRIRL_RETURN_IF_ERROR(eco_q.Validate());
  CRIRL_RETURN_IF_ERROR(eco_r.Validate());
  CRIRL_RETURN_IF_ERROR(generalize.Validate());
  CRIRL_RETURN_IF_ERROR(holdout.Validate());
  CRIRL_RETURN_IF_ERROR(selection.Validate());
  CRIRL_RETURN_IF_ERROR(knn.Validate());
  return absl::OkStatus();
}

namespace {

// The Hessian / gradient estimator (2.36, 2.39) of `data` under `policy` at
// theta, for the held-out diagnostic: the same per-episode terms as
// SolveWithPolicy's.
template <typename Policy>
absl::StatusOr<HessianEstimator> EstimatorFor(const Policy& policy, ConstVectorRef theta,
                                              const ContinuousDataset& data) {
  const Matrix states = data.StackedStates();
  const Matrix scores = policy.ScoreMatrix(theta, states, data.StackedActions());
  const int32_t n_ep = static_cast<int32_t>(data.episodes.size());
  SparseMatrix gamma_visits(data.NumSteps(), n_ep);
  gamma_visits.reserve(data.NumSteps());
  Matrix g(policy.num_params(), n_ep);
  std::vector<Matrix> m(n_ep);
  Eigen::Index row = 0;
  for (int32_t e = 0; e < n_ep; ++e) {
    gamma_visits.startVec(e);
    const Eigen::Index len = data.episodes[e].num_steps();
    double discount = 1.0;
    for (Eigen::Index t = 0; t < len; ++t) {
      gamma_visits.insertBack(row + t, e) = discount;
      discount *= data.gamma;
    }
    g.col(e) = scores.middleRows(row, len).colwise().sum().transpose();
    m[e] = g.col(e) * g.col(e).transpose() + policy.LogHessianSum(states.middleRows(row, len));
    row += len;
  }
  gamma_visits.finalize();
  return HessianEstimator::FromEpisodeTerms(std::move(g), m, gamma_visits);
}

HoldoutDiagnostic UnavailableHoldout(int32_t folds, std::string_view why) {
  HoldoutDiagnostic d;
  d.folds = folds;
  d.available = false;
  d.heldout_step_norm = std::numeric_limits<double>::infinity();
  d.verdict = absl::StrCat("held-out diagnostic unavailable: ", std::string(why));
  return d;
}

// The held-out diagnostic of core/steps/generalization.h (HoldoutDiagnostic) for
// the solve of `dataset` with `options` at theta under `policy`.
template <typename Policy>
absl::StatusOr<HoldoutDiagnostic> RunHoldout(const ContinuousDataset& dataset,
                                             const ContinuousCrIrlOptions& options,
                                             const Policy& policy, ConstVectorRef theta,
                                             const ProgressCallback& progress) {
  const int32_t folds = options.holdout.folds;
  HoldoutDiagnostic d;
  d.folds = folds;
  const Eigen::Index k = policy.num_params();
  d.in_sample_gradient = Vector::Zero(k);
  d.heldout_gradient = Vector::Zero(k);
  Matrix in_hessian = Matrix::Zero(k, k), out_hessian = Matrix::Zero(k, k);
  // Every fold solves at the full data's theta under the same policy (for
  // the RBF policy: the same grid), without a diagnostic of its own.
  ContinuousCrIrlOptions fold_options = options;
  fold_options.holdout.folds = 0;
  // A fold's solve is a plain one: the job's bootstrap intervals come from
  // its own replicates, not from each fold's (which cost folds x replicates
  // more solves).
  fold_options.bootstrap = BootstrapOptions{};
  fold_options.theta = Vector(theta);
  if constexpr (std::same_as<Policy, GaussianRbfPolicy>) {
    fold_options.rbf.lower = policy.centres().colwise().minCoeff().transpose();
    fold_options.rbf.upper = policy.centres().colwise().maxCoeff().transpose();
    fold_options.rbf.width = policy.deltas()(0);
  }
  for (int32_t f = 0; f < folds; ++f) {
    ContinuousDataset train, held;
    for (ContinuousDataset* part : {&train, &held}) {
      part->state_dim = dataset.state_dim;
      part->action_dim = dataset.action_dim;
      part->gamma = dataset.gamma;
    }
    for (size_t e = 0; e < dataset.episodes.size(); ++e) {
      (static_cast<int32_t>(e % folds) == f ? held : train).episodes.push_back(dataset.episodes[e]);
    }
    const double lo = static_cast<double>(f) / folds, hi = static_cast<double>(f + 1) / folds;
    // The fold's own phases are reported inside this one ("holdout", "fold
    // 1/2: eco_r"), so a job's timeline is not the solve's phases again.
    const ProgressCallback fold_progress = SubProgress(progress, lo, hi);
    const ProgressCallback as_holdout =
        fold_progress ? ProgressCallback([&fold_progress, f, folds](const Progress& p) {
          Progress q = p;
          q.phase = "holdout";
          q.message = absl::StrCat("fold ", f + 1, "/", folds, ": ", p.phase);
          return fold_progress(q);
        })
                      : ProgressCallback();
    absl::StatusOr<ContinuousCrIrlResult> solved =
        SolveContinuous(train, fold_options, as_holdout);
    if (!solved.ok()) {
      // A cancel ends the solve; any other failure only this diagnostic.
      if (solved.status().code() == absl::StatusCode::kCancelled) return solved.status();
      return UnavailableHoldout(folds, absl::StrCat("fold ", f + 1, " of ", folds, ": ",
                                                    solved.status().message()));
    }
    const ContinuousCrIrlResult& fit = *solved;
    // The fold's model is evaluated here: its trees and P_max (which a
    // solve's own model leaves to its first evaluation) under this phase's
    // callback, so that a cancel still lands inside them.
    CRIRL_RETURN_IF_ERROR(fit.model->Prepare(as_holdout));
    const Matrix held_states = held.StackedStates();
    // The fold model's support is the training samples in this order.
    Vector in_r = fit.model->EvaluateSupport();
    CRIRL_ASSIGN_OR_RETURN(Vector out_r, fit.model->Evaluate(held_states, held.StackedActions()));
    // [0, 1] over the training samples (the Table 5.3 convention), the same
    // affine map on the held-out ones.
    const double r_lo = in_r.minCoeff(), r_span = in_r.maxCoeff() - r_lo;
    const double scale = r_span > 0.0 ? 1.0 / r_span : 1.0;
    in_r = (in_r.array() - r_lo) * scale;
    out_r = (out_r.array() - r_lo) * scale;
    CRIRL_ASSIGN_OR_RETURN(HessianEstimator in_est, EstimatorFor(policy, theta, train));
    CRIRL_ASSIGN_OR_RETURN(HessianEstimator out_est, EstimatorFor(policy, theta, held));
    d.in_sample_gradient += in_est.Gradient(in_r) / folds;
    d.heldout_gradient += out_est.Gradient(out_r) / folds;
    in_hessian += in_est.Hessian(in_r) / folds;
    out_hessian += out_est.Hessian(out_r) / folds;
  }
  const auto eigenvalues = [](const Matrix& h) -> Vector {
    return Eigen::SelfAdjointEigenSolver<Matrix>(0.5 * (h + h.transpose()), Eigen::EigenvaluesOnly)
        .eigenvalues();
  };
  d.in_sample_hessian_eigenvalues = eigenvalues(in_hessian);
  d.heldout_hessian_eigenvalues = eigenvalues(out_hessian);
  FinishHoldoutDiagnostic(out_hessian, theta, options.holdout.tolerance, &d);
  return d;
}

// Alg. 4.1 on the samples under either Gaussian policy: the policy enters
// through ScoreMatrix (4.9), LogDensities and the whitened log pi(a_i|s_j)
// of the V estimate (4.14), and LogHessianSum (2.39).
template <typename Policy>
absl::StatusOr<ContinuousCrIrlResult> SolveWithPolicy(
    const ContinuousDataset& dataset, const ContinuousCrIrlOptions& options, const Policy& policy,
    ConstMatrixRef states, ConstMatrixRef actions, SolverPath path,
    std::chrono::steady_clock::time_point start, double setup_seconds,
    const ProgressCallback& progress, ContinuousSolveOutput output) {
  auto lap = std::chrono::steady_clock::now();
  auto phase_seconds = [&lap]() {
    const double s = Seconds(lap);
    lap = std::chrono::steady_clock::now();
    return s;
  };
  const int64_t n = dataset.NumSteps();
  const bool dense = path == SolverPath::kDense;
  ContinuousCrIrlResult result;
  CrIrlSummary& sum = result.summary;
  sum.num_episodes = static_cast<int32_t>(dataset.episodes.size());
  sum.num_steps = n;
  sum.num_pairs = static_cast<int32_t>(n);
  sum.num_params = policy.num_params();
  sum.num_active_params = policy.num_params();
  sum.occupancy = OccupancyEstimator::kMonteCarlo;
  sum.solver = path;

  CRIRL_RETURN_IF_ERROR(ReportProgress(progress, {"bc", 0.0, ""}));
  if (options.theta.has_value()) {
    if (options.theta->size() != policy.num_params()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "theta: size ", options.theta->size(), " but the policy has ", policy.num_params(),
          " parameters"));
    }
    result.theta = *options.theta;
    sum.theta_given = true;
  } else {
    absl::StatusOr<Vector> fit = FitPolicy(policy, states, actions, options.bc_ridge);
    if (!fit.ok()) {
      // The fit names its own argument; here it is this option.
      std::string message(fit.status().message());
      if (message.rfind("ridge: ", 0) == 0) message = "bc_ridge: " + message.substr(7);
      return absl::Status(fit.status().code(), message);
    }
    result.theta = *std::move(fit);
  }
  sum.seconds["bc"] = setup_seconds + phase_seconds();

  // Each sample is its own pair: delta_j = gamma^t / N (4.8), and Gamma has
  // one entry per sample.
  CRIRL_RETURN_IF_ERROR(ReportProgress(progress, {"occupancy", 0.1, ""}));
  const int32_t n_ep = sum.num_episodes;
  // Gamma (n x episodes, gamma^t at sample j of episode e) is assembled
  // directly in compressed columns: column e holds its episode's samples,
  // which are consecutive rows (no n-triplet sort).
  Vector delta(n);
  SparseMatrix gamma_visits(n, n_ep);
  gamma_visits.reserve(n);
  {
    Eigen::Index j = 0;
    for (int32_t e = 0; e < n_ep; ++e) {
      gamma_visits.startVec(e);
      double discount = 1.0;
      for (int64_t t = 0; t < dataset.episodes[e].num_steps(); ++t, ++j) {
        delta(j) = discount / n_ep;
        gamma_visits.insertBack(j, e) = discount;
        discount *= dataset.gamma;
      }
    }
    gamma_visits.finalize();
  }
  const Matrix scores = policy.ScoreMatrix(result.theta, states, actions);
  const Vector log_density = policy.LogDensities(result.theta, states, actions);
  sum.seconds["occupancy"] = phase_seconds();

  CRIRL_RETURN_IF_ERROR(ReportProgress(progress, {"eco_q", 0.2, ""}));
  const int32_t rank_bound = static_cast<int32_t>(std::min<int64_t>(n, policy.num_params()));
  // A Generalization (core/steps/generalization.h) replaces the per-sample ECO-Q /
  // ECO-R spaces with ones inside the span of `features` (n x m).
  const Generalization generalize = BasisOf(options.generalize.method);
  const bool in_basis = generalize != Generalization::kNone;
  if (options.generalize.method != Generalization::kNone) {
    sum.generalization = GeneralizationSummary{.method = options.generalize.method};
  }
  Matrix features;
  std::optional<EcoQResult> eco_q;
  std::optional<ScoreRangeResult> range;
  if (in_basis) {
    // z = (standardised state, whitened action residual), the coordinates in
    // which the expert's samples form a blob.
    const WhitenedSamples white = Whitened(policy, result.theta, states, actions);
    Matrix z(n, states.cols() + white.actions.rows());
    const Eigen::RowVectorXd mean = states.colwise().mean();
    for (Eigen::Index d = 0; d < states.cols(); ++d) {
      const Vector centred = states.col(d).array() - mean(d);
      const double sd = std::sqrt(centred.squaredNorm() / static_cast<double>(n));
      z.col(d) = sd > 0.0 ? Vector(centred / sd) : centred;
    }
    z.rightCols(white.actions.rows()) = (white.actions - white.means).transpose();
    GeneralizationSummary& gs = *sum.generalization;
    CRIRL_ASSIGN_OR_RETURN(features, RbfFeatures(z, options.generalize, &gs.basis_width));
    gs.basis_size = static_cast<int32_t>(features.cols());
    sum.eco_q.dimension = static_cast<int32_t>(features.cols());
  } else if (dense) {
    CRIRL_ASSIGN_OR_RETURN(eco_q, ComputeEcoQ(scores, delta, rank_bound, options.eco_q));
    sum.eco_q = eco_q->summary;
  } else {
    CRIRL_ASSIGN_OR_RETURN(range, ComputeScoreRange(scores, delta, rank_bound, options.eco_q));
    sum.eco_q = range->summary;
  }
  sum.seconds["eco_q"] = phase_seconds();

  CRIRL_RETURN_IF_ERROR(ReportProgress(progress, {"eco_r", 0.35, ""}));
  // pi_tilde of (4.14), T = I - A: the n x value_neighbors operator, one copy
  // alive (moved into the projector on the reduced path). In 1D the reduced
  // path builds it in state order, the projector's banded order.
  RowSparseMatrix averaging;
  std::vector<uint32_t> state_order;
  const bool banded = !dense && !in_basis && options.projector.use_banded_order;
  if (generalize != Generalization::kRewardBasis) {
    CRIRL_RETURN_IF_ERROR(StateAveragingOperator(
        Whitened(policy, result.theta, states, actions), states, log_density, options,
        &result.value_bandwidth, progress, &averaging, banded ? &state_order : nullptr));
  }
  std::optional<EcoRResult> eco_r;
  std::optional<EcoRProjector> projector;
  // Generalization: span(Psi) as an orthonormal n x p basis.
  Matrix basis_psi;
  if (generalize == Generalization::kQBasis) {
    // ECO-Q (4.10) within the basis: w in null(S^T diag(delta) B); ECO-R by
    // the shaping of (4.14): Psi = (I - pi_tilde) B null(...).
    const Matrix c = scores.transpose() * (delta.asDiagonal() * features);
    const Matrix q = features * NullSpace(c, &sum.generalization->constraint_rank);
    const Matrix shaped = q - averaging * q;
    RowSparseMatrix().swap(averaging);
    basis_psi = OrthonormalSpan(shaped);
  } else if (dense && !in_basis) {
    SparseMatrix op(n, n);
    {
      const SparseMatrix columns = averaging;
      RowSparseMatrix().swap(averaging);
      op.setIdentity();
      op -= columns;
    }
    CRIRL_ASSIGN_OR_RETURN(eco_r, ComputeEcoR(op, eco_q->phi, options.eco_r, progress));
    sum.eco_r = eco_r->summary;
    eco_q.reset();  // |D| x |D|: release before the Hessian phase
  } else if (!in_basis) {
    CRIRL_ASSIGN_OR_RETURN(
        projector,
        state_order.empty()
            ? EcoRProjector::CreateFromTransition(std::move(averaging), range->range,
                                                  options.projector, progress)
            : EcoRProjector::CreateFromBandedTransition(std::move(averaging), state_order,
                                                        range->range, options.projector,
                                                        progress));
    sum.projector = projector->summary();
    sum.eco_r.mode = options.eco_r.mode;
    sum.eco_r.input_dimension = range->summary.dimension;
    sum.eco_r.dimension = projector->dimension();
    sum.eco_r.relative_tolerance = options.projector.complement_tolerance;
    sum.eco_r.seconds = projector->summary().seconds;
  }
  sum.seconds["eco_r"] = phase_seconds();

  // Per-episode terms of (2.39): g_e and M_e = g_e g_e^T + sum_t Hess log pi.
  CRIRL_RETURN_IF_ERROR(ReportProgress(progress, {"hessian", 0.5, ""}));
  Matrix g(policy.num_params(), n_ep);
  std::vector<Matrix> m(n_ep);
  {
    Eigen::Index row = 0;
    for (int32_t e = 0; e < n_ep; ++e) {
      if (e % 64 == 0) CRIRL_RETURN_IF_ERROR(ReportProgress(progress, {"hessian", 0.5, ""}));
      const Eigen::Index len = dataset.episodes[e].num_steps();
      g.col(e) = scores.middleRows(row, len).colwise().sum().transpose();
      m[e] = g.col(e) * g.col(e).transpose() +
             policy.LogHessianSum(states.middleRows(row, len));
      row += len;
    }
  }
  CRIRL_ASSIGN_OR_RETURN(HessianEstimator hessians,
                         HessianEstimator::FromEpisodeTerms(std::move(g), m, gamma_visits));
  sum.hessian_episodes = n_ep;
  sum.hessian_cached = true;
  sum.seconds["hessian"] = phase_seconds();

  if (generalize == Generalization::kRewardBasis) {
    // R = B u with the G(PO)MDP first-order condition G u = 0 (2.36).
    std::vector<int64_t> lengths;
    for (const auto& e : dataset.episodes) lengths.push_back(e.num_steps());
    const Matrix g_features = ScoreToGoGradient(scores, lengths, dataset.gamma, features);
    basis_psi =
        OrthonormalSpan(features * NullSpace(g_features, &sum.generalization->constraint_rank));
  }
  if (in_basis) {
    features = Matrix();
    sum.generalization->dimension = static_cast<int32_t>(basis_psi.cols());
    sum.eco_r.mode = options.eco_r.mode;
    sum.eco_r.input_dimension = sum.eco_q.dimension - sum.generalization->constraint_rank;
    sum.eco_r.dimension = static_cast<int32_t>(basis_psi.cols());
    if (basis_psi.cols() == 0) {
      return absl::FailedPreconditionError(absl::StrCat(
          "generalize: the ", std::string(GeneralizationName(generalize)), " basis of ",
          sum.generalization->basis_size, " features leaves no reward after the first-order "
          "condition; raise generalize.basis_size"));
    }
  }

  CRIRL_RETURN_IF_ERROR(ReportProgress(progress, {"select", 0.7, ""}));
  CRIRL_ASSIGN_OR_RETURN(
      SelectionResult sel,
      in_basis ? SelectReward(basis_psi, hessians, options.selection,
                              SubProgress(progress, 0.7, 0.85))
      : dense  ? SelectReward(eco_r->psi, hessians, options.selection,
                              SubProgress(progress, 0.7, 0.85))
               : SelectRewardReduced(*projector, hessians, options.selection,
                                     SubProgress(progress, 0.7, 0.85)));
  result.reward = std::move(sel.reward);
  sum.selection = std::move(sel.summary);
  sum.seconds["select"] = phase_seconds();
  if (output == ContinuousSolveOutput::kRewardOnly) {
    sum.seconds["total"] = Seconds(start);
    return result;
  }

  CRIRL_RETURN_IF_ERROR(ReportProgress(progress, {"diagnostics", 0.85, ""}));
  SummarizeRewardDiagnostics(hessians, scores, delta, result.reward, &sum);
  const auto eigenvalues = [](const Matrix& h) -> Vector {
    return Eigen::SelfAdjointEigenSolver<Matrix>(h, Eigen::EigenvaluesOnly).eigenvalues();
  };
  const double lo = result.reward.minCoeff();
  const double span = result.reward.maxCoeff() - lo;
  if (span > 0.0) {
    const Vector scaled = (result.reward.array() - lo) / span;
    result.scaled_reward_hessian_eigenvalues = eigenvalues(hessians.Hessian(scaled));
  }
  if (dataset.HasRewards()) {
    Vector data_reward(n);
    Eigen::Index row = 0;
    for (const auto& e : dataset.episodes) {
      data_reward.segment(row, e.num_steps()) = e.rewards;
      row += e.num_steps();
    }
    const double dlo = data_reward.minCoeff();
    const double dspan = data_reward.maxCoeff() - dlo;
    if (dspan > 0.0) data_reward = (data_reward.array() - dlo) / dspan;
    result.data_reward_hessian_eigenvalues = eigenvalues(hessians.Hessian(data_reward));
  }
  sum.seconds["diagnostics"] = phase_seconds();

  CRIRL_RETURN_IF_ERROR(ReportProgress(progress, {"extension", 0.9, ""}));
  KnnRewardOptions knn = options.knn;
  if (ScalesExtension(options.generalize.method)) {
    // core/steps/generalization.h: sigma_S from the states' spread, sigma_A and
    // sigma_p from the policy's action noise.
    const Matrix centred = states.rowwise() - states.colwise().mean();
    const double state_sd =
        std::sqrt(centred.squaredNorm() / (static_cast<double>(n) * states.cols()));
    const double action_sd = PolicyNoiseScale(policy);
    // Only the bandwidths left at the thesis's defaults: a caller's own
    // value (e.g. sent through a job spec that cannot name the method) wins.
    const KnnRewardOptions thesis;
    if (state_sd > 0.0 && knn.state_bandwidth == thesis.state_bandwidth) {
      knn.state_bandwidth = state_sd;
    }
    if (action_sd > 0.0 && knn.action_bandwidth == thesis.action_bandwidth) {
      knn.action_bandwidth = action_sd;
    }
    if (action_sd > 0.0 && knn.penalty.bandwidth == thesis.penalty.bandwidth) {
      knn.penalty.bandwidth = action_sd;
    }
    sum.generalization->extension_state_bandwidth = knn.state_bandwidth;
    sum.generalization->extension_action_bandwidth = knn.action_bandwidth;
  }
  CRIRL_ASSIGN_OR_RETURN(KnnRewardModel model,
                         KnnRewardModel::Create(states, actions, result.reward, knn,
                                                SubProgress(progress, 0.9, 1.0)));
  // The absorbing state of terminated episodes (issue 23).
  CRIRL_ASSIGN_OR_RETURN(std::optional<KnnTerminalRewards> terminal,
                         AbsorbingTerminalRewards(model, dataset, options.absorbing));
  CRIRL_ASSIGN_OR_RETURN(result.model, model.WithTerminal(std::move(terminal)));
  sum.seconds["extension"] = phase_seconds();
  if (options.holdout.folds >= 2) {
    const int32_t k = options.holdout.folds;
    // Each training part needs two episodes: with one, the baseline of
    // (2.39) cancels every Hessian.
    const int32_t smallest_train = n_ep - (n_ep + k - 1) / k;
    if (n_ep < k || smallest_train < 2) {
      sum.holdout = UnavailableHoldout(
          k, absl::StrCat(n_ep, " episodes are too few for ", k,
                          " folds (each fold trains on at least 2 episodes)"));
    } else {
      CRIRL_RETURN_IF_ERROR(ReportProgress(progress, {"holdout", 0.95, ""}));
      CRIRL_ASSIGN_OR_RETURN(HoldoutDiagnostic holdout,
                             RunHoldout(dataset, options, policy, result.theta,
                                        SubProgress(progress, 0.95, 1.0)));
      sum.holdout = std::move(holdout);
    }
    sum.seconds["holdout"] = phase_seconds();
  }
  sum.seconds["total"] = Seconds(start);
  CRIRL_RETURN_IF_ERROR(ReportProgress(progress, {"done", 1.0, ""}));
  return result;
}

}  // namespace

absl::StatusOr<ContinuousCrIrlResult> SolveContinuousWithoutBootstrap(
    const ContinuousDataset& dataset, const ContinuousCrIrlOptions& options,
    const ProgressCallback& progress, ContinuousSolveOutput output) {
  const auto start = std::chrono::steady_clock::now();
  auto lap = start;
  auto phase_seconds = [&lap]() {
    const double s = Seconds(lap);
    lap = std::chrono::steady_clock::now();
    return s;
  };
  CRIRL_RETURN_IF_ERROR(ValidateContinuousDataset(dataset));
  CRIRL_RETURN_IF_ERROR(options.Validate());
  const int64_t n = dataset.NumSteps();
  const SolverPath path = ResolveSolverPath(options.solver, options.selection.criterion);
  const bool dense = path == SolverPath::kDense;
  if (dense && n > options.max_samples) {
    return absl::ResourceExhaustedError(absl::StrCat(
        "dataset: ", n, " samples exceed the dense solver's limit max_samples = ",
        options.max_samples, " (O(n^3) time, O(n^2) memory); use solver reduced"));
  }
  if (!dense && n > options.max_reduced_samples) {
    return absl::ResourceExhaustedError(absl::StrCat(
        "dataset: ", n, " samples exceed the reduced solver's limit max_reduced_samples = ",
        options.max_reduced_samples));
  }
  const Matrix states = dataset.StackedStates();
  const Matrix actions = dataset.StackedActions();
  if (options.policy == ContinuousPolicyModel::kGaussianRbf) {
    if (dataset.action_dim != 1) {
      return absl::InvalidArgumentError(absl::StrCat(
          "policy: the RBF policy (eq. 5.8) has a scalar action; the data has action_dim = ",
          dataset.action_dim));
    }
    CRIRL_ASSIGN_OR_RETURN(GaussianRbfPolicy policy, BuildRbfPolicy(options, states));
    CRIRL_ASSIGN_OR_RETURN(ContinuousCrIrlResult result,
                           SolveWithPolicy(dataset, options, policy, states, actions, path,
                                           start, phase_seconds(), progress, output));
    RbfPolicySummary rbf;
    rbf.centres_per_dim = options.rbf.centres_per_dim;
    rbf.num_centres = policy.num_centres();
    rbf.lower = policy.centres().colwise().minCoeff().transpose();
    rbf.upper = policy.centres().colwise().maxCoeff().transpose();
    rbf.width = policy.deltas()(0);
    rbf.variance = policy.variance();
    rbf.bias = policy.bias_feature();
    result.summary.policy_model = "gaussian-rbf";
    result.summary.rbf = std::move(rbf);
    result.rbf_policy = std::move(policy);
    return result;
  }
  const Matrix covariance = options.covariance.size() > 0
                                ? options.covariance
                                : Matrix::Identity(dataset.action_dim, dataset.action_dim);
  if (covariance.rows() != dataset.action_dim) {
    return absl::InvalidArgumentError(absl::StrCat("covariance: ", covariance.rows(), " x ",
                                                   covariance.cols(), ", expected action_dim = ",
                                                   dataset.action_dim));
  }
  CRIRL_ASSIGN_OR_RETURN(GaussianLinearPolicy policy,
                         GaussianLinearPolicy::Create(covariance, dataset.state_dim, options.gain));
  ContinuousCrIrlResult result;
  CRIRL_ASSIGN_OR_RETURN(result, SolveWithPolicy(dataset, options, policy, states, actions, path,
                                                 start, phase_seconds(), progress, output));
  result.summary.policy_model = "gaussian-linear";
  return result;
}

}  // namespace crirl
