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
  const std::vector<double> xt = NiceTicks(xmin, xmax), yt = NiceTicks(ymin, ymax);
  xmin = std::min(xmin, xt.front());
  xmax = std::max(xmax, xt.back());
  ymin = std::min(ymin, yt.front());
  ymax = std::max(ymax, yt.back());
  if (xmax == xmin) xmax = xmin + 1.0;
  if (ymax == ymin) ymax = ymin + 1.0;

  const double W = options.width, H = options.height;
  const double left = 70, right = 180, top = 40, bottom = 50;
  const double pw = W - left - right, ph = H - top - bottom;
  auto X = [&](double x) { return left + (x - xmin) / (xmax - xmin) * pw; };
  auto Y = [&](double y) { return top + (ymax - y) / (ymax - ymin) * ph; };

  std::ostringstream o;
  o << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << options.width << "\" height=\""
    << options.height << "\" viewBox=\"0 0 " << options.width << " " << options.height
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
  for (size_t i = 0; i < series.size(); ++i) {
    const PlotSeries& s = series[i];
    if (s.x.empty()) continue;
    const char* c = kColours[i % (sizeof(kColours) / sizeof(kColours[0]))];
    o << "<polyline class=\"line\" fill=\"none\" stroke=\"" << c << "\" stroke-width=\"1.8\""
      << (s.dashed ? " stroke-dasharray=\"6,4\"" : "") << " points=\"";
    for (size_t j = 0; j < s.x.size(); ++j) o << Num(X(s.x[j])) << "," << Num(Y(s.mean[j])) << " ";
    o << "\"/>\n";
    if (options.markers) {
      for (size_t j = 0; j < s.x.size(); ++j) {
        o << "<circle cx=\"" << Num(X(s.x[j])) << "\" cy=\"" << Num(Y(s.mean[j]))
          << "\" r=\"3\" fill=\"" << c << "\"/>\n";
      }
    }
    const double ly = top + 10 + 18.0 * static_cast<double>(i);
    o << "<line x1=\"" << Num(left + pw + 12) << "\" y1=\"" << Num(ly) << "\" x2=\""
      << Num(left + pw + 36) << "\" y2=\"" << Num(ly) << "\" stroke=\"" << c
      << "\" stroke-width=\"2\"" << (s.dashed ? " stroke-dasharray=\"6,4\"" : "") << "/>\n";
    o << "<text x=\"" << Num(left + pw + 42) << "\" y=\"" << Num(ly + 4) << "\">"
      << Escape(s.label) << "</text>\n";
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
