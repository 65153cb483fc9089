// A small SVG heat-map writer (the companion of svg_plot.h's line
// plots): a grid of panels, each a rows x cols matrix of cells coloured on
// one shared scale (viridis, whose luminance rises monotonically so a
// grayscale print keeps the order; colour bar with round ticks at the
// right), optional per-cell glyphs (arrows, letters), corner labels and
// walls, two kinds of hatching (unvisited cells, flagged cells) with a
// legend, and optional translucent scatter points drawn over the panel in
// data coordinates with round-number axis ticks. Deterministic output
// (same input, same bytes), no dependency beyond the standard library and
// abseil.
#ifndef CRIRL_CORE_FORMATS_SVG_HEATMAP_H_
#define CRIRL_CORE_FORMATS_SVG_HEATMAP_H_

#include <array>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace crirl::formats {

// The colour scale at t in [0, 1] (clamped) as 0-255 RGB: viridis (nine
// key colours, linearly interpolated), dark purple at 0 to yellow at 1.
std::array<int, 3> HeatmapRgb(double t);

// Relative luminance (WCAG / sRGB) of a 0-255 RGB colour, in [0, 1].
double RelativeLuminance(const std::array<int, 3>& rgb);

// A line along cell edges in grid units: x over columns, y over rows,
// (0, 0) the panel's top-left corner, (cols, rows) its bottom-right one.
struct GridLine {
  double x0 = 0, y0 = 0, x1 = 0, y1 = 0;
};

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
  // Empty, or rows * cols flags: a set cell has no data (e.g. a Taxi state
  // no demonstration visits). It is drawn light grey with back-diagonal
  // hatching (top-left to bottom-right, the other way from `hatched`), no
  // glyph, and its value is left out of the colour scale.
  std::vector<bool> unvisited;
  // Empty, or rows * cols short labels drawn in the cells' top-left
  // corners (e.g. Taxi's R/G/Y/B landmarks).
  std::vector<std::string> corner_labels;
  // Thick lines drawn over the cells (e.g. Taxi's walls).
  std::vector<GridLine> walls;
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
  // The colour scale's range. Unset (value_min >= value_max): the range of
  // the finite values of the cells that are not `unvisited`. Values outside
  // are drawn with the nearer end's colour.
  double value_min = 0, value_max = 0;
  // Legend entries (a row under the panels), each drawn only when some
  // panel uses it: `hatched` cells, `unvisited` cells, walls.
  std::string hatched_label, unvisited_label = "unvisited: no data, not on the colour scale",
                             walls_label = "wall";
  absl::Status Validate() const;
};

// InvalidArgument naming the panel ("panels[3] (passenger B): 24 values for
// 5 x 5 cells") for inconsistent sizes, no finite value outside the
// unvisited cells (when the options give no range), or points without an
// extent. Panels with an extent get 4-8 round ticks per axis (AxisTicks,
// svg_plot.h).
absl::StatusOr<std::string> RenderSvgHeatmaps(const std::vector<HeatmapPanel>& panels,
                                              const HeatmapOptions& options);

}  // namespace crirl::formats

#endif  // CRIRL_CORE_FORMATS_SVG_HEATMAP_H_
