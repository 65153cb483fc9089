// The two SDP criteria share every step (input checks, the blocked-direction
// and map-rank reductions, the DSDP solve of core/linalg/dsdp.h on its own
// thread, the feasibility and degeneracy verdicts), and each verdict reads
// the same summary, so both are one function.
#include "core/steps/sdp_criteria.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <utility>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/base/abandonable_call.h"
#include "core/base/status_macros.h"
#include "core/linalg/dsdp.h"

namespace crirl {
namespace {

// DSDP's infeasibility variable r (scaled units) below this counts as 0.
constexpr double kPenaltyFloor = 1e-12;

// svec with sqrt(2) on the off-diagonal, so that dot products of the vectors
// are Frobenius inner products of the matrices.
void SymmetricVectorize(const Matrix& a, double* out) {
  const int64_t n = a.rows();
  for (int64_t i = 0; i < n; ++i) {
    for (int64_t j = 0; j < i; ++j) out[PackedIndex(i, j)] = kSqrt2 * a(i, j);
    out[PackedIndex(i, i)] = a(i, i);
  }
}

double MaxEigenvalue(const Matrix& a) {
  if (a.rows() == 0) return 0.0;
  Eigen::SelfAdjointEigenSolver<Matrix> es(a, Eigen::EigenvaluesOnly);
  return es.eigenvalues()(a.rows() - 1);
}

}  // namespace

std::string_view SdpCriterionName(SdpCriterion c) {
  return c == SdpCriterion::kMaxEigenvalueOpt ? "me-opt" : "tr-opt";
}

absl::StatusOr<SdpCriterion> ParseSdpCriterion(std::string_view name) {
  if (name == "tr-opt") return SdpCriterion::kTraceOpt;
  if (name == "me-opt") return SdpCriterion::kMaxEigenvalueOpt;
  return absl::InvalidArgumentError(absl::StrCat("sdp.criterion: unknown criterion '",
                                                 std::string(name),
                                                 "' (expected tr-opt or me-opt)"));
}

absl::Status SdpOptions::Validate() const {
  if (!(epsilon >= 0.0) || !std::isfinite(epsilon)) {
    return absl::InvalidArgumentError(
        absl::StrCat("sdp.epsilon: ", epsilon, " must be finite and >= 0"));
  }
  if (!(gap_tolerance > 0.0 && gap_tolerance < 1.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("sdp.gap_tolerance: ", gap_tolerance, " is outside (0, 1)"));
  }
  if (max_iterations < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("sdp.max_iterations: ", max_iterations, " must be >= 1"));
  }
  const std::pair<const char*, double> unit_tolerances[] = {
      {"blocked_tolerance", blocked_tolerance},
      {"map_tolerance", map_tolerance},
      {"feasibility_tolerance", feasibility_tolerance},
      {"degenerate_tolerance", degenerate_tolerance}};
  for (const auto& [name, value] : unit_tolerances) {
    if (!(value >= 0.0 && value < 1.0)) {
      return absl::InvalidArgumentError(
          absl::StrCat("sdp.", name, ": ", value, " is outside [0, 1)"));
    }
  }
  return absl::OkStatus();
}

namespace {

// The rank of the map w -> H(w) and its row space (SolveSecondOrderSdp),
// owned jointly by the caller and the thread that computes it
// (RunAbandonable), which may outlive a cancelled call.
struct MapRank {
  Matrix map;  // p x m, column i = svec of H_i
  double tolerance = 0.0;
  double scale = 0.0;   // sigma_max
  Matrix weight_basis;  // m x r, orthonormal
  Matrix reduced_map;   // p x r, map * weight_basis / scale

  absl::Status Run() {
    Eigen::BDCSVD<Matrix> svd(map, Eigen::ComputeThinV);
    const Vector& sigma = svd.singularValues();
    scale = sigma(0);
    int64_t r = 0;
    while (r < sigma.size() && sigma(r) > tolerance * scale) ++r;
    weight_basis = svd.matrixV().leftCols(r);
    reduced_map = (map * weight_basis) / scale;
    map.resize(0, 0);
    return absl::OkStatus();
  }
};

}  // namespace

