// Exact second-order reward selection as small semidefinite programs, thesis
// 4.5.1 (ME-opt) and 4.5.2 (TR-opt, eq. 4.17), solved with DSDP 5.8.
//
// Input: m symmetric k x k matrices H_1..H_m, the policy Hessians of the
// expected return for an ORTHONORMAL basis s_1..s_m of the Hessian-relevant
// subspace S (the Hessian-subspace reduction note, section 2), so that
// H(w) = sum_i w_i H_i (eq. 4.16) and ||w||_2 is the norm of the reward.
//
//   tr-opt (4.17): minimize tr H(w)      s.t. H(w) + eps I <= 0, ||w|| <= 1.
//   me-opt (4.5.1): minimize lambda_max(H(w)) s.t. the same constraints,
//     written with an epigraph variable t: H(w) <= t I, t <= -eps (t bounds
//     lambda_max from above, so t <= -eps is the eps constraint).
// ||w|| <= 1 is the LMI [[1, w^T], [w, I]] >= 0.
//
// Two exact reductions are applied before the solve:
//  * Blocked-to-zero directions (end of 4.5.1): x with H_i x = 0 for every i
//    has x^T H(w) x = 0 for every w, so eps > 0 is infeasible whenever such
//    x exist. Their span B (the common null space, found from the Gram matrix
//    sum_i H_i^2 and confirmed by ||H_i x|| <= blocked_tolerance * scale) is
//    reported as blocked_dimension. With project_blocked_directions the LMI
//    is imposed on B^perp: with V an orthonormal basis of B^perp,
//    H(w) = V (V^T H(w) V) V^T exactly, so V^T H(w) V + eps I <= 0 is the
//    thesis constraint with the blocked eigenvalues (always 0) exempted.
//  * Weights that do not move the Hessian: w in null of the map w -> H(w)
//    changes neither objective nor LMI but uses norm budget, so the optimum
//    has no component there. The SDP is solved over an orthonormal basis of
//    the row space of that map (dimension hessian_map_rank <= k(k+1)/2), e.g.
//    1 variable for 1D LQG whatever m is.
// Both are rotation-equivariant: for H'_j = sum_i Q_ij H_i (Q orthogonal) the
// optimum value is unchanged and the weights rotate as w' = Q^T w.
// The data are scaled by 1 / ||w -> H(w)|| before DSDP sees them (DSDP's
// tolerances are absolute); everything reported is in the caller's units.
//
// Failure behaviour / fallback:
//  * InvalidArgument: bad options, m = 0, ragged, non-square, non-symmetric
//    or non-finite matrices.
//  * FailedPrecondition, eps > 0 infeasible: either blocked directions exist
//    and projection is off (detected before solving), or DSDP certifies that
//    no ||w|| <= 1 satisfies H(w) + eps I <= 0. The message names the
//    constraint and the epsilon used and suggests epsilon = 0 (with eps = 0,
//    w = 0 is always feasible, so the problem is never infeasible).
//  * FailedPrecondition, degenerate optimum (eps = 0): "no non-zero reward in
//    S has a negative semidefinite Hessian" (tr-opt optimum 0, attained only
//    by w = 0), or for me-opt "the smallest lambda_max is 0" (w = 0 attains
//    it, so me-opt does not single out a reward; use tr-opt). A zero reward
//    is never returned as a success.
//  * ResourceExhausted: max_iterations reached without a feasible point.
//  * Internal: a DSDP error code, or DSDP stopped without a feasible point
//    and without an infeasibility certificate.
// A solve that stops early (e.g. DSDP "short steps") at a point satisfying
// the constraints within feasibility_tolerance is returned as a success with
// converged = false and the relative gap it reached.
//
// DSDP caveats: it keeps process-wide state (static operation tables and
// event counters), so SolveSecondOrderSdp serialises solves with a mutex
// (concurrent callers wait; safe from several job workers); and its
// internal error paths print a trace to stdout before returning the error
// code that becomes an Internal status here.
// Cost: DSDP forms an r x r Schur matrix from the dense k x k data, about
// m k^3 per iteration; measured (2 shared cores, Release) ~1 ms for
// m = 19, k = 2; 1-2 s for m = 99, k = 60; 25-35 s CPU for m = 99, k = 210.
#ifndef CRIRL_CORE_STEPS_SDP_CRITERIA_H_
#define CRIRL_CORE_STEPS_SDP_CRITERIA_H_

#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/base/progress.h"
#include "core/base/types.h"

