#include "core/formats/svg_heatmap.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_replace.h"
#include "core/formats/svg_plot.h"

namespace crirl::formats {
namespace {

std::string Escape(const std::string& s) {
  return absl::StrReplaceAll(s, {{"&", "&amp;"}, {"<", "&lt;"}, {">", "&gt;"}, {"\"", "&quot;"}});
}

std::string Hex(const std::array<int, 3>& rgb) {
  return absl::StrFormat("#%02x%02x%02x", rgb[0], rgb[1], rgb[2]);
}

std::string Colour(double t) { return Hex(HeatmapRgb(t)); }

// Glyphs drawn on a cell: white on the dark half of the scale, near-black
// on the light half, so arrows stay visible on yellow cells and in
// grayscale prints.
std::string Contrast(double t) {
  return RelativeLuminance(HeatmapRgb(t)) > 0.3 ? "#1a1a1a" : "white";
}

// Three parallel lines across a cell: `forward` bottom-left to top-right
// (the `hatched` cells), otherwise top-left to bottom-right (`unvisited`).
std::string HatchPath(double x, double y, double cw, double ch, bool forward) {
  if (forward) {
    return absl::StrFormat("M%.2f %.2fL%.2f %.2fM%.2f %.2fL%.2f %.2fM%.2f %.2fL%.2f %.2f", x,
                           y + 0.5 * ch, x + 0.5 * cw, y, x, y + ch, x + cw, y, x + 0.5 * cw,
                           y + ch, x + cw, y + 0.5 * ch);
  }
  return absl::StrFormat("M%.2f %.2fL%.2f %.2fM%.2f %.2fL%.2f %.2fM%.2f %.2fL%.2f %.2f", x, y,
                         x + cw, y + ch, x + 0.5 * cw, y, x + cw, y + 0.5 * ch, x, y + 0.5 * ch,
                         x + 0.5 * cw, y + ch);
}

constexpr const char* kUnvisitedFill = "#f7f7f7";

std::string UnvisitedHatch(const std::string& d) {
  return absl::StrFormat(
      "<path d=\"%s\" stroke=\"#6e6e6e\" stroke-width=\"0.9\" fill=\"none\"/>\n", d);
}

std::string FlaggedHatch(const std::string& d) {
  return absl::StrFormat("<path d=\"%s\" stroke=\"black\" stroke-width=\"1\" "
                         "stroke-opacity=\"0.6\" fill=\"none\"/>\n",
                         d);
}

bool Flag(const std::vector<bool>& flags, size_t i) { return !flags.empty() && flags[i]; }

}  // namespace

std::array<int, 3> HeatmapRgb(double t) {
  // matplotlib's viridis at t = 0, 1/8, ..., 1.
  static const double kStops[][3] = {{68, 1, 84},    {71, 45, 123},  {59, 82, 139},
                                     {44, 114, 142}, {33, 145, 140}, {40, 174, 128},
                                     {94, 201, 98},  {173, 220, 48}, {253, 231, 37}};
  constexpr int kLast = 8;
  t = std::clamp(std::isfinite(t) ? t : 0.0, 0.0, 1.0) * kLast;
  const int i = std::min(kLast - 1, static_cast<int>(t));
  const double f = t - i;
  std::array<int, 3> rgb;
  for (int c = 0; c < 3; ++c) {
    rgb[c] = static_cast<int>(std::lround(kStops[i][c] + f * (kStops[i + 1][c] - kStops[i][c])));
  }
  return rgb;
}

double RelativeLuminance(const std::array<int, 3>& rgb) {
  auto linear = [](int v) {
    const double c = v / 255.0;
    return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4);
  };
  return 0.2126 * linear(rgb[0]) + 0.7152 * linear(rgb[1]) + 0.0722 * linear(rgb[2]);
}

absl::Status HeatmapOptions::Validate() const {
  if (panel_size < 40) return absl::InvalidArgumentError("panel_size: must be >= 40");
  if (columns < 1) return absl::InvalidArgumentError("columns: must be >= 1");
  if (!std::isfinite(value_min) || !std::isfinite(value_max)) {
    return absl::InvalidArgumentError("value_min/value_max: must be finite");
  }
  return absl::OkStatus();
}

