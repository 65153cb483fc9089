#include "core/formats/svg_plot.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace crirl::formats {
namespace {

// Colour-blind-friendly palette (Okabe-Ito), cycled.
constexpr const char* kColours[] = {"#0072B2", "#D55E00", "#009E73", "#CC79A7",
                                    "#E69F00", "#56B4E9", "#000000", "#F0E442"};

std::string Escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string Num(double v) { return absl::StrFormat("%.2f", v); }

// Series i's dash pattern ("" = solid) and marker shape, cycled: the
// second cue besides the colour, for grayscale prints.
constexpr const char* kDashes[] = {"", "7,3", "2,2.5", "9,3,2,3", "4,4", "12,3,2,3,2,3"};
constexpr int kNumShapes = 5;  // circle, square, triangle, diamond, cross
constexpr const char* kReferenceDashes[] = {"1.5,3", "8,3,1.5,3", "12,5", "4,2.5", "1.5,7"};

template <typename T, size_t N>
constexpr size_t Size(const T (&)[N]) {
  return N;
}

// A marker of `shape` centred at (x, y), radius r, filled with `colour`
// (white-outlined so it reads on a band and on another line).
std::string Marker(int shape, double x, double y, double r, const char* colour) {
  const std::string paint = absl::StrFormat(" fill=\"%s\" stroke=\"white\" stroke-width=\"0.8\"", colour);
  switch (shape % kNumShapes) {
    case 0:
      return absl::StrFormat("<circle class=\"marker\" cx=\"%.2f\" cy=\"%.2f\" r=\"%.2f\"%s/>\n", x, y, r, paint);
    case 1:
      return absl::StrFormat("<rect class=\"marker\" x=\"%.2f\" y=\"%.2f\" width=\"%.2f\" height=\"%.2f\"%s/>\n",
                             x - 0.9 * r, y - 0.9 * r, 1.8 * r, 1.8 * r, paint);
    case 2:
      return absl::StrFormat("<path class=\"marker\" d=\"M%.2f %.2fL%.2f %.2fL%.2f %.2fZ\"%s/>\n", x, y - 1.2 * r,
                             x + 1.1 * r, y + 0.8 * r, x - 1.1 * r, y + 0.8 * r, paint);
    case 3:
      return absl::StrFormat("<path class=\"marker\" d=\"M%.2f %.2fL%.2f %.2fL%.2f %.2fL%.2f %.2fZ\"%s/>\n", x,
                             y - 1.25 * r, x + 1.1 * r, y, x, y + 1.25 * r, x - 1.1 * r, y, paint);
    default:
      return absl::StrFormat("<path class=\"marker\" d=\"M%.2f %.2fL%.2f %.2fM%.2f %.2fL%.2f %.2f\" stroke=\"%s\" "
                             "stroke-width=\"2\" fill=\"none\"/>\n",
                             x - r, y - r, x + r, y + r, x - r, y + r, x + r, y - r, colour);
  }
}

std::string DashAttr(const char* dash) {
  return dash[0] == '\0' ? std::string() : absl::StrCat(" stroke-dasharray=\"", dash, "\"");
}

}  // namespace

std::string TickText(double v, double step) {
  if (v == 0.0) return "0";
  if (!(step > 0) || !std::isfinite(step)) return absl::StrFormat("%.4g", v);
  // The fewest decimals that show the step (0.25 -> 2, 500 -> 0).
  int decimals = 0;
  for (; decimals < 12; ++decimals) {
    const double scaled = step * std::pow(10.0, decimals);
    if (std::abs(scaled - std::round(scaled)) < 1e-6 * scaled) break;
  }
  const double a = std::abs(v);
  if (a >= 1e6 || a < 1e-4) {
    // Scientific: as many significant digits as the step needs.
    const double e = std::floor(std::log10(step));
    const double mantissa = step / std::pow(10.0, e);  // 1, 2, 2.5, 5: 2.5 needs a digit more
    const int extra = std::abs(mantissa - std::round(mantissa)) < 1e-6 ? 0 : 1;
    const int digits = static_cast<int>(std::floor(std::log10(a)) - e) + 1 + extra;
    return absl::StrFormat("%.*g", std::clamp(digits, 1, 15), v);
  }
  return absl::StrFormat("%.*f", decimals, v);
}

