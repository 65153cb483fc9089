// Second-order selection of one reward in span(Psi), thesis 4.5 and Alg. 4.1
// steps 7-8.
//
//   tr-proj (default): R = -P_Psi t / ||P_Psi t||, t the trace functional
//     (tr H(psi) = t^T psi). The minimiser of tr H over unit rewards in
//     span(Psi): (4.18)-(4.19) without the definiteness filter. Depends only
//     on span(Psi), not on which orthonormal basis the SVD returned.
//   tr-heu: (4.18)-(4.19) on the ECO-R features that pass the definiteness
//     filter of step 7: keep psi_i when lambda_max <= -r lambda_min, flip its
//     sign when lambda_min >= -r lambda_max, drop it otherwise. r = 0 is the
//     thesis's strict semidefinite rule; the authors' code used r = 0.1.
//     Basis-dependent: the result is reported with the weights it used.
//     lambda_min and lambda_max come from Lanczos runs on matrix-free
//     Hessian products (SelectionOptions::eigen_solver; the dense reference
//     eigendecomposes every formed Hessian).
//   tr-opt (4.17) and me-opt (4.5.1): exact semidefinite programs
//     (core/steps/sdp_criteria.h, DSDP) over the Hessians of an orthonormal basis:
//     the whole ECO-R basis on the dense path, the Hessian-relevant subspace
//     S (dim <= N - 1, core/steps/hessian_subspace.h) on the reduced path. Both give
//     the same optimum (psi orthogonal to S has zero Hessian).
#ifndef CRIRL_CORE_STEPS_REWARD_SELECTION_H_
#define CRIRL_CORE_STEPS_REWARD_SELECTION_H_

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/base/progress.h"
#include "core/base/types.h"
#include "core/linalg/extreme_eigenvalues.h"
#include "core/steps/eco_r_projector.h"
#include "core/steps/policy_hessian.h"
#include "core/steps/sdp_criteria.h"

namespace crirl {

enum class Criterion { kTraceProjection, kTraceHeuristic, kTraceOpt, kMaxEigenvalueOpt };
// "tr-proj", "tr-heu", "tr-opt", "me-opt"
std::string_view CriterionName(Criterion c);
absl::StatusOr<Criterion> ParseCriterion(std::string_view name);

// How tr-heu finds lambda_min and lambda_max of each feature's Hessian (the
// only part of its spectrum the filter (4.18) uses).
//   kLanczos (default): core/linalg/extreme_eigenvalues.h on the products
//     v -> H(psi_i) v (HessianEstimator::Products: matrix-free on the finite
//     structured estimator), from a seeded random start. A feature whose run
//     does not converge within lanczos.max_iterations is redone with kDense.
//   kDense: the reference: every k x k Hessian formed and fully
//     eigendecomposed (Eigen::SelfAdjointEigenSolver), O(k^3) each.
enum class ExtremeEigenvalueSolver { kLanczos, kDense };
// "lanczos", "dense"
std::string_view ExtremeEigenvalueSolverName(ExtremeEigenvalueSolver s);

struct SelectionOptions {
  Criterion criterion = Criterion::kTraceProjection;
  double definiteness_ratio = 0.1;  // r of the tr-heu filter, in [0, 1]
  // Eigenvalues within zero_tolerance * max|lambda| of zero count as zero in
  // the filter (round-off in exactly semidefinite Hessians).
  double zero_tolerance = 1e-12;
  ExtremeEigenvalueSolver eigen_solver = ExtremeEigenvalueSolver::kLanczos;  // tr-heu
  // tr-heu with kLanczos: stopping rule (residual of both extreme Ritz pairs
  // <= 1e-12 max|theta|, at most 100 products) and the start vectors' seed.
  LanczosOptions lanczos;
  uint64_t lanczos_seed = 1;
  // Reduced path: eigenvalues of the Gram matrix of S (core/steps/hessian_subspace.h)
  // at or below this relative to the largest are dropped.
  double subspace_tolerance = 1e-9;
  SdpOptions sdp;  // tr-opt / me-opt (epsilon margin, tolerances)
  // Dense path, SDP criteria: refuse when the p Hessians would need more
  // doubles than this (p k^2; default 2^26 = 512 MiB).
  int64_t max_dense_sdp_doubles = int64_t{1} << 26;
  absl::Status Validate() const;
};

struct SelectionSummary {
  Criterion criterion = Criterion::kTraceProjection;
  double definiteness_ratio = 0.0;
  int32_t num_features = 0;  // p
  int32_t kept = 0;          // tr-heu: negative semidefinite-ish, kept as is
  int32_t flipped = 0;       // tr-heu: positive semidefinite-ish, sign switched
  int32_t dropped = 0;       // tr-heu: indefinite
  Vector feature_traces;     // tr H(psi_i), p
  Vector feature_max_eigenvalues;  // tr-heu only
  Vector feature_min_eigenvalues;  // tr-heu only
  // tr-heu: the solver used, Hessian-vector products of the Lanczos runs and
  // the features that fell back to the dense eigensolver.
  ExtremeEigenvalueSolver eigen_solver = ExtremeEigenvalueSolver::kLanczos;
  int64_t lanczos_products = 0;
  int32_t dense_eigen_fallbacks = 0;
  Vector weights;            // R = Psi weights (p); SDP: weights on the basis used
  // tr-proj: ||P_Psi t||, so that tr H(R) = -projected_trace_norm (4.19).
  double projected_trace_norm = 0.0;
  // Which basis `weights` refer to: tr-proj's reward does not depend on it;
  // tr-heu's does (the filter acts on individual basis vectors).
  std::string basis;
  // "dense" (an explicit orthonormal ECO-R basis) or "reduced" (projector +
  // Hessian-relevant subspace, no |D| x |D| matrix).
  std::string path = "dense";
  int32_t subspace_dimension = -1;  // dim S when it was built (SDP criteria)
  std::optional<SdpSummary> sdp;    // tr-opt / me-opt
  double seconds = 0.0;
};

struct SelectionResult {
  Vector reward;  // over D, unit norm
  SelectionSummary summary;
};

// `psi` is |D| x p with orthonormal columns. FailedPrecondition when no
// reward can be selected (p = 0, the trace functional vanishes on span(Psi),
// or the tr-heu filter keeps nothing), with a message saying what to change.
// Reports the phase-local fraction (wrap the callback with SubProgress).
absl::StatusOr<SelectionResult> SelectReward(ConstMatrixRef psi,
                                             const HessianEstimator& hessians,
                                             const SelectionOptions& options,
                                             const ProgressCallback& progress = {});

// The same selection on the reduced path: span(Psi) given by its projector.
// tr-proj is R = -P t / ||P t||; tr-opt / me-opt run on S; tr-heu needs
// individual basis vectors and is refused here (InvalidArgument: use the
// dense path).
absl::StatusOr<SelectionResult> SelectRewardReduced(const EcoRProjector& projector,
                                                    const HessianEstimator& hessians,
                                                    const SelectionOptions& options,
                                                    const ProgressCallback& progress = {});

}  // namespace crirl

#endif  // CRIRL_CORE_STEPS_REWARD_SELECTION_H_
