#include "core/linalg/extreme_eigenvalues.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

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

namespace {

// |last component| of the unit eigenvector of the m x m symmetric
// tridiagonal T (diagonal a, off-diagonal b) for its eigenvalue theta: two
// steps of inverse iteration with T - theta I factored by Gaussian
// elimination with partial pivoting (LAPACK dgttrf; dstein's tiny-pivot
// rule), O(m). (1 / sqrt(-f'(theta)) from the Newton recurrence below is
// the same number in exact arithmetic but needs theta - max mu_k, which
// underflows the precision of theta exactly when the Ritz value has
// converged and the component is tiny.)
double LastEigenvectorComponent(const Vector& a, const Vector& b, int32_t m, double theta,
                                double norm_t) {
  if (m == 1) return 1.0;
  // U (diagonal d, super-diagonals du, du2), L's multipliers dl, pivots.
  Vector d = a.head(m).array() - theta;
  Vector dl = b.head(m - 1), du = b.head(m - 1), du2 = Vector::Zero(m);
  std::vector<char> swapped(m, 0);
  for (int32_t i = 0; i + 1 < m; ++i) {
    if (std::abs(d(i)) >= std::abs(dl(i))) {
      const double fact = d(i) != 0.0 ? dl(i) / d(i) : 0.0;
      dl(i) = fact;
      d(i + 1) -= fact * du(i);
    } else {
      const double fact = d(i) / dl(i);
      d(i) = dl(i);
      dl(i) = fact;
      const double temp = du(i);
      du(i) = d(i + 1);
      d(i + 1) = temp - fact * d(i + 1);
      if (i + 2 < m) {
        du2(i) = du(i + 1);
        du(i + 1) = -fact * du(i + 1);
      }
      swapped[i] = 1;
    }
  }
  // theta is an eigenvalue to working precision, so U is singular to
  // working precision: tiny pivots are replaced so that the solves amplify
  // the eigenvector instead of dividing by zero.
  const double tiny = std::numeric_limits<double>::epsilon() * std::max(norm_t, 1e-300);
  for (int32_t i = 0; i < m; ++i)
    if (std::abs(d(i)) < tiny) d(i) = d(i) < 0.0 ? -tiny : tiny;
  auto solve_u = [&](Vector& x) {
    for (int32_t i = m - 1; i >= 0; --i) {
      double v = x(i);
      if (i + 1 < m) v -= du(i) * x(i + 1);
      if (i + 2 < m) v -= du2(i) * x(i + 2);
      x(i) = v / d(i);
    }
  };
  Vector x = Vector::Ones(m);
  solve_u(x);  // first step: U x = 1 (any start; L and P only permute it)
  x /= x.lpNorm<Eigen::Infinity>();
  for (int32_t i = 0; i + 1 < m; ++i) {  // second step: L U x' = P x
    if (swapped[i]) std::swap(x(i), x(i + 1));
    x(i + 1) -= dl(i) * x(i);
  }
  solve_u(x);
  return std::abs(x(m - 1)) / x.norm();
}

// The largest eigenvalue theta of the m x m symmetric tridiagonal sign * T
// (T with diagonal a and squared off-diagonal b2; sign = -1 gives minus the
// smallest eigenvalue of T) and the last component of its unit eigenvector.
//
// The LDL^T pivots q_1..q_m of sign T - x I are all negative exactly when x
// lies right of every eigenvalue of the leading blocks (Sylvester; the Sturm
// count of LAPACK dstebz). There the last pivot is
//   f(x) = sign a_m - x + sum_k xi_k^2 / (x - mu_k)
// (mu_k the eigenvalues of the leading (m-1) x (m-1) block, interlacing
// below theta): decreasing and convex on (max mu_k, inf) with the single
// root theta, so Newton's method from a point left of theta in that interval
// increases monotonically and quadratically to it. A step from the right
// overshoots to the left, possibly past max mu_k (detected by a
// non-negative leading pivot): a bisection step inside the bracket then.
// f' = -1 - sum_k xi_k^2 / (x - mu_k)^2 comes from the same recurrence.
// Each evaluation is O(m); far from convergence Newton needs a handful
// where bisection needs about 60, and once theta - max mu_k is below the
// precision of theta (a converged Ritz value) the bracket ends it.
double LargestEigenvalue(const Vector& a, const Vector& b2, int32_t m, double sign, double hi,
                           double norm_t) {
  constexpr double kEps = std::numeric_limits<double>::epsilon();
  const double floor = kEps * norm_t;
  double lo = -std::numeric_limits<double>::infinity();
  double x = hi;
  for (int it = 0; it < 400; ++it) {
    double q = sign * a(0) - x, dq = -1.0;
    bool valid = true;
    for (int32_t i = 1; i < m; ++i) {
      if (!(q < 0.0)) {
        valid = false;
        break;
      }
      const double ratio = b2(i - 1) / q;
      dq = -1.0 + ratio * dq / q;
      q = sign * a(i) - x - ratio;
    }
    double next;
    if (!valid) {  // left of max mu_k, hence of theta
      lo = x;
      next = 0.5 * (lo + hi);
    } else {
      if (q == 0.0) break;
      if (q < 0.0) {
        hi = x;
      } else {
        lo = x;
      }
      next = x - q / dq;
      if (!(next < hi && next > lo)) next = std::isfinite(lo) ? 0.5 * (lo + hi) : next;
    }
    const double tol = 2.0 * kEps * std::max(std::abs(x), floor);
    if (std::abs(next - x) <= tol || hi - lo <= tol) {
      if (valid) x = next;
      break;
    }
    x = next;
  }
  return sign * x;
}

}  // namespace

ExtremeEigenvalues LanczosExtremeEigenvalues(int32_t n, const SymmetricProduct& apply,
                                             ConstVectorRef start,
                                             const LanczosOptions& options) {
  const int32_t max_steps =
      options.max_iterations > 0 ? std::min(n, options.max_iterations) : n;
  // The basis grows on demand: most runs stop after a few dozen steps.
  Matrix basis(n, std::min(max_steps, 32));
  Vector alpha(max_steps), beta(max_steps), beta_sq(max_steps);
  Vector w(n), coeffs;
  basis.col(0) = start / start.norm();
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

    if (j > 0) beta_sq(j - 1) = beta(j - 1) * beta(j - 1);
    double g_lo = alpha(0), g_hi = alpha(0);  // Gershgorin bounds of T_m
    for (int32_t i = 0; i < m; ++i) {
      const double radius = (i > 0 ? std::abs(beta(i - 1)) : 0.0) +
                            (i + 1 < m ? std::abs(beta(i)) : 0.0);
      g_lo = std::min(g_lo, alpha(i) - radius);
      g_hi = std::max(g_hi, alpha(i) + radius);
    }
    const double norm_t = std::max(std::abs(g_lo), std::abs(g_hi));
    out.max = LargestEigenvalue(alpha, beta_sq, m, 1.0, g_hi, norm_t);
    out.min = LargestEigenvalue(alpha, beta_sq, m, -1.0, -g_lo, norm_t);
    out.residual =
        beta(j) * std::max(LastEigenvectorComponent(alpha, beta, m, out.min, norm_t),
                           LastEigenvectorComponent(alpha, beta, m, out.max, norm_t));
    const double scale = std::max(std::abs(out.min), std::abs(out.max));
    const bool converged = m == n || out.residual <= options.relative_tolerance * scale;
    // m = n: T_n is similar to A. A vanishing residual includes beta_m = 0,
    // an invariant Krylov space (and the zero operator).
    if (converged) {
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
