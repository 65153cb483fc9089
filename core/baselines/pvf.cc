#include "core/baselines/pvf.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <unordered_map>

#include <Eigen/Eigenvalues>

#include "absl/strings/str_cat.h"
#include "core/base/enum_names.h"
#include "core/base/status_macros.h"
#include "core/finite/boltzmann_policy.h"
#include "core/steps/eco_r.h"
#include "core/steps/expert_policy.h"
#include "core/steps/policy_hessian.h"

namespace crirl {
namespace {

int32_t Find(std::vector<int32_t>& parent, int32_t i) {
  while (parent[i] != i) i = parent[i] = parent[parent[i]];
  return i;
}

}  // namespace

std::string_view PvfStationarityName(PvfStationarity s) {
  static constexpr EnumName<PvfStationarity> kNames[] = {
      {PvfStationarity::kNone, "none"},
      {PvfStationarity::kProjectScores, "project"},
      {PvfStationarity::kShapedEcoQ, "shaped"}};
  return NameIn(kNames, s, "shaped");
}

absl::Status PvfOptions::Validate() const {
  if (num_features < 1) {
    return absl::InvalidArgumentError(absl::StrCat("pvf.num_features: ", num_features,
                                                   " must be >= 1"));
  }
  if (!(relative_tolerance > 0.0 && relative_tolerance < 1.0)) {
    return absl::InvalidArgumentError(absl::StrCat("pvf.relative_tolerance: ",
                                                   relative_tolerance, " is outside (0, 1)"));
  }
  return absl::OkStatus();
}

Matrix OrthonormalizeColumns(ConstMatrixRef m, double relative_tolerance,
                             double reference_norm) {
  Matrix q(m.rows(), m.cols());
  Eigen::Index kept = 0;
  for (Eigen::Index c = 0; c < m.cols(); ++c) {
    Vector v = m.col(c);
    const double norm0 = v.norm();
    if (norm0 == 0.0) continue;
    for (int pass = 0; pass < 2; ++pass)
      for (Eigen::Index k = 0; k < kept; ++k) v -= q.col(k).dot(v) * q.col(k);
    const double norm = v.norm();
    if (norm <= relative_tolerance * std::max(norm0, reference_norm)) continue;
    q.col(kept++) = v / norm;
  }
  return q.leftCols(kept);
}

absl::StatusOr<StatePvf> ComputeStatePvf(const FiniteDataset& dataset,
                                         const PvfOptions& options) {
  CRIRL_RETURN_IF_ERROR(ValidateDataset(dataset));
  CRIRL_RETURN_IF_ERROR(options.Validate());
  StatePvf out;
  std::unordered_map<int32_t, int32_t> node;
  for (const Episode& e : dataset.episodes)
    for (const Step& st : e.steps) node.emplace(st.state, 0);
  out.states.reserve(node.size());
  for (const auto& [s, unused] : node) out.states.push_back(s);
  std::sort(out.states.begin(), out.states.end());
  for (size_t i = 0; i < out.states.size(); ++i) node[out.states[i]] = static_cast<int32_t>(i);
  const int32_t n = static_cast<int32_t>(out.states.size());

  Matrix w = Matrix::Zero(n, n);
  for (const Episode& e : dataset.episodes) {
    for (size_t t = 0; t + 1 < e.steps.size(); ++t) {
      const int32_t i = node[e.steps[t].state], j = node[e.steps[t + 1].state];
      w(i, j) = options.weighted ? w(i, j) + 1.0 : 1.0;
    }
  }
  w = 0.5 * (w + w.transpose()).eval();
  const Vector degree = w.rowwise().sum();

  std::vector<int32_t> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  for (int32_t i = 0; i < n; ++i) {
    if (degree(i) == 0.0) ++out.isolated_states;
    for (int32_t j = i; j < n; ++j) {
      if (w(i, j) == 0.0) continue;
      ++out.num_edges;
      parent[Find(parent, i)] = Find(parent, j);
    }
  }
  for (int32_t i = 0; i < n; ++i) out.num_components += Find(parent, i) == i ? 1 : 0;

  Matrix laplacian = -w;
  if (options.laplacian == LaplacianType::kCombinatorial) {
    laplacian.diagonal() += degree;
  } else {
    Vector inv_sqrt(n);
    for (int32_t i = 0; i < n; ++i) inv_sqrt(i) = degree(i) > 0.0 ? 1.0 / std::sqrt(degree(i)) : 0.0;
    laplacian = inv_sqrt.asDiagonal() * laplacian * inv_sqrt.asDiagonal();
    for (int32_t i = 0; i < n; ++i) laplacian(i, i) += degree(i) > 0.0 ? 1.0 : 0.0;
  }
  Eigen::SelfAdjointEigenSolver<Matrix> eig(laplacian);
  if (eig.info() != Eigen::Success) {
    return absl::InternalError("pvf: the eigensolver of the graph Laplacian did not converge");
  }
  const int32_t k = std::min(options.num_features, n);
  out.vectors = eig.eigenvectors().leftCols(k);
  out.eigenvalues = eig.eigenvalues().head(k);
  return out;
}

absl::StatusOr<Matrix> PvfPairFeatures(const VisitedPairs& pairs, const StatePvf& pvf,
                                       int32_t num_actions, const PvfOptions& options) {
  CRIRL_RETURN_IF_ERROR(options.Validate());
  const Eigen::Index k = pvf.vectors.cols();
  const bool per_action = options.extension == PvfExtension::kPerAction;
  if (per_action && num_actions < 1) {
    return absl::InvalidArgumentError("num_actions: must be >= 1");
  }
  const Eigen::Index width = per_action ? k * num_actions : k;
  Matrix m = Matrix::Zero(pairs.size(), width);
  for (int32_t j = 0; j < pairs.size(); ++j) {
    const auto it = std::lower_bound(pvf.states.begin(), pvf.states.end(), pairs.state(j));
    if (it == pvf.states.end() || *it != pairs.state(j)) {
      return absl::InvalidArgumentError(absl::StrCat("pairs[", j, "]: state ", pairs.state(j),
                                                     " is not a node of the PVF graph"));
    }
    const Eigen::Index node = it - pvf.states.begin();
    if (per_action && pairs.action(j) >= num_actions) {
      return absl::InvalidArgumentError(absl::StrCat("pairs[", j, "]: action ", pairs.action(j),
                                                     " >= num_actions ", num_actions));
    }
    for (Eigen::Index i = 0; i < k; ++i) {
      const Eigen::Index col = per_action ? i * num_actions + pairs.action(j) : i;
      m(j, col) = pvf.vectors(node, i);
    }
  }
  return OrthonormalizeColumns(m, options.relative_tolerance);
}

absl::Status PvfSolveOptions::Validate() const {
  CRIRL_RETURN_IF_ERROR(ValidateExpertOptions(*this));
  CRIRL_RETURN_IF_ERROR(pvf.Validate());
  CRIRL_RETURN_IF_ERROR(eco_q.Validate());
  return selection.Validate();
}

absl::StatusOr<PvfSolveResult> SolvePvf(const FiniteDataset& dataset,
                                        const Matrix* state_features,
                                        const PvfSolveOptions& options,
                                        const ProgressCallback& progress) {
  Stopwatch clock;
  PvfSolveResult result;
  PvfSolveSummary& sum = result.summary;
  CRIRL_ASSIGN_OR_RETURN(ExpertData data, PrepareExpertData(dataset, state_features, options,
                                                            progress, &clock, &sum.seconds));
  const BoltzmannPolicy& policy = data.expert.policy;
  const VisitedPairs& pairs = data.pairs;
  const ScoreMatrix& scores = data.scores;
  SummarizeExpertData(dataset, data, &sum);
  result.theta = data.expert.theta;

  CRIRL_RETURN_IF_ERROR(ReportProgress(progress, {"pvf", 0.2, ""}));
  CRIRL_ASSIGN_OR_RETURN(StatePvf pvf, ComputeStatePvf(dataset, options.pvf));
  sum.graph_states = static_cast<int32_t>(pvf.states.size());
  sum.graph_edges = pvf.num_edges;
  sum.graph_components = pvf.num_components;
  sum.pvf_eigenvalues = pvf.eigenvalues;
  CRIRL_ASSIGN_OR_RETURN(Matrix features,
                         PvfPairFeatures(pairs, pvf, sum.num_actions, options.pvf));
  sum.pvf_dimension = static_cast<int32_t>(features.cols());
  sum.seconds["pvf"] = clock.Lap();

  CRIRL_RETURN_IF_ERROR(ReportProgress(progress, {"projection", 0.3, ""}));
  sum.stationarity = options.stationarity;
  if (options.stationarity != PvfStationarity::kNone) {
    CRIRL_ASSIGN_OR_RETURN(EcoQResult eco_q, ComputeEcoQ(scores.scores, data.delta,
                                                         data.rank_bound, options.eco_q));
    sum.eco_q = eco_q.summary;
    Matrix projected = eco_q.phi * (eco_q.phi.transpose() * features);
    if (options.stationarity == PvfStationarity::kShapedEcoQ) {
      projected = ModelFreeShapingOperator(pairs, data.pi) * projected;
    }
    // Relative to the unit PVF columns, not to the projected ones: a column
    // the projection annihilates is round-off, however independent it looks.
    features = OrthonormalizeColumns(projected, options.pvf.relative_tolerance, 1.0);
  }
  sum.projected_dimension = static_cast<int32_t>(features.cols());
  if (features.cols() == 0) {
    return absl::FailedPreconditionError(
        "pvf: no PVF direction is left after removing the policy-gradient directions; "
        "raise pvf.num_features");
  }
  sum.seconds["projection"] = clock.Lap();

  CRIRL_RETURN_IF_ERROR(ReportProgress(progress, {"hessian", 0.4, ""}));
  CRIRL_ASSIGN_OR_RETURN(HessianEstimator hessians,
                         HessianEstimator::Create(policy, pairs, dataset, scores,
                                                  options.max_cached_hessian_doubles,
                                                  SubProgress(progress, 0.4, 0.7)));
  sum.seconds["hessian"] = clock.Lap();

  CRIRL_RETURN_IF_ERROR(ReportProgress(progress, {"select", 0.7, ""}));
  CRIRL_ASSIGN_OR_RETURN(SelectionResult sel,
                         SelectReward(features, hessians, options.selection,
                                      SubProgress(progress, 0.7, 0.95)));
  result.reward = std::move(sel.reward);
  sum.selection = std::move(sel.summary);
  sum.gradient_estimate_norm = hessians.Gradient(result.reward).norm();
  sum.seconds["select"] = clock.Lap();

  CRIRL_RETURN_IF_ERROR(
      CompleteResult(pairs, dataset, options.completion, &result, &sum.completion));
  result.features = std::move(features);
  sum.seconds["completion"] = clock.Lap();
  sum.seconds["total"] = clock.Total();
  CRIRL_RETURN_IF_ERROR(ReportProgress(progress, {"done", 1.0, ""}));
  return result;
}

}  // namespace crirl
