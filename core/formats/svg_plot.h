// A small SVG line-plot writer for the experiment figures: one or more
// series (x, mean, lower, upper), each drawn as a line with a translucent
// 95%-interval band, horizontal reference lines (e.g. the expert's return),
// linear axes with "nice" ticks, a title and a legend. Series differ by
// colour and also by dash pattern and marker shape, so a grayscale print
// still tells them apart. No dependencies beyond the standard library;
// deterministic output (same input, same bytes).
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
  // A reference-like series (e.g. a rank cut): dashed "6,4", no style
  // markers of its own.
  bool dashed = false;
};

// A horizontal line at y = value across the plot, named in the legend.
struct PlotReference {
  std::string label;
  double value = 0;
};

struct PlotOptions {
  std::string title, x_label, y_label;
  int width = 720, height = 440;
  // Draw markers at the points (for few-point series, e.g. sensitivity
  // plots); among several series, one longer than 12 points gets its 8
  // style markers instead.
  bool markers = false;
  // Drawn dark grey with their own dash patterns (dotted first); the y
  // range includes them. Finite values only.
  std::vector<PlotReference> references;
  absl::Status Validate() const;  // width, height >= 100
};

// "Nice" tick values covering [lo, hi] (about `target` of them, steps 1, 2,
// 5 x 10^k). lo == hi gives ticks around the value. Precondition: finite.
std::vector<double> NiceTicks(double lo, double hi, int target = 6);

// Axis ticks inside [lo, hi] (both ends included, up to round-off): steps
// of 1, 2, 2.5 or 5 x 10^k, 4 to 8 ticks, as close to 6 as the steps allow
// (2.5 loses ties). {lo} when lo >= hi, either is not finite, or the span
// is below 1e-7 of their magnitude.
std::vector<double> AxisTicks(double lo, double hi);

// A tick's text: "0" for zero; else fixed-point with the fewest decimals
// that show `step` (0.25 -> "-0.75", 500 -> "1500"), scientific with the
// digits the step needs beyond 1e6 or under 1e-4; step <= 0: %.4g.
std::string TickText(double value, double step = 0);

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
