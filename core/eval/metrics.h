// Evaluation metrics over repeated runs (thesis 5.1, 5.2.1: "all data are
// averaged over 40 runs and the error bars correspond to the 95% confidence
// intervals"): Student-t confidence intervals, per-iteration curve
// aggregation, and learning speed.
#ifndef CRIRL_CORE_EVAL_METRICS_H_
#define CRIRL_CORE_EVAL_METRICS_H_

#include <cstdint>
#include <optional>
#include <vector>

#include "absl/status/statusor.h"
#include "core/base/types.h"

namespace crirl::eval {

// The p-quantile of Student's t with `dof` degrees of freedom (p in (0, 1),
// dof >= 1), from the regularised incomplete beta function, to ~1e-12
// relative. InvalidArgument otherwise.
absl::StatusOr<double> StudentTQuantile(double p, int32_t dof);

struct ConfidenceInterval {
  int32_t n = 0;
  double mean = 0.0;
  double std_dev = 0.0;     // sample standard deviation (n - 1); 0 for n = 1
  double half_width = 0.0;  // t_{(1+level)/2, n-1} std_dev / sqrt(n); +inf for n = 1
  double lower = 0.0;
  double upper = 0.0;
};

// Mean and two-sided `level` t-interval of `values` (the runs). Small-n
// correct (Student t, not the normal 1.96); n = 1 gives an infinite
// half-width. InvalidArgument for no values, a non-finite value or level
// outside (0, 1).
absl::StatusOr<ConfidenceInterval> MeanConfidenceInterval(ConstVectorRef values,
                                                          double level = 0.95);

struct CurveSummary {
  int32_t num_runs = 0;
  Vector mean;        // per point
  Vector half_width;  // per point
  Vector lower;
  Vector upper;
};

// Pointwise MeanConfidenceInterval over runs: runs[r](i) = value of run r at
// curve point i; all runs must have the same length >= 1. InvalidArgument
// otherwise (or non-finite values).
absl::StatusOr<CurveSummary> AggregateCurves(const std::vector<Vector>& runs,
                                             double level = 0.95);

// Normalised return (J - J_ref0) / (J_expert - J_ref0): 0 at the reference
// (e.g. the initial / uniform policy's exact return), 1 at the expert's.
// InvalidArgument if J_expert == J_ref0 (or either is not finite).
absl::StatusOr<Vector> NormalisedReturn(ConstVectorRef returns, double j_ref0, double j_expert);

struct LearningSpeed {
  // The first curve iteration whose normalised return is >= fraction;
  // nullopt ("not reached") if none is.
  std::optional<int32_t> iteration;
  double final_normalised = 0.0;  // normalised return of the last point
  double best_normalised = 0.0;   // max over the curve
};

// Learning speed (thesis 5.1: "the number of iterations of the forward RL
// algorithm needed for converging"), made concrete: the first iteration at
// which the normalised return reaches `fraction` (e.g. 0.9 of the way from
// J_ref0 to J_expert). `iterations[i]` is the iteration of curve point i
// (strictly increasing, same length as `returns`, >= 1 point).
// InvalidArgument on mismatched/unsorted input or bad normalisation.
absl::StatusOr<LearningSpeed> MeasureLearningSpeed(const std::vector<int32_t>& iterations,
                                                   ConstVectorRef returns, double j_ref0,
                                                   double j_expert, double fraction = 0.9);

}  // namespace crirl::eval

#endif  // CRIRL_CORE_EVAL_METRICS_H_