namespace crirl {

enum class SdpCriterion { kTraceOpt, kMaxEigenvalueOpt };
std::string_view SdpCriterionName(SdpCriterion c);  // "tr-opt", "me-opt"
absl::StatusOr<SdpCriterion> ParseSdpCriterion(std::string_view name);

struct SdpOptions {
  // Margin of the definiteness constraint H(w) + epsilon I <= 0, in the units
  // of the Hessians. 0 (semidefinite) is always feasible.
  double epsilon = 0.0;
  // DSDP stops when (P - D) / (1 + |D|) falls below this (on the scaled
  // problem, whose objective is O(1)). The returned w is an interior point,
  // its objective within a few gap_tolerance * scale of the optimum.
  double gap_tolerance = 1e-8;
  int32_t max_iterations = 200;
  // Impose the LMI on the complement of the common null space of the H_i.
  bool project_blocked_directions = true;
  // Direction x (unit) is blocked when sqrt(sum_i ||H_i x||^2) <=
  // blocked_tolerance * sqrt(lambda_max(sum_i H_i^2)).
  double blocked_tolerance = 1e-9;
  // Singular values of the map w -> H(w) (Frobenius norm) below
  // map_tolerance * sigma_max are treated as zero (see the header comment).
  double map_tolerance = 1e-10;
  // Accepted violation of lambda_max(V^T H(w) V) <= -epsilon and ||w|| <= 1,
  // relative to the scale sigma_max of the map w -> H(w) (resp. to 1).
  double feasibility_tolerance = 1e-6;
  // An optimum with objective >= -degenerate_tolerance * sigma_max counts as
  // 0 (the degenerate cases above).
  double degenerate_tolerance = 1e-6;
  // Test seam: called on the DSDP solve's own thread before it starts (only
  // when a progress callback is given: that is when the solve runs on its
  // own thread). Tests block here to cancel while DSDP runs.
  std::function<void()> before_solve;
  absl::Status Validate() const;
};

struct SdpSummary {
  SdpCriterion criterion = SdpCriterion::kTraceOpt;
  double epsilon = 0.0;
  int32_t num_weights = 0;        // m
  int32_t matrix_size = 0;        // k
  int32_t blocked_dimension = 0;  // dim of the common null space of the H_i
  bool projected = false;         // LMI imposed on its complement
  int32_t lmi_size = 0;           // k - blocked_dimension if projected, else k
  int32_t hessian_map_rank = 0;   // number of SDP weight variables
  double scale = 0.0;             // sigma_max of w -> H(w); data divided by it
  bool feasible = false;          // weights satisfy the constraints (tolerance)
  bool converged = false;         // DSDP reported convergence
  std::string termination;        // DSDP stop reason and solution type
  int32_t iterations = 0;
  double objective = 0.0;         // tr H(w) (tr-opt) or lambda_max (me-opt)
  double trace = 0.0;             // tr H(w)
  // lambda_max of H(w) on the constrained subspace (B^perp when projected);
  // the blocked directions add eigenvalues that are exactly 0.
  double max_eigenvalue = 0.0;
  double full_max_eigenvalue = 0.0;  // lambda_max of the k x k H(w)
  double weight_norm = 0.0;
  // DSDP's objectives in the caller's units and the "minimize" sign
  // convention: primal_objective is the value of the weights problem at
  // DSDP's iterate (= objective up to round-off; it includes DSDP's penalty
  // when infeasible), dual_objective the lower bound from DSDP's X.
  double primal_objective = 0.0;
  double dual_objective = 0.0;
  double relative_gap = 0.0;  // |P - D| / max(1, |P|, |D|) on the scaled problem
  double setup_seconds = 0.0;  // DSDPSetup (factorises the data matrices)
  double solve_seconds = 0.0;  // DSDPSolve
  double seconds = 0.0;        // the whole call
};

struct SdpResult {
  Vector weights;  // m, ||weights|| = 1 up to the solver tolerance
  SdpSummary summary;
};

// Solves tr-opt or me-opt over w in R^m for H(w) = sum_i w_i hessians[i].
// Preconditions: m >= 1, every matrix k x k, symmetric (relative 1e-8) and
// finite. See the file comment for the reductions and every failure.
// `progress` is polled between Hessians during the set-up and every 20 ms
// while the SVD of the map and DSDP run on a thread of their own
// (core/base/abandonable_call.h; one DSDP iteration takes seconds for hundreds of
// weights); CancelledError as soon as it asks to stop. An abandoned DSDP
// solve stops at its next iteration (its monitor sees the flag) and releases
// the DSDP lock; an abandoned SVD runs to its end, then frees its matrices.
absl::StatusOr<SdpResult> SolveSecondOrderSdp(const std::vector<Matrix>& hessians,
                                              SdpCriterion criterion,
                                              const SdpOptions& options = {},
                                              const ProgressCallback& progress = {});

}  // namespace crirl

#endif  // CRIRL_CORE_STEPS_SDP_CRITERIA_H_
