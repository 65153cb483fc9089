#include "core/formats/svg_plot.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include "tests/support/status_matchers.h"

namespace crirl::formats {
namespace {

using ::crirl::testutil::StatusIs;

using ::testing::HasSubstr;

size_t Count(const std::string& s, const std::string& what) {
  size_t n = 0;
  for (size_t p = s.find(what); p != std::string::npos; p = s.find(what, p + 1)) ++n;
  return n;
}

TEST(SvgPlot, DrawsOneLineAndBandPerSeriesWithEscapedLegend) {
  std::vector<PlotSeries> s = {
      {"true <reward>", {0, 1, 2}, {0, 1, 4}, {-1, 0, 3}, {1, 2, 5}, false},
      {"CR-IRL & co", {0, 1, 2}, {1, 2, 3}, {}, {}, true},
  };
  PlotOptions o;
  o.title = "Fig. 5.3";
  auto svg = RenderSvgPlot(s, o);
  ASSERT_TRUE(svg.ok()) << svg.status();
  EXPECT_EQ(Count(*svg, "class=\"line\""), 2u);
  EXPECT_EQ(Count(*svg, "class=\"band\""), 1u);  // the second has no band
  EXPECT_THAT(*svg, HasSubstr("true &lt;reward&gt;"));
  EXPECT_THAT(*svg, HasSubstr("CR-IRL &amp; co"));
  EXPECT_THAT(*svg, HasSubstr("stroke-dasharray"));
  EXPECT_THAT(*svg, HasSubstr("<svg"));
  EXPECT_THAT(*svg, HasSubstr("</svg>"));
  // Deterministic.
  EXPECT_EQ(*svg, *RenderSvgPlot(s, o));
}

TEST(SvgPlot, MapsTheDataRangeInsideThePlotArea) {
  // One series from (0, 0) to (10, 10): the first point is at the plot's
  // lower-left corner (left 70, top 40 + height 350), the last at the upper
  // right (70 + 470, 40), since 0 and 10 are nice ticks.
  std::vector<PlotSeries> s = {{"a", {0, 10}, {0, 10}, {}, {}, false}};
  auto svg = RenderSvgPlot(s, PlotOptions{});
  ASSERT_TRUE(svg.ok());
  EXPECT_THAT(*svg, HasSubstr("points=\"70.00,390.00 540.00,40.00 \""));
}

TEST(SvgPlot, RejectsMismatchedSeriesNamingIt) {
  std::vector<PlotSeries> s = {{"ok", {0}, {0}, {}, {}, false}, {"bad", {0, 1}, {0}, {}, {}, false}};
  auto svg = RenderSvgPlot(s, PlotOptions{});
  ASSERT_THAT(svg.status(), StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(svg.status().message(), HasSubstr("series[1] (bad)"));
  std::vector<PlotSeries> nan = {{"n", {0}, {std::nan("")}, {}, {}, false}};
  EXPECT_THAT(RenderSvgPlot(nan, PlotOptions{}).status(), StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(RenderSvgPlot({}, PlotOptions{}).status(), StatusIs(absl::StatusCode::kInvalidArgument));
  std::vector<PlotSeries> band = {{"b", {0, 1}, {0, 1}, {0}, {0, 1}, false}};
  EXPECT_THAT(RenderSvgPlot(band, PlotOptions{}).status().message(), HasSubstr("lower/upper"));
}

TEST(SvgPlot, NiceTicksCoverTheRangeWithRoundSteps) {
  EXPECT_EQ(NiceTicks(0, 1000), (std::vector<double>{0, 200, 400, 600, 800, 1000}));
  std::vector<double> t = NiceTicks(-0.62, -0.2);
  EXPECT_LE(t.front(), -0.62);
  EXPECT_GE(t.back(), -0.2);
  EXPECT_NEAR(t[1] - t[0], 0.1, 1e-12);
  std::vector<double> c = NiceTicks(3, 3);
  EXPECT_LE(c.front(), 3);
  EXPECT_GE(c.back(), 3);
}

TEST(SvgPlot, AxisTicksAreFourToEightRoundNumbersInsideTheRange) {
  EXPECT_EQ(AxisTicks(0, 1), (std::vector<double>{0, 0.2, 0.4, 0.6000000000000001, 0.8, 1}));
  EXPECT_EQ(AxisTicks(-1, 1), (std::vector<double>{-1, -0.5, 0, 0.5, 1}));
  EXPECT_EQ(AxisTicks(3, 3), (std::vector<double>{3}));
  EXPECT_EQ(AxisTicks(3, 3 + 1e-15).size(), 1u);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1), e(-4, 4);
  for (int k = 0; k < 20000; ++k) {
    const double lo = 100 * u(rng) * std::pow(10.0, std::round(3 * u(rng)));
    const double hi = lo + std::pow(10.0, e(rng));
    const std::vector<double> t = AxisTicks(lo, hi);
    if (hi - lo <= 1e-7 * std::max(std::abs(lo), std::abs(hi))) {  // below label resolution
      EXPECT_EQ(t.size(), 1u);
      continue;
    }
    ASSERT_GE(t.size(), 4u) << lo << " " << hi;
    ASSERT_LE(t.size(), 8u) << lo << " " << hi;
    const double step = t[1] - t[0];
    const double mag = std::pow(10.0, std::floor(std::log10(step) + 1e-9));
    const double m = step / mag;  // 9.9999999 when round-off puts step just under 10^k
    EXPECT_TRUE(std::abs(m - 1) < 1e-6 || std::abs(m - 2) < 1e-6 || std::abs(m - 2.5) < 1e-6 ||
                std::abs(m - 5) < 1e-6 || std::abs(m - 10) < 1e-6)
        << "step " << step << " for [" << lo << ", " << hi << "]";
    EXPECT_GE(t.front(), lo - 1e-9 * (hi - lo));
    EXPECT_LE(t.back(), hi + 1e-9 * (hi - lo));
    EXPECT_LT(t.front() - lo, step * (1 + 1e-9));  // no room for one more below
    EXPECT_LT(hi - t.back(), step * (1 + 1e-9));
  }
  EXPECT_EQ(TickText(0.30000000000000004, 0.1), "0.3");
  EXPECT_EQ(TickText(-0.75, 0.25), "-0.75");
  EXPECT_EQ(TickText(1500, 500), "1500");
  EXPECT_EQ(TickText(97658.20250, 2.5e-5), "97658.202500");
  EXPECT_EQ(TickText(2e6, 5e5), "2e+06");
  EXPECT_EQ(TickText(2.5e6, 5e5), "2.5e+06");
  EXPECT_EQ(TickText(-0.0, 1), "0");
  EXPECT_EQ(TickText(0.30000000000000004), "0.3");
}

// Several series differ by dash pattern and marker shape as well as colour
// (grayscale prints); reference lines span the plot, enter the y range and
// the legend with their value.
TEST(SvgPlot, SeriesGetDistinctDashesAndMarkersAndReferencesSpanThePlot) {
  std::vector<double> x(20), a(20), b(20);
  for (int i = 0; i < 20; ++i) {
    x[i] = i;
    a[i] = 0.05 * i;
    b[i] = 1 - 0.05 * i;
  }
  std::vector<PlotSeries> s = {{"crirl", x, a, {}, {}, false}, {"true reward", x, b, {}, {}, false}};
  PlotOptions o;
  o.references = {{"expert", -2.0}, {"uniform", 0.5}};
  absl::StatusOr<std::string> svg = RenderSvgPlot(s, o);
  ASSERT_TRUE(svg.ok()) << svg.status();
  EXPECT_EQ(Count(*svg, "class=\"reference\""), 2u);
  // Spanning the plot area (x 70 .. 540) at y = -2, the bottom tick.
  EXPECT_THAT(*svg, HasSubstr("<line class=\"reference\" x1=\"70.00\" y1=\"390.00\" x2=\"540.00\" y2=\"390.00\""));
  EXPECT_THAT(*svg, HasSubstr(">expert (-2)</text>"));
  EXPECT_THAT(*svg, HasSubstr(">uniform (0.5)</text>"));
  EXPECT_THAT(*svg, HasSubstr("stroke-dasharray=\"1.5,3\""));      // first reference: dotted
  EXPECT_THAT(*svg, HasSubstr("stroke-dasharray=\"8,3,1.5,3\""));  // second: dash-dot
  // Series 0 solid with circles, series 1 dashed "7,3" with squares: 8 on
  // the line + 1 in the legend each.
  EXPECT_EQ(Count(*svg, "<circle class=\"marker\""), 9u);
  EXPECT_EQ(Count(*svg, "<rect class=\"marker\""), 9u);
  EXPECT_EQ(Count(*svg, "stroke-dasharray=\"7,3\""), 2u);  // line and legend
  const size_t first_line = svg->find("class=\"line\"");
  EXPECT_EQ(svg->substr(first_line, svg->find("/>", first_line) - first_line).find("dasharray"),
            std::string::npos);
  // One series: a plain line, no style markers.
  absl::StatusOr<std::string> one = RenderSvgPlot({s[0]}, PlotOptions{});
  ASSERT_TRUE(one.ok());
  EXPECT_EQ(Count(*one, "class=\"marker\""), 0u);
  EXPECT_EQ(Count(*one, "stroke-dasharray"), 0u);
  // markers = true: every point of a short series, the 8 style markers of a
  // long one (20 points here), so the lines are not buried.
  std::vector<PlotSeries> mixed = {s[0], {"few", {0, 5, 10}, {0.2, 0.4, 0.6}, {}, {}, false}};
  PlotOptions with_markers;
  with_markers.markers = true;
  absl::StatusOr<std::string> m = RenderSvgPlot(mixed, with_markers);
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(Count(*m, "<circle class=\"marker\""), 9u);  // 8 + legend
  EXPECT_EQ(Count(*m, "<rect class=\"marker\""), 4u);    // 3 points + legend
  o.references = {{"bad", std::nan("")}};
  EXPECT_THAT(RenderSvgPlot(s, o), StatusIs(absl::StatusCode::kInvalidArgument,
                                            HasSubstr("references[0] (bad): not finite")));
}

TEST(SvgPlot, WriteReportsAnUncreatableFile) {
  std::vector<PlotSeries> s = {{"a", {0, 1}, {0, 1}, {}, {}, false}};
  EXPECT_EQ(WriteSvgPlot(s, PlotOptions{}, "/nonexistent/dir/x.svg").code(),
            absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace crirl::formats
