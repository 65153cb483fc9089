#include "core/steps/summary.h"

#include <Eigen/Eigenvalues>

#include "core/base/enum_names.h"
#include "core/steps/policy_hessian.h"

namespace crirl {

constexpr EnumName<SolverPath> kSolverPaths[] = {
    {SolverPath::kAuto, "auto"}, {SolverPath::kReduced, "reduced"}, {SolverPath::kDense, "dense"}};

std::string_view SolverPathName(SolverPath path) { return NameIn(kSolverPaths, path, "auto"); }

absl::StatusOr<SolverPath> ParseSolverPath(std::string_view name) {
  return ParseIn(kSolverPaths, name, "solver: unknown solver path ", '\'');
}

SolverPath ResolveSolverPath(SolverPath requested, Criterion criterion) {
  if (requested != SolverPath::kAuto) return requested;
  return criterion == Criterion::kTraceHeuristic ? SolverPath::kDense : SolverPath::kReduced;
}

void SummarizeRewardDiagnostics(const HessianEstimator& hessians, ConstMatrixRef scores,
                                ConstVectorRef delta, ConstVectorRef reward, CrIrlSummary* sum) {
  const Matrix h_final = hessians.Hessian(reward);
  sum->reward_hessian_trace = h_final.trace();
  sum->reward_hessian_eigenvalues =
      Eigen::SelfAdjointEigenSolver<Matrix>(h_final, Eigen::EigenvaluesOnly).eigenvalues();
  sum->first_order_residual =
      (scores.transpose() * (delta.asDiagonal() * reward)).norm() / reward.norm();
  sum->gradient_estimate_norm = hessians.Gradient(reward).norm();
}

}  // namespace crirl
