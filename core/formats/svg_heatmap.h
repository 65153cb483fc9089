// A small SVG heat-map writer (the companion of svg_plot.h's line
// plots): a grid of panels, each a rows x cols matrix of cells coloured on
// one shared scale (viridis-like ramp, colour bar at the right), optional
// per-cell glyphs (arrows, letters) and optional scatter points drawn over
// the panel in data coordinates. Deterministic output (same input, same
// bytes), no dependency beyond the standard library and abseil.
#ifndef CRIRL_CORE_FORMATS_SVG_HEATMAP_H_
#define CRIRL_CORE_FORMATS_SVG_HEATMAP_H_

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace crirl::formats {

// What is drawn on a cell: nothing, an arrow, or a short text (e.g. "P").
enum class CellGlyph { kNone, kUp, kDown, kLeft, kRight, kText };

struct HeatmapPanel {
  std::string title;
  int rows = 0, cols = 0;
  // Row-major, rows * cols; row 0 is drawn at the top. NaN = blank cell.
  std::vector<double> values;
  // Empty, or rows * cols glyphs; `texts` (same size) for kText.
  std::vector<CellGlyph> glyphs;
  std::vector<std::string> texts;
  // Empty, or rows * cols flags: a set cell is hatched (diagonal black
  // lines over its colour), e.g. a state whose greedy action the bootstrap
  // intervals do not settle (`crirl plot taxi --result`, issue 25).
  std::vector<bool> hatched;
  // Data extent for scatter points and axis labels: x over the columns
  // (left to right), y over the rows (bottom to top). Used only when
  // x_min < x_max and y_min < y_max.
  double x_min = 0, x_max = 0, y_min = 0, y_max = 0;
  std::vector<double> points_x, points_y;
  std::string x_label, y_label;
};

struct HeatmapOptions {
  std::string title;
  std::string value_label;  // colour-bar caption
  int panel_size = 160;     // pixels per panel side
  int columns = 4;          // panels per row of the figure
  absl::Status Validate() const;
};

// InvalidArgument naming the panel ("panels[3] (passenger B): 24 values for
// 5 x 5 cells") for inconsistent sizes, no finite value at all, or points
// without an extent.
absl::StatusOr<std::string> RenderSvgHeatmaps(const std::vector<HeatmapPanel>& panels,
                                              const HeatmapOptions& options);
absl::Status WriteSvgHeatmaps(const std::vector<HeatmapPanel>& panels, const HeatmapOptions& options,
                              const std::string& path);

}  // namespace crirl::formats

#endif  // CRIRL_CORE_FORMATS_SVG_HEATMAP_H_
