// Helpers shared by the chapter-5 experiment drivers (taxi_experiment.cc,
// lqg_experiment.cc, car_experiment.cc): option checks, figure ids, series
// from evaluator curves, table formatting, run merging. Internal to
// core/experiments; the public API is experiments.h.
#ifndef CRIRL_CORE_EXPERIMENTS_EXPERIMENT_COMMON_H_
#define CRIRL_CORE_EXPERIMENTS_EXPERIMENT_COMMON_H_

#include <cstdint>
#include <initializer_list>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "core/continuous/continuous_dataset.h"
#include "core/envs/lqg.h"
#include "core/eval/evaluate.h"
#include "core/experiments/experiments.h"

namespace crirl::eval::internal {

// An option that must be >= 1 (a count), by name.
struct CountOption {
  const char* name;
  int32_t value;
};
// InvalidArgument naming the first of `options` below 1.
absl::Status Positive(std::initializer_list<CountOption> options);

// InvalidArgument naming `name` unless every value is > 0.
template <typename T>
absl::Status AllPositive(const std::vector<T>& v, const char* name) {
  for (T x : v) {
    if (!(x > 0)) return absl::InvalidArgumentError(absl::StrCat(name, ": values must be > 0"));
  }
  return absl::OkStatus();
}

// InvalidArgument naming `name` if `methods` is empty, repeats a method or
// holds one outside `allowed`.
absl::Status CheckMethods(const std::vector<Method>& methods, const std::vector<Method>& allowed,
                          const char* name);

std::string EpsTag(double eps);                           // "%g"
std::string FigId(const char* stem, const char* var, double v);  // "fig5_3_eps0.1"

// The mean and 95% interval of `metric` of r over its iterations.
Series SeriesFrom(const std::string& label, const EvaluationResult& r, const std::string& metric);
// A one-point series (a policy producer) stretched flat over `x`.
Series Flat(Series s, const std::vector<double>& x);
// A dashed reference line: `value` at every point of `x`, no interval
// (e.g. the expert's return, the optimal gain k*).
Series Reference(const std::string& label, const std::vector<double>& x, double value);
// Mean over runs of the first iteration reaching the speed fraction (runs
// that never reach it count as `never`).
double MeanSpeed(const EvaluationResult& r, double never);
// The value of the run-mean curve of `metric` at `iteration` (the last
// point for a one-point result; NaN if the iteration was not recorded).
double MeanAt(const EvaluationResult& r, const std::string& metric, int32_t iteration);

std::string Fmt(double v);                       // "%.4g"
std::string PlusMinus(double m, double s);       // "m ± s"
void MeanStd(const std::vector<double>& v, double* mean, double* sd);

// The 1D LQG of thesis 5.3.1 (Table 5.1, lqg::Spec1D) and its optimal gain,
// shared by the LQG experiment and the value-estimate study.
struct Lqg1D {
  lqg::LqgSpec spec;
  Matrix K;          // the optimal gain, 1 x 1
  double kstar = 0;  // K(0, 0)

  // `num_episodes` episodes of the expert a ~ N(k* s, sigma2), seeded.
  absl::StatusOr<ContinuousDataset> SampleExpert(double sigma2, int32_t num_episodes,
                                                 uint64_t seed) const;
};
absl::StatusOr<Lqg1D> MakeLqg1D();

// The runs of several evaluations of one reward (e.g. one per expert data
// set) as one result: runs, seeds and speeds concatenated, summaries
// recomputed. InvalidArgument if the iteration axes or metric names differ.
absl::StatusOr<EvaluationResult> MergeRuns(std::vector<EvaluationResult> parts);

}  // namespace crirl::eval::internal

#endif  // CRIRL_CORE_EXPERIMENTS_EXPERIMENT_COMMON_H_
