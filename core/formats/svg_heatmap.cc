#include "core/formats/svg_heatmap.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_replace.h"

namespace crirl::formats {
namespace {

std::string Escape(const std::string& s) {
  return absl::StrReplaceAll(s, {{"&", "&amp;"}, {"<", "&lt;"}, {">", "&gt;"}, {"\"", "&quot;"}});
}

// A perceptually ordered ramp (viridis key colours), t in [0, 1].
std::string Colour(double t) {
  static const double kStops[][3] = {{68, 1, 84}, {59, 82, 139}, {33, 145, 140}, {94, 201, 98}, {253, 231, 37}};
  t = std::clamp(t, 0.0, 1.0) * 4.0;
  const int i = std::min(3, static_cast<int>(t));
  const double f = t - i;
  int rgb[3];
  for (int c = 0; c < 3; ++c) rgb[c] = static_cast<int>(std::lround(kStops[i][c] + f * (kStops[i + 1][c] - kStops[i][c])));
  return absl::StrFormat("#%02x%02x%02x", rgb[0], rgb[1], rgb[2]);
}

std::string Num(double v) { return absl::StrFormat("%.4g", v); }

}  // namespace

absl::Status HeatmapOptions::Validate() const {
  if (panel_size < 40) return absl::InvalidArgumentError("panel_size: must be >= 40");
  if (columns < 1) return absl::InvalidArgumentError("columns: must be >= 1");
  return absl::OkStatus();
}

absl::StatusOr<std::string> RenderSvgHeatmaps(const std::vector<HeatmapPanel>& panels,
                                              const HeatmapOptions& options) {
  if (absl::Status st = options.Validate(); !st.ok()) return st;
  if (panels.empty()) return absl::InvalidArgumentError("panels: none");
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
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
    if (!panel.texts.empty() && panel.texts.size() != panel.values.size()) {
      return absl::InvalidArgumentError(absl::StrCat(name, ": texts size differs from the cells"));
    }
    if (panel.points_x.size() != panel.points_y.size()) {
      return absl::InvalidArgumentError(absl::StrCat(name, ": points_x and points_y differ in size"));
    }
    if (!panel.points_x.empty() && !(panel.x_min < panel.x_max && panel.y_min < panel.y_max)) {
      return absl::InvalidArgumentError(absl::StrCat(name, ": points need an extent (x_min < x_max, y_min < y_max)"));
    }
    for (double v : panel.values) {
      if (std::isfinite(v)) {
        lo = std::min(lo, v);
        hi = std::max(hi, v);
      }
    }
  }
  if (!(lo <= hi)) return absl::InvalidArgumentError("panels: no finite value");
  const double span = hi > lo ? hi - lo : 1.0;

