#include "core/extreme_eigenvalues.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>

#include "absl/strings/str_cat.h"

namespace crirl {

absl::Status LanczosOptions::Validate() const {
  if (!(relative_tolerance > 0.0 && relative_tolerance < 1.0)) {
    return absl::InvalidArgumentError(absl::StrCat("lanczos.relative_tolerance: ",
                                                   relative_tolerance, " is outside (0, 1)"));
  }
  if (max_iterations < 0) {
    return absl::InvalidArgumentError("lanczos.max_iterations: must be >= 0 (0 = no limit)");
  }
  return absl::OkStatus();
}

ExtremeEigenvalues LanczosExtremeEigenvalues(int32_t n, const SymmetricProduct& apply,
                                             ConstVectorRef start,
                                             const LanczosOptions& options) {
  const int32_t max_steps =
      options.max_iterations > 0 ? std::min(n, options.max_iterations) : n;
  // The basis grows on demand: most runs stop after a few dozen steps.
  Matrix basis(n, std::min(max_steps, 32));
  Vector alpha(max_steps), beta(max_steps);
  Vector w(n), coeffs;
  basis.col(0) = start / start.norm();
  Eigen::SelfAdjointEigenSolver<Matrix> ritz;
  ExtremeEigenvalues out;
  for (int32_t m = 1; m <= max_steps; ++m) {
    const int32_t j = m - 1;
    apply(basis.col(j), w);
    ++out.iterations;
    alpha(j) = basis.col(j).dot(w);
    w -= alpha(j) * basis.col(j);
    if (j > 0) w -= beta(j - 1) * basis.col(j - 1);
    // Full reorthogonalisation (one classical Gram-Schmidt pass after the
    // three-term recurrence): without it the basis loses orthogonality as
    // Ritz values converge and T_m grows spurious copies of them.
    const auto q = basis.leftCols(m);
    coeffs.noalias() = q.transpose() * w;
    w.noalias() -= q * coeffs;
    beta(j) = w.norm();

    ritz.computeFromTridiagonal(alpha.head(m), beta.head(m - 1), Eigen::ComputeEigenvectors);
    out.min = ritz.eigenvalues()(0);
    out.max = ritz.eigenvalues()(m - 1);
    const double r_min = beta(j) * std::abs(ritz.eigenvectors()(m - 1, 0));
    const double r_max = beta(j) * std::abs(ritz.eigenvectors()(m - 1, m - 1));
    out.residual = std::max(r_min, r_max);
    const double scale = std::max(std::abs(out.min), std::abs(out.max));
    // m = n: T_n is similar to A. A vanishing residual includes beta_m = 0,
    // an invariant Krylov space (and the zero operator).
    if (m == n || out.residual <= options.relative_tolerance * scale) {
      out.converged = true;
      return out;
    }
    if (m == max_steps) break;
    if (m >= basis.cols()) {
      basis.conservativeResize(Eigen::NoChange, std::min<Eigen::Index>(max_steps, 2 * m));
    }
    basis.col(m) = w / beta(j);
  }
  return out;
}

}  // namespace crirl