std::vector<double> AxisTicks(double lo, double hi) {
  // A span at the doubles' resolution has no round step (and the multiples
  // of a tiny step would not be distinct doubles): one tick.
  if (!(std::isfinite(lo) && std::isfinite(hi) && lo < hi) ||
      hi - lo <= 1e-7 * std::max(std::abs(lo), std::abs(hi))) {
    return {lo};
  }
  const double k0 = std::floor(std::log10(hi - lo));
  // Candidates m x 10^k over the decades around the span; the count of the
  // step's multiples inside [lo, hi] is exact (a relative slack absorbs
  // round-off at the ends). 1, 2, 2.5, 5 always give one count in [4, 8]
  // (consecutive steps differ by at most 2x; checked over random ranges in
  // svg_plot_test).
  double best_step = 0;
  int best_score = 1 << 30;
  for (double k = k0 - 2; k <= k0 + 1; k += 1.0) {
    const double mags[] = {1.0, 2.0, 2.5, 5.0};
    for (double m : mags) {
      const double step = m * std::pow(10.0, k);
      const double first = std::ceil(lo / step - 1e-9), last = std::floor(hi / step + 1e-9);
      const int n = static_cast<int>(last - first) + 1;
      if (n < 4 || n > 8) continue;
      const int score = 2 * std::abs(n - 6) + (m == 2.5 ? 1 : 0);
      if (score < best_score) {
        best_score = score;
        best_step = step;
      }
    }
  }
  if (best_step == 0) return {lo, hi};
  std::vector<double> ticks;
  const double first = std::ceil(lo / best_step - 1e-9), last = std::floor(hi / best_step + 1e-9);
  for (int j = 0; j <= static_cast<int>(last - first); ++j) {
    const double i = first + j;
    ticks.push_back(i == 0.0 ? 0.0 : i * best_step);
  }
  return ticks;
}

absl::Status PlotOptions::Validate() const {
  if (width < 100 || height < 100) {
    return absl::InvalidArgumentError(
        absl::StrCat("width/height: must be >= 100, got ", width, " x ", height));
  }
  return absl::OkStatus();
}

std::vector<double> NiceTicks(double lo, double hi, int target) {
  if (hi < lo) std::swap(lo, hi);
  if (hi == lo) {
    const double pad = lo == 0.0 ? 1.0 : std::abs(lo) * 0.1;
    lo -= pad;
    hi += pad;
  }
  target = std::max(2, target);
  const double raw = (hi - lo) / target;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    if (m * mag >= raw) {
      step = m * mag;
      break;
    }
  }
  std::vector<double> ticks;
  // Integer multiples of the step (no accumulated round-off), from the
  // largest one <= lo to the smallest one >= hi.
  const double first = std::floor(lo / step), last = std::ceil(hi / step);
  for (double i = first; i <= last && ticks.size() <= 100; i += 1.0) {
    ticks.push_back(i == 0.0 ? 0.0 : i * step);
  }
  return ticks;
}