  const int size = options.panel_size;
  const int title_h = options.title.empty() ? 10 : 34;
  const int panel_title_h = 20, margin = 46, bar_w = 90;
  const int ncols = std::min<int>(options.columns, static_cast<int>(panels.size()));
  const int nrows = static_cast<int>((panels.size() + ncols - 1) / ncols);
  const int cell_w = size + margin, cell_h = size + panel_title_h + margin;
  const int width = ncols * cell_w + margin + bar_w;
  const int height = title_h + nrows * cell_h + 10;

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
        absl::StrAppend(&svg, absl::StrFormat("<rect x=\"%.2f\" y=\"%.2f\" width=\"%.2f\" height=\"%.2f\" fill=\"%s\"/>\n",
                                              x, y, cw + 0.02, ch + 0.02,
                                              std::isfinite(v) ? Colour((v - lo) / span) : std::string("#dddddd")));
        if (!panel.hatched.empty() && panel.hatched[i]) {
          // Three parallel diagonals (bottom-left to top-right).
          const std::string d = absl::StrFormat(
              "M%.2f %.2fL%.2f %.2fM%.2f %.2fL%.2f %.2fM%.2f %.2fL%.2f %.2f", x, y + 0.5 * ch,
              x + 0.5 * cw, y, x, y + ch, x + cw, y, x + 0.5 * cw, y + ch, x + cw, y + 0.5 * ch);
          absl::StrAppend(&svg, absl::StrFormat("<path d=\"%s\" stroke=\"black\" stroke-width=\"1\" "
                                                "stroke-opacity=\"0.6\" fill=\"none\"/>\n", d));
        }
        if (panel.glyphs.empty() || panel.glyphs[i] == CellGlyph::kNone) continue;
        const double cx = x + cw / 2, cy = y + ch / 2, len = 0.32 * std::min(cw, ch);
        double dx = 0, dy = 0;
        switch (panel.glyphs[i]) {
          case CellGlyph::kUp: dy = -len; break;
          case CellGlyph::kDown: dy = len; break;
          case CellGlyph::kLeft: dx = -len; break;
          case CellGlyph::kRight: dx = len; break;
          case CellGlyph::kText:
            absl::StrAppend(&svg, absl::StrFormat("<text x=\"%.2f\" y=\"%.2f\" text-anchor=\"middle\" dominant-baseline=\"central\" "
                                                  "font-size=\"%.1f\" font-weight=\"bold\" fill=\"white\" stroke=\"black\" "
                                                  "stroke-width=\"0.4\">%s</text>\n",
                                                  cx, cy, 0.5 * std::min(cw, ch), Escape(panel.texts.empty() ? "" : panel.texts[i])));
            continue;
          default: continue;
        }
        // Shaft and head of an arrow through the cell centre.
        const double hx = cx + dx, hy = cy + dy, tx = cx - dx, ty = cy - dy;
        const double ux = dx / len, uy = dy / len, head = 0.45 * len;
        absl::StrAppend(&svg, absl::StrFormat(
            "<path d=\"M%.2f %.2fL%.2f %.2fM%.2f %.2fL%.2f %.2fL%.2f %.2f\" stroke=\"white\" stroke-width=\"1.6\" "
            "fill=\"none\" stroke-linecap=\"round\"/>\n",
            tx, ty, hx, hy, hx - head * ux - head * uy, hy - head * uy + head * ux, hx, hy,
            hx - head * ux + head * uy, hy - head * uy - head * ux));
      }
    }
    absl::StrAppend(&svg, absl::StrFormat("<rect x=\"%d\" y=\"%d\" width=\"%d\" height=\"%d\" fill=\"none\" stroke=\"black\"/>\n",
                                          x0, y0, size, size));
    const bool extent = panel.x_min < panel.x_max && panel.y_min < panel.y_max;
    if (extent) {
      for (size_t k = 0; k < panel.points_x.size(); ++k) {
        const double px = x0 + (panel.points_x[k] - panel.x_min) / (panel.x_max - panel.x_min) * size;
        const double py = y0 + size - (panel.points_y[k] - panel.y_min) / (panel.y_max - panel.y_min) * size;
        if (px < x0 || px > x0 + size || py < y0 || py > y0 + size) continue;
        absl::StrAppend(&svg, absl::StrFormat("<circle cx=\"%.2f\" cy=\"%.2f\" r=\"1.8\" fill=\"white\" stroke=\"black\" stroke-width=\"0.5\"/>\n", px, py));
      }
      absl::StrAppend(&svg, absl::StrFormat(
          "<text x=\"%d\" y=\"%d\" font-size=\"10\">%s</text><text x=\"%d\" y=\"%d\" font-size=\"10\" text-anchor=\"end\">%s</text>\n",
          x0, y0 + size + 12, Num(panel.x_min), x0 + size, y0 + size + 12, Num(panel.x_max)));
      absl::StrAppend(&svg, absl::StrFormat(
          "<text x=\"%d\" y=\"%d\" font-size=\"10\" text-anchor=\"end\">%s</text><text x=\"%d\" y=\"%d\" font-size=\"10\" text-anchor=\"end\">%s</text>\n",
          x0 - 3, y0 + size, Num(panel.y_min), x0 - 3, y0 + 9, Num(panel.y_max)));
    }
    if (!panel.x_label.empty()) {
      absl::StrAppend(&svg, absl::StrFormat("<text x=\"%d\" y=\"%d\" text-anchor=\"middle\" font-size=\"11\">%s</text>\n",
                                            x0 + size / 2, y0 + size + 26, Escape(panel.x_label)));
    }
    if (!panel.y_label.empty()) {
      absl::StrAppend(&svg, absl::StrFormat(
          "<text x=\"%d\" y=\"%d\" text-anchor=\"middle\" font-size=\"11\" transform=\"rotate(-90 %d %d)\">%s</text>\n",
          x0 - 30, y0 + size / 2, x0 - 30, y0 + size / 2, Escape(panel.y_label)));
    }
  }
  // Colour bar.
  const int bx = width - bar_w + 10, by = title_h + panel_title_h, bh = std::max(size, 120);
  for (int k = 0; k < 50; ++k) {
    absl::StrAppend(&svg, absl::StrFormat("<rect x=\"%d\" y=\"%.2f\" width=\"16\" height=\"%.2f\" fill=\"%s\"/>\n", bx,
                                          by + bh * (49 - k) / 50.0, bh / 50.0 + 0.05, Colour(k / 49.0)));
  }
  absl::StrAppend(&svg, absl::StrFormat(
      "<rect x=\"%d\" y=\"%d\" width=\"16\" height=\"%d\" fill=\"none\" stroke=\"black\"/>\n"
      "<text x=\"%d\" y=\"%d\" font-size=\"10\">%s</text>\n<text x=\"%d\" y=\"%d\" font-size=\"10\">%s</text>\n"
      "<text x=\"%d\" y=\"%d\" font-size=\"10\">%s</text>\n",
      bx, by, bh, bx + 20, by + 8, Num(hi), bx + 20, by + bh, Num(lo), bx - 4, by + bh + 16,
      Escape(options.value_label)));
  svg += "</svg>\n";
  return svg;
}

absl::Status WriteSvgHeatmaps(const std::vector<HeatmapPanel>& panels, const HeatmapOptions& options,
                              const std::string& path) {
  absl::StatusOr<std::string> svg = RenderSvgHeatmaps(panels, options);
  if (!svg.ok()) return svg.status();
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return absl::NotFoundError(absl::StrCat(path, ": cannot create"));
  out << *svg;
  out.flush();
  if (!out) return absl::InternalError(absl::StrCat(path, ": write failed"));
  return absl::OkStatus();
}

}  // namespace crirl::formats
