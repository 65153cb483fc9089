#include "core/eval/metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"

namespace crirl::eval {
namespace {

// Continued fraction of the incomplete beta function (modified Lentz).
double BetaContinuedFraction(double a, double b, double x) {
  constexpr double kTiny = 1e-300;
  const double qab = a + b, qap = a + 1.0, qam = a - 1.0;
  double c = 1.0, d = 1.0 - qab * x / qap;
  if (std::abs(d) < kTiny) d = kTiny;
  d = 1.0 / d;
  double h = d;
  for (int m = 1; m <= 1000; ++m) {
    const int m2 = 2 * m;
    double aa = m * (b - m) * x / ((qam + m2) * (a + m2));
    d = 1.0 + aa * d;
    if (std::abs(d) < kTiny) d = kTiny;
    c = 1.0 + aa / c;
    if (std::abs(c) < kTiny) c = kTiny;
    d = 1.0 / d;
    h *= d * c;
    aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
    d = 1.0 + aa * d;
    if (std::abs(d) < kTiny) d = kTiny;
    c = 1.0 + aa / c;
    if (std::abs(c) < kTiny) c = kTiny;
    d = 1.0 / d;
    const double del = d * c;
    h *= del;
    if (std::abs(del - 1.0) < 1e-15) break;
  }
  return h;
}

// I_x(a, b), the regularised incomplete beta function.
double RegularisedBeta(double a, double b, double x) {
  if (x <= 0.0) return 0.0;
  if (x >= 1.0) return 1.0;
  const double log_front = std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) +
                           a * std::log(x) + b * std::log1p(-x);
  const double front = std::exp(log_front);
  if (x < (a + 1.0) / (a + b + 2.0)) return front * BetaContinuedFraction(a, b, x) / a;
  return 1.0 - front * BetaContinuedFraction(b, a, 1.0 - x) / b;
}

// P(T <= t) for t >= 0.
double StudentTCdf(double t, double nu) {
  return 1.0 - 0.5 * RegularisedBeta(0.5 * nu, 0.5, nu / (nu + t * t));
}

}  // namespace

absl::StatusOr<double> StudentTQuantile(double p, int32_t dof) {
  if (!(p > 0.0 && p < 1.0)) return absl::InvalidArgumentError(absl::StrCat("p: ", p, " is outside (0, 1)"));
  if (dof < 1) return absl::InvalidArgumentError(absl::StrCat("dof: ", dof, " < 1"));
  if (p == 0.5) return 0.0;
  const double q = std::max(p, 1.0 - p);  // solve for the upper quantile
  const double nu = dof;
  double lo = 0.0, hi = 1.0;
  while (StudentTCdf(hi, nu) < q) {
    hi *= 2.0;
    if (hi > 1e300) return absl::InvalidArgumentError("p: too close to 0 or 1");
  }
  // Bisection: monotone, robust, and 200 halvings reach double precision.
  for (int i = 0; i < 200 && hi - lo > 1e-14 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    (StudentTCdf(mid, nu) < q ? lo : hi) = mid;
  }
  const double t = 0.5 * (lo + hi);
  return p > 0.5 ? t : -t;
}

absl::StatusOr<ConfidenceInterval> MeanConfidenceInterval(ConstVectorRef values, double level) {
  if (values.size() == 0) return absl::InvalidArgumentError("values: empty");
  if (!values.allFinite()) return absl::InvalidArgumentError("values: not finite");
  if (!(level > 0.0 && level < 1.0)) {
    return absl::InvalidArgumentError(absl::StrCat("level: ", level, " is outside (0, 1)"));
  }
  ConfidenceInterval ci;
  ci.n = static_cast<int32_t>(values.size());
  ci.mean = values.mean();
  if (ci.n == 1) {
    ci.half_width = std::numeric_limits<double>::infinity();
  } else {
    ci.std_dev = std::sqrt((values.array() - ci.mean).square().sum() / (ci.n - 1));
    CRIRL_ASSIGN_OR_RETURN(const double t, StudentTQuantile(0.5 * (1.0 + level), ci.n - 1));
    ci.half_width = t * ci.std_dev / std::sqrt(static_cast<double>(ci.n));
  }
  ci.lower = ci.mean - ci.half_width;
  ci.upper = ci.mean + ci.half_width;
  return ci;
}

