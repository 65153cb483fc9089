// A small SVG line-plot writer for the experiment figures: one or more
// series (x, mean, lower, upper), each drawn as a line with a translucent
// 95%-interval band, linear axes with "nice" ticks, a title and a legend.
// No dependencies beyond the standard library; deterministic output (same
// input, same bytes).
#ifndef CRIRL_CORE_FORMATS_SVG_PLOT_H_
#define CRIRL_CORE_FORMATS_SVG_PLOT_H_

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace crirl::formats {

struct PlotSeries {
  std::string label;
  std::vector<double> x, mean;
  // Optional band; empty = no band. Same size as x otherwise.
  std::vector<double> lower, upper;
  bool dashed = false;
};

struct PlotOptions {
  std::string title, x_label, y_label;
  int width = 720, height = 440;
  // Draw markers at the points (for few-point series, e.g. sensitivity plots).
  bool markers = false;
  absl::Status Validate() const;  // width, height >= 100
};

// "Nice" tick values covering [lo, hi] (about `target` of them, steps 1, 2,
// 5 x 10^k). lo == hi gives ticks around the value. Precondition: finite.
std::vector<double> NiceTicks(double lo, double hi, int target = 6);

// The SVG document. InvalidArgument naming the series ("series[2] (CR-IRL):
// x has 5 values, mean 4") for mismatched sizes, non-finite values, or no
// point at all.
absl::StatusOr<std::string> RenderSvgPlot(const std::vector<PlotSeries>& series,
                                          const PlotOptions& options);

// RenderSvgPlot to a file: NotFound if it cannot be created, Internal if
// writing fails.
absl::Status WriteSvgPlot(const std::vector<PlotSeries>& series, const PlotOptions& options,
                          const std::string& path);

}  // namespace crirl::formats

#endif  // CRIRL_CORE_FORMATS_SVG_PLOT_H_