absl::StatusOr<std::string> RenderSvgPlot(const std::vector<PlotSeries>& series,
                                          const PlotOptions& options) {
  if (absl::Status st = options.Validate(); !st.ok()) return st;
  double xmin = std::numeric_limits<double>::infinity(), xmax = -xmin;
  double ymin = xmin, ymax = -xmin;
  size_t points = 0;
  for (size_t i = 0; i < series.size(); ++i) {
    const PlotSeries& s = series[i];
    const std::string name = absl::StrCat("series[", i, "] (", s.label, ")");
    if (s.x.size() != s.mean.size()) {
      return absl::InvalidArgumentError(absl::StrCat(name, ": x has ", s.x.size(),
                                                     " values, mean ", s.mean.size()));
    }
    const bool band = !s.lower.empty() || !s.upper.empty();
    if (band && (s.lower.size() != s.x.size() || s.upper.size() != s.x.size())) {
      return absl::InvalidArgumentError(absl::StrCat(name, ": lower/upper have ", s.lower.size(),
                                                     "/", s.upper.size(), " values, x ",
                                                     s.x.size()));
    }
    for (size_t j = 0; j < s.x.size(); ++j) {
      double lo = s.mean[j], hi = s.mean[j];
      if (band) {
        lo = std::min(lo, s.lower[j]);
        hi = std::max(hi, s.upper[j]);
      }
      if (!std::isfinite(s.x[j]) || !std::isfinite(lo) || !std::isfinite(hi)) {
        return absl::InvalidArgumentError(
            absl::StrCat(name, ": non-finite value at point ", j));
      }
      xmin = std::min(xmin, s.x[j]);
      xmax = std::max(xmax, s.x[j]);
      ymin = std::min(ymin, lo);
      ymax = std::max(ymax, hi);
      ++points;
    }
  }
  if (points == 0) return absl::InvalidArgumentError("series: no point to plot");
  for (size_t i = 0; i < options.references.size(); ++i) {
    const double v = options.references[i].value;
    if (!std::isfinite(v)) {
      return absl::InvalidArgumentError(absl::StrCat("references[", i, "] (",
                                                     options.references[i].label, "): not finite"));
    }
    ymin = std::min(ymin, v);
    ymax = std::max(ymax, v);
  }
  const std::vector<double> xt = NiceTicks(xmin, xmax), yt = NiceTicks(ymin, ymax);
  xmin = std::min(xmin, xt.front());
  xmax = std::max(xmax, xt.back());
  ymin = std::min(ymin, yt.front());
  ymax = std::max(ymax, yt.back());
  if (xmax == xmin) xmax = xmin + 1.0;
  if (ymax == ymin) ymax = ymin + 1.0;

  // The legend column widens the figure past options.width when a label
  // would not fit (about 7 px per character at 12 px), the plot area stays.
  size_t longest = 0;
  for (const PlotSeries& s : series) longest = std::max(longest, s.label.size());
  for (const PlotReference& r : options.references) {
    longest = std::max(longest, r.label.size() + TickText(r.value).size() + 3);
  }
  const double right = std::max(180.0, 56.0 + 7.0 * static_cast<double>(longest));
  const double W = options.width + (right - 180.0), H = options.height;
  const double left = 70, top = 40, bottom = 50;
  const double pw = options.width - 180.0 - left, ph = H - top - bottom;
  auto X = [&](double x) { return left + (x - xmin) / (xmax - xmin) * pw; };
  auto Y = [&](double y) { return top + (ymax - y) / (ymax - ymin) * ph; };

  std::ostringstream o;
  o << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << W << "\" height=\""
    << options.height << "\" viewBox=\"0 0 " << W << " " << options.height
    << "\" font-family=\"sans-serif\" font-size=\"12\">\n";
  o << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  o << "<text x=\"" << Num(W / 2) << "\" y=\"22\" text-anchor=\"middle\" font-size=\"14\">"
    << Escape(options.title) << "</text>\n";
  // Grid and ticks.
  for (double t : xt) {
    if (t < xmin - 1e-12 || t > xmax + 1e-12) continue;
    o << "<line x1=\"" << Num(X(t)) << "\" y1=\"" << Num(top) << "\" x2=\"" << Num(X(t))
      << "\" y2=\"" << Num(top + ph) << "\" stroke=\"#e0e0e0\"/>\n";
    o << "<text x=\"" << Num(X(t)) << "\" y=\"" << Num(top + ph + 16)
      << "\" text-anchor=\"middle\">" << TickText(t, xt.size() > 1 ? xt[1] - xt[0] : 0) << "</text>\n";
  }
  for (double t : yt) {
    if (t < ymin - 1e-12 || t > ymax + 1e-12) continue;
    o << "<line x1=\"" << Num(left) << "\" y1=\"" << Num(Y(t)) << "\" x2=\"" << Num(left + pw)
      << "\" y2=\"" << Num(Y(t)) << "\" stroke=\"#e0e0e0\"/>\n";
    o << "<text x=\"" << Num(left - 6) << "\" y=\"" << Num(Y(t) + 4)
      << "\" text-anchor=\"end\">" << TickText(t, yt.size() > 1 ? yt[1] - yt[0] : 0) << "</text>\n";
  }
  o << "<rect x=\"" << Num(left) << "\" y=\"" << Num(top) << "\" width=\"" << Num(pw)
    << "\" height=\"" << Num(ph) << "\" fill=\"none\" stroke=\"black\"/>\n";
  o << "<text x=\"" << Num(left + pw / 2) << "\" y=\"" << Num(H - 12)
    << "\" text-anchor=\"middle\">" << Escape(options.x_label) << "</text>\n";
  o << "<text transform=\"translate(16," << Num(top + ph / 2)
    << ") rotate(-90)\" text-anchor=\"middle\">" << Escape(options.y_label) << "</text>\n";
  // Bands first (under every line), then lines and markers.
  for (size_t i = 0; i < series.size(); ++i) {
    const PlotSeries& s = series[i];
    if (s.lower.empty() || s.x.empty()) continue;
    const char* c = kColours[i % (sizeof(kColours) / sizeof(kColours[0]))];
    o << "<polygon class=\"band\" fill=\"" << c << "\" fill-opacity=\"0.18\" stroke=\"none\" points=\"";
    for (size_t j = 0; j < s.x.size(); ++j) o << Num(X(s.x[j])) << "," << Num(Y(s.upper[j])) << " ";
    for (size_t j = s.x.size(); j-- > 0;) o << Num(X(s.x[j])) << "," << Num(Y(s.lower[j])) << " ";
    o << "\"/>\n";
  }
  // Several series: each its own dash pattern and marker shape (at up to
  // 8 of its points, staggered between series so they do not pile up).
  const bool styled = series.size() > 1;
  double ly = top + 10;
  for (size_t i = 0; i < series.size(); ++i) {
    const PlotSeries& s = series[i];
    if (s.x.empty()) continue;
    const char* c = kColours[i % Size(kColours)];
    const std::string dash =
        s.dashed ? DashAttr("6,4") : styled ? DashAttr(kDashes[i % Size(kDashes)]) : std::string();
    const int shape = static_cast<int>(i);
    o << "<polyline class=\"line\" fill=\"none\" stroke=\"" << c << "\" stroke-width=\"1.8\""
      << dash << " points=\"";
    for (size_t j = 0; j < s.x.size(); ++j) o << Num(X(s.x[j])) << "," << Num(Y(s.mean[j])) << " ";
    o << "\"/>\n";
    // Markers at every point on request, except on a long series among
    // several (it gets the 8 style markers instead: 30 shapes per line
    // bury the lines).
    if (options.markers && (!styled || s.x.size() <= 12)) {
      for (size_t j = 0; j < s.x.size(); ++j) {
        o << (styled ? Marker(shape, X(s.x[j]), Y(s.mean[j]), 3.2, c)
                     : absl::StrFormat("<circle cx=\"%s\" cy=\"%s\" r=\"3\" fill=\"%s\"/>\n",
                                       Num(X(s.x[j])), Num(Y(s.mean[j])), c));
      }
    } else if (styled && (!s.dashed || options.markers)) {
      const size_t n = s.x.size(), count = std::min<size_t>(8, n);
      for (size_t k = 0; k < count; ++k) {
        // Evenly spaced, shifted by a fraction of the gap per series.
        const double at = (k + (static_cast<double>(i % 4) + 1) / 5.0) * n / count;
        const size_t j = std::min(n - 1, static_cast<size_t>(at));
        o << Marker(shape, X(s.x[j]), Y(s.mean[j]), 3.2, c);
      }
    }
    o << "<line x1=\"" << Num(left + pw + 12) << "\" y1=\"" << Num(ly) << "\" x2=\""
      << Num(left + pw + 40) << "\" y2=\"" << Num(ly) << "\" stroke=\"" << c
      << "\" stroke-width=\"2\"" << dash << "/>\n";
    if ((styled && !s.dashed) || options.markers) {
      o << (styled ? Marker(shape, left + pw + 26, ly, 3.2, c)
                   : absl::StrFormat("<circle cx=\"%s\" cy=\"%s\" r=\"3\" fill=\"%s\"/>\n",
                                     Num(left + pw + 26), Num(ly), c));
    }
    o << "<text x=\"" << Num(left + pw + 46) << "\" y=\"" << Num(ly + 4) << "\">"
      << Escape(s.label) << "</text>\n";
    ly += 18;
  }
  for (size_t i = 0; i < options.references.size(); ++i) {
    const PlotReference& r = options.references[i];
    const std::string dash = DashAttr(kReferenceDashes[i % Size(kReferenceDashes)]);
    o << "<line class=\"reference\" x1=\"" << Num(left) << "\" y1=\"" << Num(Y(r.value))
      << "\" x2=\"" << Num(left + pw) << "\" y2=\"" << Num(Y(r.value))
      << "\" stroke=\"#333333\" stroke-width=\"1.4\"" << dash << "/>\n";
    o << "<line x1=\"" << Num(left + pw + 12) << "\" y1=\"" << Num(ly) << "\" x2=\""
      << Num(left + pw + 40) << "\" y2=\"" << Num(ly) << "\" stroke=\"#333333\" stroke-width=\"1.4\""
      << dash << "/>\n";
    o << "<text x=\"" << Num(left + pw + 46) << "\" y=\"" << Num(ly + 4) << "\">"
      << Escape(absl::StrCat(r.label, " (", TickText(r.value), ")")) << "</text>\n";
    ly += 18;
  }
  o << "</svg>\n";
  return o.str();
}

absl::Status WriteSvgPlot(const std::vector<PlotSeries>& series, const PlotOptions& options,
                          const std::string& path) {
  absl::StatusOr<std::string> svg = RenderSvgPlot(series, options);
  if (!svg.ok()) return svg.status();
  std::ofstream out(path, std::ios::binary);
  if (!out) return absl::NotFoundError(absl::StrCat("cannot create ", path));
  out << *svg;
  out.flush();
  if (!out) return absl::InternalError(absl::StrCat("writing ", path, " failed"));
  return absl::OkStatus();
}

}  // namespace crirl::formats
