// The Hessian-relevant part S of the ECO-R space (hessian-subspace-reduction
// note, sections 1-2; docs/algorithm.md "Reduced solver"). The estimator
// (2.39) sees a reward psi only through h^T psi (N numbers), so for psi in
// span(Psi) orthogonal to S = span(P h_1, ..., P h_N) the Hessian is zero:
// Alg. 4.1 steps 7-8 on an orthonormal basis of S (dim <= min(N - 1, dim
// span(Psi))) are an exact instance of the algorithm, and the SDP criteria
// (4.17, 4.5.1) run over at most that many weights instead of |D|.
//
// S is the range of P h, and its orthonormal basis comes from whichever
// Gram matrix of P h is smaller, never from an |D| x N product:
// - episodes side (N <= |D|, e.g. continuous data, one pair per sample):
//   K = h^T P h = V Lambda V^T (N x N); s_i = P h v_i / sqrt(lambda_i), so
//   h^T s_i = sqrt(lambda_i) v_i and H(s_i) = sqrt(lambda_i) sum_e v_ie M_e;
// - pairs side (|D| < N, e.g. many Taxi episodes over a few thousand pairs):
//   C = P h h^T P = U Lambda U^T (|D| x |D|, the same non-zero eigenvalues);
//   s_i = u_i = P h (h^T u_i / lambda_i), so H(s_i) = sum_e (h^T u_i)_e M_e.
// Both give the same S and, up to a rotation of the basis, the same
// Hessians (tests/core/reduced_solver_test.cc compares them).
//
// Cancel: the Gram matrix is formed in blocks of columns with `progress`
// polled between them; its eigendecomposition (O(min(N, |D|)^3), minutes at
// N = 8000) runs on a thread of its own (core/base/abandonable_call.h) that owns
// only the Gram matrix, while `progress` is polled; the per-basis-vector
// Hessians are polled every 8.
#ifndef CRIRL_CORE_STEPS_HESSIAN_SUBSPACE_H_
#define CRIRL_CORE_STEPS_HESSIAN_SUBSPACE_H_

#include <cstdint>
#include <functional>
#include <vector>

#include "absl/status/statusor.h"
#include "core/base/progress.h"
#include "core/base/types.h"
#include "core/steps/eco_r_projector.h"
#include "core/steps/policy_hessian.h"

namespace crirl {

// Which Gram matrix of P h to eigendecompose (header comment).
enum class SubspaceSide { kAuto, kEpisodes, kPairs };

struct HessianSubspaceOptions {
  // Eigenvalues of the Gram matrix at or below relative_tolerance *
  // lambda_max are dropped (it is formed as X - (Q^T X)-type differences,
  // which lose ~1e-16 ||h||^2 to cancellation, hence the default 1e-9 in
  // SelectionOptions::subspace_tolerance).
  double relative_tolerance = 1e-9;
  // kAuto: the smaller of N and |D|.
  SubspaceSide side = SubspaceSide::kAuto;
  // Test seam: called on the eigendecomposition's own thread before it
  // starts (only when a progress callback is given). Tests block here to
  // cancel while the Gram step runs.
  std::function<void()> before_eigendecomposition;
};

struct HessianSubspace {
  // Basis vector i is s_i = P h coefficients.col(i) (N x m).
  Matrix coefficients;
  // H(s_i), k x k each.
  std::vector<Matrix> hessians;
  // All eigenvalues of the Gram matrix used (N or |D| of them), decreasing.
  Vector gram_eigenvalues;
  SubspaceSide side = SubspaceSide::kEpisodes;  // kEpisodes or kPairs, as used
  double relative_tolerance = 0.0;
  int32_t dimension() const { return static_cast<int32_t>(coefficients.cols()); }
};

// InvalidArgument for a tolerance outside (0, 1) or mismatched sizes;
// CancelledError as soon as `progress` asks to stop (an eigendecomposition
// then running is abandoned: it keeps a core busy until it ends, then frees
// its matrix).
absl::StatusOr<HessianSubspace> ComputeHessianSubspace(
    const EcoRProjector& projector, const HessianEstimator& hessians,
    const HessianSubspaceOptions& options, const ProgressCallback& progress = {});

// The reward over D for weights on the basis of S: P h coefficients w.
Vector SubspaceReward(const EcoRProjector& projector, const HessianEstimator& hessians,
                      const HessianSubspace& subspace, ConstVectorRef weights);

}  // namespace crirl

#endif  // CRIRL_CORE_STEPS_HESSIAN_SUBSPACE_H_