absl::StatusOr<std::string> RenderSvgHeatmaps(const std::vector<HeatmapPanel>& panels,
                                              const HeatmapOptions& options) {
  if (absl::Status st = options.Validate(); !st.ok()) return st;
  if (panels.empty()) return absl::InvalidArgumentError("panels: none");
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  bool any_hatched = false, any_unvisited = false, any_walls = false;
  for (size_t p = 0; p < panels.size(); ++p) {
    const HeatmapPanel& panel = panels[p];
    const std::string name = absl::StrCat("panels[", p, "] (", panel.title, ")");
    if (panel.rows < 1 || panel.cols < 1 ||
        panel.values.size() != static_cast<size_t>(panel.rows) * panel.cols) {
      return absl::InvalidArgumentError(absl::StrCat(name, ": ", panel.values.size(), " values for ", panel.rows,
                                                     " x ", panel.cols, " cells"));
    }
    if (!panel.glyphs.empty() && panel.glyphs.size() != panel.values.size()) {
      return absl::InvalidArgumentError(absl::StrCat(name, ": ", panel.glyphs.size(), " glyphs for ",
                                                     panel.values.size(), " cells"));
    }
    if (!panel.hatched.empty() && panel.hatched.size() != panel.values.size()) {
      return absl::InvalidArgumentError(absl::StrCat(name, ": ", panel.hatched.size(),
                                                     " hatch flags for ", panel.values.size(), " cells"));
    }
    if (!panel.unvisited.empty() && panel.unvisited.size() != panel.values.size()) {
      return absl::InvalidArgumentError(absl::StrCat(name, ": ", panel.unvisited.size(),
                                                     " unvisited flags for ", panel.values.size(),
                                                     " cells"));
    }
    if (!panel.corner_labels.empty() && panel.corner_labels.size() != panel.values.size()) {
      return absl::InvalidArgumentError(absl::StrCat(name, ": ", panel.corner_labels.size(),
                                                     " corner labels for ", panel.values.size(),
                                                     " cells"));
    }
    if (!panel.texts.empty() && panel.texts.size() != panel.values.size()) {
      return absl::InvalidArgumentError(absl::StrCat(name, ": texts size differs from the cells"));
    }
    if (panel.points_x.size() != panel.points_y.size()) {
      return absl::InvalidArgumentError(absl::StrCat(name, ": points_x and points_y differ in size"));
    }
    if (!panel.points_x.empty() && !(panel.x_min < panel.x_max && panel.y_min < panel.y_max)) {
      return absl::InvalidArgumentError(absl::StrCat(name, ": points need an extent (x_min < x_max, y_min < y_max)"));
    }
    for (const GridLine& w : panel.walls) {
      if (!std::isfinite(w.x0 + w.y0 + w.x1 + w.y1)) {
        return absl::InvalidArgumentError(absl::StrCat(name, ": a wall has a non-finite end"));
      }
    }
    any_walls = any_walls || !panel.walls.empty();
    for (size_t i = 0; i < panel.values.size(); ++i) {
      any_hatched = any_hatched || Flag(panel.hatched, i);
      if (Flag(panel.unvisited, i)) {
        any_unvisited = true;
        continue;  // no data: not on the scale
      }
      const double v = panel.values[i];
      if (std::isfinite(v)) {
        lo = std::min(lo, v);
        hi = std::max(hi, v);
      }
    }
  }
  if (options.value_min < options.value_max) {
    lo = options.value_min;
    hi = options.value_max;
  } else if (!(lo <= hi)) {
    return absl::InvalidArgumentError("panels: no finite value");
  }
  // A constant field (up to round-off) is drawn mid-scale.
  const bool flat = !(hi - lo > 1e-9 * std::max(std::abs(lo), std::abs(hi)));
  const double span = flat ? 1.0 : hi - lo;
  auto scale = [&](double v) { return flat ? 0.5 : (v - lo) / span; };

  const int size = options.panel_size;
  const int title_h = options.title.empty() ? 10 : 34;
  const int panel_title_h = 20, margin = 58, bar_w = 100;
  const int ncols = std::min<int>(options.columns, static_cast<int>(panels.size()));
  const int nrows = static_cast<int>((panels.size() + ncols - 1) / ncols);
  // Room under a panel for its ticks and axis label, when any has them.
  bool axes = false;
  for (const HeatmapPanel& panel : panels) {
    axes = axes || (panel.x_min < panel.x_max && panel.y_min < panel.y_max) ||
           !panel.x_label.empty() || !panel.y_label.empty();
  }
  const int cell_w = size + margin, cell_h = size + panel_title_h + (axes ? margin : 18);
  const int width = ncols * cell_w + margin + bar_w;
  // Legend entries: (swatch kind, text).
  enum class Swatch { kHatched, kUnvisited, kWall };
  std::vector<std::pair<Swatch, std::string>> legend;
  if (any_unvisited && !options.unvisited_label.empty()) legend.push_back({Swatch::kUnvisited, options.unvisited_label});
  if (any_hatched && !options.hatched_label.empty()) legend.push_back({Swatch::kHatched, options.hatched_label});
  if (any_walls && !options.walls_label.empty()) legend.push_back({Swatch::kWall, options.walls_label});
  const int legend_h = legend.empty() ? 0 : 26;
  const int height = title_h + nrows * cell_h + 10 + legend_h;

  std::string svg = absl::StrFormat(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"%d\" height=\"%d\" viewBox=\"0 0 %d %d\" "
      "font-family=\"sans-serif\">\n<rect width=\"100%%\" height=\"100%%\" fill=\"white\"/>\n",
      width, height, width, height);
  if (!options.title.empty()) {
    absl::StrAppend(&svg, absl::StrFormat("<text x=\"%d\" y=\"22\" text-anchor=\"middle\" font-size=\"15\">%s</text>\n",
                                          width / 2, Escape(options.title)));
  }
  for (size_t p = 0; p < panels.size(); ++p) {
    const HeatmapPanel& panel = panels[p];
    const int x0 = margin + static_cast<int>(p % ncols) * cell_w;
    const int y0 = title_h + static_cast<int>(p / ncols) * cell_h + panel_title_h;
    const double cw = static_cast<double>(size) / panel.cols, ch = static_cast<double>(size) / panel.rows;
    absl::StrAppend(&svg, absl::StrFormat("<text x=\"%d\" y=\"%d\" text-anchor=\"middle\" font-size=\"11\">%s</text>\n",
                                          x0 + size / 2, y0 - 6, Escape(panel.title)));
    for (int r = 0; r < panel.rows; ++r) {
      for (int c = 0; c < panel.cols; ++c) {
        const size_t i = static_cast<size_t>(r) * panel.cols + c;
        const double v = panel.values[i];
        const double x = x0 + c * cw, y = y0 + r * ch;
        const bool unvisited = Flag(panel.unvisited, i);
        const std::string fill = unvisited          ? std::string(kUnvisitedFill)
                                 : std::isfinite(v) ? Colour(scale(v))
                                                    : std::string("#dddddd");
        absl::StrAppend(&svg, absl::StrFormat("<rect x=\"%.2f\" y=\"%.2f\" width=\"%.2f\" height=\"%.2f\" fill=\"%s\"/>\n",
                                              x, y, cw + 0.02, ch + 0.02, fill));
        if (unvisited) absl::StrAppend(&svg, UnvisitedHatch(HatchPath(x, y, cw, ch, false)));
        if (Flag(panel.hatched, i)) absl::StrAppend(&svg, FlaggedHatch(HatchPath(x, y, cw, ch, true)));
        if (!panel.corner_labels.empty() && !panel.corner_labels[i].empty()) {
          // A white halo under black text: readable on every colour.
          absl::StrAppend(&svg, absl::StrFormat(
              "<text x=\"%.2f\" y=\"%.2f\" font-size=\"%.1f\" font-weight=\"bold\" fill=\"black\" "
              "stroke=\"white\" stroke-width=\"2.2\" paint-order=\"stroke\">%s</text>\n",
              x + 0.07 * cw, y + 0.36 * ch, 0.34 * std::min(cw, ch), Escape(panel.corner_labels[i])));
        }
        if (unvisited || panel.glyphs.empty() || panel.glyphs[i] == CellGlyph::kNone) continue;
        const std::string ink = std::isfinite(v) ? Contrast(scale(v)) : std::string("#1a1a1a");
        // Off-centre towards the bottom right under a corner label.
        const double shift =
            !panel.corner_labels.empty() && !panel.corner_labels[i].empty() ? 0.1 : 0.0;
        const double cx = x + (0.5 + shift) * cw, cy = y + (0.5 + shift) * ch,
                     len = 0.32 * std::min(cw, ch);
        double dx = 0, dy = 0;
        switch (panel.glyphs[i]) {
          case CellGlyph::kUp: dy = -len; break;
          case CellGlyph::kDown: dy = len; break;
          case CellGlyph::kLeft: dx = -len; break;
          case CellGlyph::kRight: dx = len; break;
          case CellGlyph::kText:
            absl::StrAppend(&svg, absl::StrFormat("<text x=\"%.2f\" y=\"%.2f\" text-anchor=\"middle\" dominant-baseline=\"central\" "
                                                  "font-size=\"%.1f\" font-weight=\"bold\" fill=\"%s\">%s</text>\n",
                                                  cx, cy, 0.5 * std::min(cw, ch), ink,
                                                  Escape(panel.texts.empty() ? "" : panel.texts[i])));
            continue;
          default: continue;
        }
        // Shaft and head of an arrow through the cell centre.
        const double hx = cx + dx, hy = cy + dy, tx = cx - dx, ty = cy - dy;
        const double ux = dx / len, uy = dy / len, head = 0.45 * len;
        absl::StrAppend(&svg, absl::StrFormat(
            "<path d=\"M%.2f %.2fL%.2f %.2fM%.2f %.2fL%.2f %.2fL%.2f %.2f\" stroke=\"%s\" stroke-width=\"1.6\" "
            "fill=\"none\" stroke-linecap=\"round\"/>\n",
            tx, ty, hx, hy, hx - head * ux - head * uy, hy - head * uy + head * ux, hx, hy,
            hx - head * ux + head * uy, hy - head * uy - head * ux, ink));
      }
    }
    for (const GridLine& w : panel.walls) {
      absl::StrAppend(&svg, absl::StrFormat(
          "<path d=\"M%.2f %.2fL%.2f %.2f\" stroke=\"black\" stroke-width=\"3.5\" stroke-linecap=\"square\"/>\n",
          x0 + w.x0 * cw, y0 + w.y0 * ch, x0 + w.x1 * cw, y0 + w.y1 * ch));
    }
    absl::StrAppend(&svg, absl::StrFormat("<rect x=\"%d\" y=\"%d\" width=\"%d\" height=\"%d\" fill=\"none\" stroke=\"black\"%s/>\n",
                                          x0, y0, size, size, panel.walls.empty() ? "" : " stroke-width=\"2\""));
    const bool extent = panel.x_min < panel.x_max && panel.y_min < panel.y_max;
    if (extent) {
      // Small translucent markers: the surface shows through dense samples.
      for (size_t k = 0; k < panel.points_x.size(); ++k) {
        const double px = x0 + (panel.points_x[k] - panel.x_min) / (panel.x_max - panel.x_min) * size;
        const double py = y0 + size - (panel.points_y[k] - panel.y_min) / (panel.y_max - panel.y_min) * size;
        if (px < x0 || px > x0 + size || py < y0 || py > y0 + size) continue;
        absl::StrAppend(&svg, absl::StrFormat(
            "<circle cx=\"%.2f\" cy=\"%.2f\" r=\"1.5\" fill=\"white\" fill-opacity=\"0.45\" "
            "stroke=\"black\" stroke-opacity=\"0.5\" stroke-width=\"0.4\"/>\n", px, py));
      }
      const std::vector<double> xt = AxisTicks(panel.x_min, panel.x_max);
      const std::vector<double> yt = AxisTicks(panel.y_min, panel.y_max);
      const double xs = xt.size() > 1 ? xt[1] - xt[0] : 0, ys = yt.size() > 1 ? yt[1] - yt[0] : 0;
      for (double t : xt) {
        const double tx = x0 + (t - panel.x_min) / (panel.x_max - panel.x_min) * size;
        absl::StrAppend(&svg, absl::StrFormat(
            "<path d=\"M%.2f %dL%.2f %d\" stroke=\"black\"/><text x=\"%.2f\" y=\"%d\" font-size=\"10\" "
            "text-anchor=\"middle\">%s</text>\n",
            tx, y0 + size, tx, y0 + size + 4, tx, y0 + size + 15, TickText(t, xs)));
      }
      for (double t : yt) {
        const double ty = y0 + size - (t - panel.y_min) / (panel.y_max - panel.y_min) * size;
        absl::StrAppend(&svg, absl::StrFormat(
            "<path d=\"M%d %.2fL%d %.2f\" stroke=\"black\"/><text x=\"%d\" y=\"%.2f\" font-size=\"10\" "
            "text-anchor=\"end\" dominant-baseline=\"central\">%s</text>\n",
            x0 - 4, ty, x0, ty, x0 - 6, ty, TickText(t, ys)));
      }
    }
    if (!panel.x_label.empty()) {
      absl::StrAppend(&svg, absl::StrFormat("<text x=\"%d\" y=\"%d\" text-anchor=\"middle\" font-size=\"11\">%s</text>\n",
                                            x0 + size / 2, y0 + size + 30, Escape(panel.x_label)));
    }
    if (!panel.y_label.empty()) {
      absl::StrAppend(&svg, absl::StrFormat(
          "<text x=\"%d\" y=\"%d\" text-anchor=\"middle\" font-size=\"11\" transform=\"rotate(-90 %d %d)\">%s</text>\n",
          x0 - 44, y0 + size / 2, x0 - 44, y0 + size / 2, Escape(panel.y_label)));
    }
  }
  // Colour bar with round ticks.
  const int bx = width - bar_w + 10, by = title_h + panel_title_h, bh = std::max(size, 120);
  for (int k = 0; k < 50; ++k) {
    // crispEdges: no anti-aliased seams between the bar's steps.
    absl::StrAppend(&svg, absl::StrFormat("<rect x=\"%d\" y=\"%.2f\" width=\"16\" height=\"%.2f\" fill=\"%s\" shape-rendering=\"crispEdges\"/>\n", bx,
                                          by + bh * (49 - k) / 50.0, bh / 50.0 + 0.05, Colour(k / 49.0)));
  }
  absl::StrAppend(&svg, absl::StrFormat(
      "<rect x=\"%d\" y=\"%d\" width=\"16\" height=\"%d\" fill=\"none\" stroke=\"black\"/>\n", bx, by, bh));
  const std::vector<double> bar_ticks = flat ? std::vector<double>{lo} : AxisTicks(lo, hi);
  const double bar_step = bar_ticks.size() > 1 ? bar_ticks[1] - bar_ticks[0] : 0;
  for (double t : bar_ticks) {
    const double ty = flat ? by + bh / 2.0 : by + bh - (t - lo) / span * bh;
    absl::StrAppend(&svg, absl::StrFormat(
        "<path d=\"M%d %.2fL%d %.2f\" stroke=\"black\"/><text x=\"%d\" y=\"%.2f\" font-size=\"10\" "
        "dominant-baseline=\"central\">%s</text>\n",
        bx + 16, ty, bx + 20, ty, bx + 22, ty, TickText(t, bar_step)));
  }
  absl::StrAppend(&svg, absl::StrFormat("<text x=\"%d\" y=\"%d\" font-size=\"10\">%s</text>\n", bx - 4,
                                        by + bh + 16, Escape(options.value_label)));
  // Legend row under the panels.
  double lx = margin;
  const double ly = height - legend_h + 4;
  for (const auto& [kind, text] : legend) {
    const double s = 14;
    switch (kind) {
      case Swatch::kUnvisited:
        absl::StrAppend(&svg, absl::StrFormat("<rect x=\"%.2f\" y=\"%.2f\" width=\"%.0f\" height=\"%.0f\" fill=\"%s\"/>\n",
                                              lx, ly, s, s, kUnvisitedFill),
                        UnvisitedHatch(HatchPath(lx, ly, s, s, false)));
        break;
      case Swatch::kHatched:
        absl::StrAppend(&svg, absl::StrFormat("<rect x=\"%.2f\" y=\"%.2f\" width=\"%.0f\" height=\"%.0f\" fill=\"%s\"/>\n",
                                              lx, ly, s, s, Colour(0.5)),
                        FlaggedHatch(HatchPath(lx, ly, s, s, true)));
        break;
      case Swatch::kWall:
        absl::StrAppend(&svg, absl::StrFormat(
            "<path d=\"M%.2f %.2fL%.2f %.2f\" stroke=\"black\" stroke-width=\"3.5\" stroke-linecap=\"square\"/>\n",
            lx + s / 2, ly, lx + s / 2, ly + s));
        break;
    }
    if (kind != Swatch::kWall) {
      absl::StrAppend(&svg, absl::StrFormat("<rect x=\"%.2f\" y=\"%.2f\" width=\"%.0f\" height=\"%.0f\" fill=\"none\" stroke=\"black\" stroke-width=\"0.5\"/>\n",
                                            lx, ly, s, s));
    }
    absl::StrAppend(&svg, absl::StrFormat("<text x=\"%.2f\" y=\"%.2f\" font-size=\"11\" dominant-baseline=\"central\">%s</text>\n",
                                          lx + s + 5, ly + s / 2, Escape(text)));
    lx += s + 5 + 6.2 * static_cast<double>(text.size()) + 22;
  }
  svg += "</svg>\n";
  return svg;
}

}  // namespace crirl::formats