absl::StatusOr<CurveSummary> AggregateCurves(const std::vector<Vector>& runs, double level) {
  if (runs.empty()) return absl::InvalidArgumentError("runs: empty");
  const Eigen::Index points = runs[0].size();
  if (points == 0) return absl::InvalidArgumentError("runs[0]: empty curve");
  for (size_t r = 0; r < runs.size(); ++r) {
    if (runs[r].size() != points) {
      return absl::InvalidArgumentError(absl::StrCat("runs[", r, "]: ", runs[r].size(),
                                                     " points, expected ", points));
    }
  }
  CurveSummary out;
  out.num_runs = static_cast<int32_t>(runs.size());
  out.mean.resize(points);
  out.half_width.resize(points);
  out.lower.resize(points);
  out.upper.resize(points);
  Vector column(static_cast<Eigen::Index>(runs.size()));
  for (Eigen::Index i = 0; i < points; ++i) {
    for (size_t r = 0; r < runs.size(); ++r) column(static_cast<Eigen::Index>(r)) = runs[r](i);
    absl::StatusOr<ConfidenceInterval> ci = MeanConfidenceInterval(column, level);
    if (!ci.ok()) {
      return absl::InvalidArgumentError(absl::StrCat("point ", i, ": ", ci.status().message()));
    }
    out.mean(i) = ci->mean;
    out.half_width(i) = ci->half_width;
    out.lower(i) = ci->lower;
    out.upper(i) = ci->upper;
  }
  return out;
}

absl::StatusOr<Vector> NormalisedReturn(ConstVectorRef returns, double j_ref0, double j_expert) {
  if (!std::isfinite(j_ref0) || !std::isfinite(j_expert)) {
    return absl::InvalidArgumentError("j_ref0, j_expert: not finite");
  }
  if (j_expert == j_ref0) {
    return absl::InvalidArgumentError(
        absl::StrCat("j_expert: equals j_ref0 = ", j_ref0, ", the normalisation is undefined"));
  }
  if (!returns.allFinite()) return absl::InvalidArgumentError("returns: not finite");
  return Vector((returns.array() - j_ref0) / (j_expert - j_ref0));
}

absl::StatusOr<LearningSpeed> MeasureLearningSpeed(const std::vector<int32_t>& iterations,
                                                   ConstVectorRef returns, double j_ref0,
                                                   double j_expert, double fraction) {
  if (returns.size() == 0) return absl::InvalidArgumentError("returns: empty");
  if (static_cast<Eigen::Index>(iterations.size()) != returns.size()) {
    return absl::InvalidArgumentError(absl::StrCat("iterations: ", iterations.size(),
                                                   " entries, expected ", returns.size()));
  }
  for (size_t i = 1; i < iterations.size(); ++i) {
    if (iterations[i] <= iterations[i - 1]) {
      return absl::InvalidArgumentError(
          absl::StrCat("iterations: not strictly increasing at index ", i));
    }
  }
  if (!std::isfinite(fraction)) return absl::InvalidArgumentError("fraction: not finite");
  CRIRL_ASSIGN_OR_RETURN(const Vector normalised, NormalisedReturn(returns, j_ref0, j_expert));
  LearningSpeed out;
  out.final_normalised = normalised(normalised.size() - 1);
  out.best_normalised = normalised.maxCoeff();
  for (Eigen::Index i = 0; i < normalised.size(); ++i) {
    if (normalised(i) >= fraction) {
      out.iteration = iterations[static_cast<size_t>(i)];
      break;
    }
  }
  return out;
}

}  // namespace crirl::eval
