// Convex quadratic minimisation over the probability simplex,
//
//   min_w  w^T H w   s.t.  w >= 0,  sum_i w_i = 1,
//
// H symmetric positive semidefinite (q x q). GIRL (thesis 3.6.1, eq. 3.23
// with the simplex restriction) solves it with H = G^T G, G the matrix of
// per-feature policy gradients.
//
// Two methods:
//   kEnumerate: exact active-set enumeration. For every non-empty support S
//     the equality-constrained problem on S is solved through its KKT system
//     [H_SS 1; 1^T 0] [w_S; lambda] = [0; 1] (minimum-norm solution by a
//     complete orthogonal decomposition, so singular H is fine); feasible
//     candidates are compared by objective. The optimum is the relative-
//     interior minimiser of some face and unique on that face's affine hull,
//     so it is among the candidates. 2^q - 1 solves: q <= max_enumerate_dim.
//   kProjectedGradient: FISTA with step 1/L (L = largest eigenvalue of 2H)
//     and the exact sort-based Euclidean projection onto the simplex;
//     stops when max |w_{k+1} - w_k| <= tolerance.
//   kAuto: kEnumerate when q <= max_enumerate_dim, else kProjectedGradient.
#ifndef CRIRL_CORE_EVAL_SIMPLEX_QP_H_
#define CRIRL_CORE_EVAL_SIMPLEX_QP_H_

#include <cstdint>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/base/types.h"

namespace crirl::eval {

struct SimplexQpOptions {
  enum class Method { kAuto, kEnumerate, kProjectedGradient };
  Method method = Method::kAuto;
  int32_t max_enumerate_dim = 12;  // 4095 supports
  int32_t max_iterations = 200000;  // projected gradient
  double tolerance = 1e-13;         // projected gradient step size stop
  absl::Status Validate() const;
};

struct SimplexQpResult {
  Vector w;                 // on the simplex
  double objective = 0.0;   // w^T H w
  SimplexQpOptions::Method method = SimplexQpOptions::Method::kEnumerate;  // the one used
  int32_t iterations = 0;   // supports tried / gradient iterations
  // KKT check: with g = 2 H w and lambda = min_i g_i, the largest
  // g_i - lambda over the support (w_i > 1e-12), divided by max(1, |g|_inf).
  // 0 at an exact optimum (support gradients equal and minimal).
  double kkt_violation = 0.0;
};

// The Euclidean projection of v onto the simplex (sort-based, exact).
Vector ProjectOntoSimplex(ConstVectorRef v);

// InvalidArgument if H is not square, non-finite, not symmetric (1e-10
// relative) or has a clearly negative eigenvalue (< -1e-10 max |H_ij|);
// also for kEnumerate with q > max_enumerate_dim. FailedPrecondition if
// the projected gradient does not converge in max_iterations.
absl::StatusOr<SimplexQpResult> MinimiseOnSimplex(ConstMatrixRef H,
                                                  const SimplexQpOptions& options = {});

}  // namespace crirl::eval

#endif  // CRIRL_CORE_EVAL_SIMPLEX_QP_H_