absl::StatusOr<SdpResult> SolveSecondOrderSdp(const std::vector<Matrix>& hessians,
                                              SdpCriterion criterion,
                                              const SdpOptions& options,
                                              const ProgressCallback& progress) {
  const auto start = std::chrono::steady_clock::now();
  CRIRL_RETURN_IF_ERROR(options.Validate());
  const std::string name(SdpCriterionName(criterion));
  const bool me_opt = criterion == SdpCriterion::kMaxEigenvalueOpt;
  const int64_t m = static_cast<int64_t>(hessians.size());
  if (m == 0) return absl::InvalidArgumentError(name + ": no Hessians (m = 0)");
  const int64_t k = hessians[0].rows();
  if (k == 0) return absl::InvalidArgumentError(name + ": Hessians are 0 x 0");
  // The set-up below is O(m k^3 + p m^2): seconds for hundreds of Hessians,
  // so it polls the cancel between Hessians.
  auto poll_setup = [&](int64_t i, const char* what) -> absl::Status {
    if (!progress || i % 8 != 0) return absl::OkStatus();
    return ReportProgress(progress,
                          {"select", 0.2, absl::StrCat("semidefinite program set-up: ", what)});
  };
  std::vector<Matrix> sym(m);
  for (int64_t i = 0; i < m; ++i) {
    CRIRL_RETURN_IF_ERROR(poll_setup(i, "checking the Hessians"));
    const Matrix& h = hessians[i];
    if (h.rows() != k || h.cols() != k) {
      return absl::InvalidArgumentError(absl::StrCat(name, ": Hessian ", i, " is ", h.rows(),
                                                     " x ", h.cols(), ", expected ", k,
                                                     " x ", k));
    }
    if (!h.allFinite()) {
      return absl::InvalidArgumentError(absl::StrCat(name, ": Hessian ", i, " is not finite"));
    }
    const double asym = (h - h.transpose()).cwiseAbs().maxCoeff();
    const double size = h.cwiseAbs().maxCoeff();
    if (asym > 1e-8 * size) {
      return absl::InvalidArgumentError(absl::StrCat(
          name, ": Hessian ", i, " is not symmetric (max |H - H^T| = ", asym,
          ", max |H| = ", size, ")"));
    }
    sym[i] = 0.5 * (h + h.transpose());
  }

  SdpResult result;
  SdpSummary& s = result.summary;
  s.criterion = criterion;
  s.epsilon = options.epsilon;
  s.num_weights = static_cast<int32_t>(m);
  s.matrix_size = static_cast<int32_t>(k);

  // Common null space: null(sum_i H_i^2) = {x : H_i x = 0 for all i}. The
  // Gram eigenvalues only resolve singular values down to ~1e-8, so small
  // ones are confirmed by the residual sqrt(sum_i ||H_i x||^2) itself.
  Matrix gram = Matrix::Zero(k, k);
  for (int64_t i = 0; i < m; ++i) {
    CRIRL_RETURN_IF_ERROR(poll_setup(i, "sum_i H_i^2"));
    gram.noalias() += sym[i] * sym[i];
  }
  Eigen::SelfAdjointEigenSolver<Matrix> gram_es(gram);
  if (gram_es.info() != Eigen::Success) {
    return absl::InternalError(name + ": eigendecomposition of sum_i H_i^2 failed");
  }
  const double gram_max = gram_es.eigenvalues()(k - 1);
  if (!(gram_max > 0.0)) {
    return absl::FailedPreconditionError(
        name + ": every Hessian is zero, so no reward in S has a curvature to select by");
  }
  const double sigma_stack = std::sqrt(gram_max);
  std::vector<int64_t> kept_directions;
  const double candidate = std::max(options.blocked_tolerance, 1e-12) * gram_max;
  for (int64_t j = 0; j < k; ++j) {
    bool blocked = false;
    if (gram_es.eigenvalues()(j) <= candidate) {
      CRIRL_RETURN_IF_ERROR(poll_setup(0, "blocked directions"));
      const Vector v = gram_es.eigenvectors().col(j);
      double residual2 = 0.0;
      for (const Matrix& h : sym) residual2 += (h * v).squaredNorm();
      blocked = std::sqrt(residual2) <= options.blocked_tolerance * sigma_stack;
    }
    if (!blocked) kept_directions.push_back(j);
  }
  s.blocked_dimension = static_cast<int32_t>(k - kept_directions.size());
  s.projected = options.project_blocked_directions && s.blocked_dimension > 0;
  if (options.epsilon > 0.0 && s.blocked_dimension > 0 && !s.projected) {
    return absl::FailedPreconditionError(absl::StrCat(
        name, ": H(w) + epsilon I <= 0 is infeasible for every w with epsilon = ",
        options.epsilon, ": the Hessians share a ", s.blocked_dimension,
        "-dimensional null space (blocked-to-zero eigenvalues, thesis 4.5.1); set "
        "project_blocked_directions or use epsilon = 0"));
  }

  // The LMI lives on range(basis): identity, or the complement of the
  // blocked directions.
  const int64_t n = s.projected ? static_cast<int64_t>(kept_directions.size()) : k;
  s.lmi_size = static_cast<int32_t>(n);
  Matrix basis;
  if (s.projected) {
    basis.resize(k, n);
    for (int64_t j = 0; j < n; ++j) basis.col(j) = gram_es.eigenvectors().col(kept_directions[j]);
  }
  const int64_t packed = n * (n + 1) / 2;
  Matrix map(packed, m);  // column i = svec of the (projected) H_i
  for (int64_t i = 0; i < m; ++i) {
    CRIRL_RETURN_IF_ERROR(poll_setup(i, "packing the Hessians"));
    if (s.projected) {
      const Matrix reduced = basis.transpose() * sym[i] * basis;
      SymmetricVectorize(reduced, map.col(i).data());
    } else {
      SymmetricVectorize(sym[i], map.col(i).data());
    }
  }

  // Weights along null(w -> H(w)) only spend norm; keep the row space. The
  // SVD (O(p m^2)) runs on a thread of its own while the cancel is polled.
  auto rank = std::make_shared<MapRank>();
  rank->map = std::move(map);
  rank->tolerance = options.map_tolerance;
  std::function<absl::Status()> poll_svd;
  if (progress) poll_svd = [&] { return poll_setup(0, "SVD of the Hessian map"); };
  CRIRL_RETURN_IF_ERROR(RunAbandonable([rank] { return rank->Run(); }, poll_svd));
  const double scale = rank->scale;
  s.scale = scale;
  const int64_t r = rank->weight_basis.cols();
  s.hessian_map_rank = static_cast<int32_t>(r);
  const Matrix weight_basis = std::move(rank->weight_basis);  // m x r, orthonormal
  const double eps = options.epsilon / scale;

  auto run = std::make_shared<DsdpRun>();
  run->reduced_map = std::move(rank->reduced_map);
  rank.reset();
  run->n = n;
  run->me_opt = me_opt;
  run->eps = eps;
  run->gap_tolerance = options.gap_tolerance;
  run->max_iterations = options.max_iterations;
  std::function<absl::Status()> poll_dsdp;
  if (progress) {
    run->before_solve = options.before_solve;
    const int max_iterations = std::max(1, options.max_iterations);
    poll_dsdp = [&progress, run = run.get(), max_iterations] {
      const int iteration = run->iteration.load();
      const double fraction = 0.2 + 0.7 * std::min(1.0, double(iteration) / max_iterations);
      absl::Status st = ReportProgress(
          progress, {"select", fraction,
                     absl::StrCat("semidefinite program, iteration ", iteration)});
      if (!st.ok()) run->abandoned.store(true);
      return st;
    };
  }
  CRIRL_RETURN_IF_ERROR(RunAbandonable([run] { return run->Run(); }, poll_dsdp));
  s.setup_seconds = run->setup_seconds;
  s.solve_seconds = run->solve_seconds;
  const DSDPTerminationReason reason = run->reason;
  const DSDPSolutionType type = run->type;
  const int iterations = run->iterations;
  const double dd = run->dd, pp = run->pp, penalty = run->penalty;
  const Vector& y = run->y;
  s.iterations = iterations;
  s.converged = reason == DSDP_CONVERGED;
  s.termination = absl::StrCat(TerminationText(reason), "; ", SolutionTypeText(type),
                               penalty > kPenaltyFloor ? absl::StrCat("; infeasibility r = ", penalty) : "");
  // DSDP maximizes -objective: its dual value is ours at the returned w (an
  // upper bound), its primal value a lower bound on the optimum.
  s.primal_objective = -dd * scale;
  s.dual_objective = -pp * scale;
  s.relative_gap = std::abs(pp - dd) / std::max({1.0, std::abs(pp), std::abs(dd)});

  result.weights = weight_basis * y.head(r);
  Matrix h_w = Matrix::Zero(k, k);
  for (int64_t i = 0; i < m; ++i) h_w.noalias() += result.weights(i) * sym[i];
  s.weight_norm = result.weights.norm();
  s.trace = h_w.trace();
  s.full_max_eigenvalue = MaxEigenvalue(h_w);
  s.max_eigenvalue =
      s.projected ? MaxEigenvalue(basis.transpose() * h_w * basis) : s.full_max_eigenvalue;
  s.objective = me_opt ? s.max_eigenvalue : s.trace;
  s.feasible = result.weights.allFinite() &&
               s.max_eigenvalue <= -options.epsilon + options.feasibility_tolerance * scale &&
               s.weight_norm <= 1.0 + options.feasibility_tolerance;
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  const std::string where = absl::StrFormat(
      "(m = %d, k = %d, LMI on %d dims, blocked %d, epsilon = %g; DSDP: %s after %d "
      "iterations; at the returned w: lambda_max = %g, ||w|| = %g)",
      s.num_weights, s.matrix_size, s.lmi_size, s.blocked_dimension, options.epsilon,
      s.termination, s.iterations, s.max_eigenvalue, s.weight_norm);
  if (!s.feasible) {
    // DSDP solves the penalised problem S = C - A^T y + r I; a converged run
    // that still needs r > 0 certifies that no feasible w exists (its
    // solution type does not always say so).
    if ((type == DSDP_INFEASIBLE || (s.converged && penalty > kPenaltyFloor)) &&
        options.epsilon > 0.0) {
      return absl::FailedPreconditionError(absl::StrCat(
          name, ": infeasible: no w with ||w|| <= 1 satisfies H(w) + epsilon I <= 0 for "
                "epsilon = ",
          options.epsilon, "; use a smaller epsilon or epsilon = 0 ", where));
    }
    if (reason == DSDP_MAX_IT) {
      return absl::ResourceExhaustedError(absl::StrCat(
          name, ": no feasible w after max_iterations = ", options.max_iterations, " ", where));
    }
    return absl::InternalError(absl::StrCat(
        name, ": DSDP stopped without a feasible w or an infeasibility certificate ", where));
  }
  if (s.objective >= -options.degenerate_tolerance * scale) {
    if (!me_opt) {
      return absl::FailedPreconditionError(absl::StrCat(
          name, ": no non-zero reward in S has a negative semidefinite Hessian (the optimum "
                "is w = 0, trace ",
          s.objective, ") ", where));
    }
    return absl::FailedPreconditionError(absl::StrCat(
        name, ": the smallest lambda_max(H(w)) with H(w) <= 0 is 0 (w = 0 attains it): no "
              "reward in S has a negative definite Hessian",
        s.projected ? " on the non-blocked directions" : "",
        ", so me-opt does not single out a reward; use tr-opt ", where));
  }
  return result;
}

}  // namespace crirl
