// The smallest and largest eigenvalue of a symmetric operator given only by
// its products v -> A v: the Lanczos process with full reorthogonalisation
// (Golub & Van Loan, Matrix Computations, 4th ed., ch. 10), stopped
// when both extreme Ritz pairs have converged. Used by the tr-heu filter
// (thesis 4.5, Alg. 4.1 step 7), which needs lambda_min and lambda_max of one
// k x k Hessian per ECO-R basis vector and nothing else of its spectrum.
//
// Accuracy: after m steps, T_m (the m x m Lanczos tridiagonal) has Ritz
// values theta with residuals r = beta_m |s_m| (s the eigenvector of T_m);
// some eigenvalue of A lies within r of theta (the residual bound for
// symmetric matrices), and within r^2 / gap when theta is separated from the
// rest of the spectrum by gap (Kato-Temple). The process stops when r <= relative_tolerance * max|theta| for
// both extremes, when beta_m = 0 (the Krylov space is invariant: its Ritz
// values are eigenvalues), or at m = n (T_n is similar to A). Like every
// Krylov method it sees only eigenvectors the start vector touches; a random
// start touches all of them with probability one.
#ifndef CRIRL_CORE_LINALG_EXTREME_EIGENVALUES_H_
#define CRIRL_CORE_LINALG_EXTREME_EIGENVALUES_H_

#include <cstdint>
#include <functional>

#include "absl/status/status.h"
#include "core/base/types.h"

namespace crirl {

struct LanczosOptions {
  // Stop when the residual of both extreme Ritz pairs is at most this times
  // max|theta|: the eigenvalues are then within that relative distance of
  // eigenvalues of A (and much closer when they are separated).
  double relative_tolerance = 1e-12;
  // Give up (converged = false) after this many products; 0 = n.
  int32_t max_iterations = 100;
  absl::Status Validate() const;
};

struct ExtremeEigenvalues {
  double min = 0.0;
  double max = 0.0;
  int32_t iterations = 0;  // products with A
  // The stopping rule held (or the Krylov space became invariant, or m = n).
  bool converged = false;
  double residual = 0.0;   // the larger of the two extreme Ritz residuals
};

// `apply(v, out)` sets out = A v for the n x n symmetric A; `start` (size n,
// non-zero) is the first Lanczos vector (normalised here). Precondition:
// options.Validate() is ok and start.size() == n > 0.
using SymmetricProduct = std::function<void(ConstVectorRef v, Eigen::Ref<Vector> out)>;
ExtremeEigenvalues LanczosExtremeEigenvalues(int32_t n, const SymmetricProduct& apply,
                                             ConstVectorRef start,
                                             const LanczosOptions& options);

}  // namespace crirl

#endif  // CRIRL_CORE_LINALG_EXTREME_EIGENVALUES_H_
