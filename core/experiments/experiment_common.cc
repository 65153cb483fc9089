#include "core/experiments/experiment_common.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_format.h"
#include "core/base/status_macros.h"
#include "core/eval/metrics.h"

namespace crirl::eval::internal {

absl::Status Positive(std::initializer_list<CountOption> options) {
  for (const CountOption& o : options) {
    if (o.value < 1) {
      return absl::InvalidArgumentError(absl::StrCat(o.name, ": must be >= 1, got ", o.value));
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<Lqg1D> MakeLqg1D() {
  Lqg1D lqg1d{lqg::Spec1D(), Matrix(), 0.0};
  CRIRL_ASSIGN_OR_RETURN(lqg1d.K, lqg::OptimalGain(lqg1d.spec));
  lqg1d.kstar = lqg1d.K(0, 0);
  return lqg1d;
}

absl::StatusOr<ContinuousDataset> Lqg1D::SampleExpert(double sigma2, int32_t num_episodes,
                                                      uint64_t seed) const {
  lqg::SamplingOptions so;
  so.num_episodes = num_episodes;
  so.seed = seed;
  return lqg::SampleEpisodes(spec, K, Matrix::Constant(1, 1, sigma2), so);
}

absl::Status CheckMethods(const std::vector<Method>& methods, const std::vector<Method>& allowed,
                          const char* name) {
  if (methods.empty()) return absl::InvalidArgumentError(absl::StrCat(name, ": empty"));
  for (size_t i = 0; i < methods.size(); ++i) {
    if (std::find(allowed.begin(), allowed.end(), methods[i]) == allowed.end()) {
      return absl::InvalidArgumentError(
          absl::StrCat(name, ": ", MethodName(methods[i]), " is not a method of this experiment"));
    }
    if (std::find(methods.begin(), methods.begin() + static_cast<std::ptrdiff_t>(i),
                  methods[i]) != methods.begin() + static_cast<std::ptrdiff_t>(i)) {
      return absl::InvalidArgumentError(
          absl::StrCat(name, ": ", MethodName(methods[i]), " is listed twice"));
    }
  }
  return absl::OkStatus();
}

std::string EpsTag(double eps) { return absl::StrFormat("%g", eps); }

// Dots are fine in file names.
std::string FigId(const char* stem, const char* var, double v) {
  return absl::StrCat(stem, "_", var, EpsTag(v));
}

Series SeriesFrom(const std::string& label, const EvaluationResult& r, const std::string& metric) {
  Series s;
  s.label = label;
  const MetricCurves* m = r.Find(metric);
  for (int32_t it : r.iterations) s.x.push_back(it);
  if (m == nullptr) return s;
  for (Eigen::Index i = 0; i < m->summary.mean.size(); ++i) {
    s.mean.push_back(m->summary.mean(i));
    s.lower.push_back(m->summary.lower(i));
    s.upper.push_back(m->summary.upper(i));
  }
  return s;
}

Series Flat(Series s, const std::vector<double>& x) {
  if (s.mean.size() != 1) return s;
  const double m = s.mean[0], lo = s.lower[0], hi = s.upper[0];
  s.x = x;
  s.mean.assign(x.size(), m);
  s.lower.assign(x.size(), lo);
  s.upper.assign(x.size(), hi);
  return s;
}

Series Reference(const std::string& label, const std::vector<double>& x, double value) {
  const std::vector<double> line(x.size(), value);
  return Series{label, x, line, line, line, true};
}

double MeanSpeed(const EvaluationResult& r, double never) {
  if (r.speed.empty()) return never;
  double sum = 0.0;
  for (const LearningSpeed& s : r.speed) sum += s.iteration ? *s.iteration : never;
  return sum / static_cast<double>(r.speed.size());
}

double MeanAt(const EvaluationResult& r, const std::string& metric, int32_t iteration) {
  const MetricCurves* m = r.Find(metric);
  if (m == nullptr || m->summary.mean.size() == 0) return NAN;
  if (r.iterations.size() == 1) return m->summary.mean(0);
  for (size_t i = 0; i < r.iterations.size(); ++i) {
    if (r.iterations[i] == iteration) return m->summary.mean(static_cast<Eigen::Index>(i));
  }
  return NAN;
}

std::string Fmt(double v) { return absl::StrFormat("%.4g", v); }
std::string PlusMinus(double m, double s) { return absl::StrFormat("%.4g ± %.4g", m, s); }

void MeanStd(const std::vector<double>& v, double* mean, double* sd) {
  double m = 0.0;
  for (double x : v) m += x;
  m /= static_cast<double>(std::max<size_t>(1, v.size()));
  double s = 0.0;
  for (double x : v) s += (x - m) * (x - m);
  *mean = m;
  *sd = v.size() > 1 ? std::sqrt(s / static_cast<double>(v.size() - 1)) : 0.0;
}

absl::StatusOr<EvaluationResult> MergeRuns(std::vector<EvaluationResult> parts) {
  if (parts.empty()) return absl::InvalidArgumentError("parts: empty");
  EvaluationResult out = std::move(parts[0]);
  for (size_t p = 1; p < parts.size(); ++p) {
    EvaluationResult& q = parts[p];
    if (q.iterations != out.iterations || q.metrics.size() != out.metrics.size()) {
      return absl::InvalidArgumentError("parts: iteration axes or metrics differ");
    }
    for (size_t m = 0; m < out.metrics.size(); ++m) {
      if (q.metrics[m].name != out.metrics[m].name) {
        return absl::InvalidArgumentError("parts: metric names differ");
      }
      for (Vector& run : q.metrics[m].runs) out.metrics[m].runs.push_back(std::move(run));
    }
    out.seeds.insert(out.seeds.end(), q.seeds.begin(), q.seeds.end());
    out.speed.insert(out.speed.end(), q.speed.begin(), q.speed.end());
  }
  if (parts.size() == 1) return out;
  for (MetricCurves& m : out.metrics) {
    CRIRL_ASSIGN_OR_RETURN(m.summary, AggregateCurves(m.runs));
  }
  return out;
}

}  // namespace crirl::eval::internal
