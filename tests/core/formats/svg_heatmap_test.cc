// The heat-map writer: one rect per cell coloured on the shared scale (the
// extremes get the ends of the ramp), glyphs and points where asked,
// deterministic output, and size errors naming the panel.
#include "core/formats/svg_heatmap.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "absl/strings/str_format.h"

namespace crirl::formats {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

size_t Count(const std::string& text, const std::string& needle) {
  size_t n = 0;
  for (size_t at = text.find(needle); at != std::string::npos; at = text.find(needle, at + 1)) ++n;
  return n;
}

HeatmapPanel TwoByTwo() {
  HeatmapPanel p;
  p.title = "a & b";
  p.rows = p.cols = 2;
  p.values = {0.0, 1.0, 2.0, std::nan("")};
  p.glyphs = {CellGlyph::kUp, CellGlyph::kNone, CellGlyph::kText, CellGlyph::kLeft};
  p.texts = {"", "", "P", ""};
  return p;
}

TEST(SvgHeatmap, CellsGlyphsAndScale) {
  HeatmapPanel second = TwoByTwo();
  second.values = {4.0, 4.0, 4.0, 4.0};
  absl::StatusOr<std::string> svg = RenderSvgHeatmaps({TwoByTwo(), second}, HeatmapOptions{});
  ASSERT_TRUE(svg.ok()) << svg.status();
  // 8 cells, the minimum 0 at the dark end and the maximum 4 at the bright end
  // of the ramp (shared over both panels), a NaN cell blank.
  EXPECT_EQ(Count(*svg, "fill=\"#440154\""), 2u);  // cell 0 and the colour bar's bottom
  EXPECT_EQ(Count(*svg, "fill=\"#fde725\""), 5u);  // four cells of 4 and the bar's top
  EXPECT_EQ(Count(*svg, "fill=\"#dddddd\""), 1u);
  EXPECT_EQ(Count(*svg, "stroke-linecap=\"round\""), 4u);  // two arrows per panel
  EXPECT_EQ(Count(*svg, ">P</text>"), 2u);
  EXPECT_THAT(*svg, HasSubstr(">a &amp; b</text>"));
  EXPECT_EQ(*svg, *RenderSvgHeatmaps({TwoByTwo(), second}, HeatmapOptions{}));
}

TEST(SvgHeatmap, PointsInsideTheExtentOnly) {
  HeatmapPanel p = TwoByTwo();
  p.x_min = 0, p.x_max = 1, p.y_min = -1, p.y_max = 1;
  p.points_x = {0.5, 2.0, 0.1};
  p.points_y = {0.0, 0.0, 0.9};
  absl::StatusOr<std::string> svg = RenderSvgHeatmaps({p}, HeatmapOptions{});
  ASSERT_TRUE(svg.ok()) << svg.status();
  EXPECT_EQ(Count(*svg, "<circle"), 2u);
}

TEST(SvgHeatmap, BadSizesNameThePanel) {
  HeatmapPanel p = TwoByTwo();
  p.values.pop_back();
  absl::StatusOr<std::string> svg = RenderSvgHeatmaps({TwoByTwo(), p}, HeatmapOptions{});
  ASSERT_EQ(svg.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(svg.status().message()), HasSubstr("panels[1] (a & b): 3 values for 2 x 2 cells"));
  HeatmapPanel q = TwoByTwo();
  q.points_x = {0.5};
  q.points_y = {0.5};
  EXPECT_EQ(RenderSvgHeatmaps({q}, HeatmapOptions{}).status().code(), absl::StatusCode::kInvalidArgument);
  HeatmapPanel blank = TwoByTwo();
  blank.values.assign(4, std::nan(""));
  EXPECT_EQ(RenderSvgHeatmaps({blank}, HeatmapOptions{}).status().code(), absl::StatusCode::kInvalidArgument);
}

// Grayscale prints keep the scale's order: the luminance rises along the
// whole ramp (viridis), from the dark purple end to the yellow one.
TEST(SvgHeatmap, ColourScaleLuminanceRisesMonotonically) {
  EXPECT_EQ(HeatmapRgb(0.0), (std::array<int, 3>{68, 1, 84}));
  EXPECT_EQ(HeatmapRgb(1.0), (std::array<int, 3>{253, 231, 37}));
  double previous = -1.0;
  for (int k = 0; k <= 100; ++k) {
    const double l = RelativeLuminance(HeatmapRgb(k / 100.0));
    EXPECT_GT(l, previous) << "t = " << k / 100.0;
    previous = l;
  }
  // Finer than one 8-bit step the rounding of a channel may dip it by
  // less than one such step's luminance (~0.001 at the dark end).
  previous = -1.0;
  for (int k = 0; k <= 1000; ++k) {
    const double l = RelativeLuminance(HeatmapRgb(k / 1000.0));
    EXPECT_GE(l, previous - 1e-3) << "t = " << k / 1000.0;
    previous = std::max(previous, l);
  }
  EXPECT_LT(RelativeLuminance(HeatmapRgb(0.0)), 0.05);
  EXPECT_GT(RelativeLuminance(HeatmapRgb(1.0)), 0.7);
  EXPECT_EQ(HeatmapRgb(-3.0), HeatmapRgb(0.0));  // clamped
  EXPECT_EQ(HeatmapRgb(7.0), HeatmapRgb(1.0));
}

// An unvisited cell's value (here a large penalty) does not stretch the
// scale: the visited cells still reach both ends; it is drawn grey,
// back-hatched, without its glyph, and the legend says what it means.
TEST(SvgHeatmap, UnvisitedCellsAreGreyHatchedAndOffTheScale) {
  HeatmapPanel p = TwoByTwo();
  p.values = {0.0, 2.0, -100.0, 1.0};
  p.unvisited = {false, false, true, false};
  HeatmapOptions o;
  o.unvisited_label = "unvisited state";
  absl::StatusOr<std::string> svg = RenderSvgHeatmaps({p}, o);
  ASSERT_TRUE(svg.ok()) << svg.status();
  EXPECT_EQ(Count(*svg, "fill=\"#440154\""), 2u);  // the 0 cell and the bar's bottom
  EXPECT_EQ(Count(*svg, "fill=\"#fde725\""), 2u);  // the 2 cell and the bar's top
  EXPECT_EQ(Count(*svg, "fill=\"#f7f7f7\""), 2u);  // the cell and its legend swatch
  EXPECT_EQ(Count(*svg, "stroke=\"#6e6e6e\""), 2u);
  EXPECT_EQ(Count(*svg, ">P</text>"), 0u);  // the unvisited cell's glyph is not drawn
  EXPECT_THAT(*svg, HasSubstr(">unvisited state</text>"));
  EXPECT_THAT(*svg, Not(HasSubstr(">-100<")));
  // Without the flag the penalty takes the dark end and the legend goes.
  p.unvisited.clear();
  absl::StatusOr<std::string> plain = RenderSvgHeatmaps({p}, o);
  ASSERT_TRUE(plain.ok()) << plain.status();
  EXPECT_THAT(*plain, Not(HasSubstr("unvisited state")));
  EXPECT_EQ(Count(*plain, "fill=\"#fde725\""), 2u);
  EXPECT_EQ(Count(*plain, "fill=\"#440154\""), 2u);  // now the -100 cell
  p.unvisited = {true};
  EXPECT_THAT(std::string(RenderSvgHeatmaps({p}, o).status().message()),
              HasSubstr("1 unvisited flags for 4 cells"));
}

// The two hatchings run opposite ways, so a flagged cell and an unvisited
// one stay distinguishable; each has a legend entry when used.
TEST(SvgHeatmap, FlaggedAndUnvisitedHatchesDiffer) {
  HeatmapPanel p = TwoByTwo();
  p.hatched = {true, false, false, false};
  p.unvisited = {false, true, false, false};
  HeatmapOptions o;
  o.hatched_label = "not settled";
  absl::StatusOr<std::string> svg = RenderSvgHeatmaps({p}, o);
  ASSERT_TRUE(svg.ok()) << svg.status();
  const int size = o.panel_size / 2;  // cell side
  // Cell 0 at (58, 30): forward hatch starts bottom-left; cell 1's back
  // hatch starts at its top-left corner (58 + size, 30).
  EXPECT_THAT(*svg, HasSubstr(absl::StrFormat("M58.00 %.2fL%.2f 30.00", 30 + 0.5 * size, 58 + 0.5 * size)));
  EXPECT_THAT(*svg, HasSubstr(absl::StrFormat("M%.2f 30.00L%.2f %.2f", 58.0 + size, 58.0 + 2 * size, 30.0 + size)));
  EXPECT_THAT(*svg, HasSubstr(">not settled</text>"));
  EXPECT_THAT(*svg, HasSubstr(">unvisited: no data, not on the colour scale</text>"));
}

TEST(SvgHeatmap, WallsAndCornerLabels) {
  HeatmapPanel p = TwoByTwo();
  p.walls = {{1, 0, 1, 1}};
  p.corner_labels = {"R", "", "", "G"};
  absl::StatusOr<std::string> svg = RenderSvgHeatmaps({p}, HeatmapOptions{});
  ASSERT_TRUE(svg.ok()) << svg.status();
  // The wall between the top cells: x = 58 + 80, y from 30 to 110.
  EXPECT_THAT(*svg, HasSubstr("<path d=\"M138.00 30.00L138.00 110.00\" stroke=\"black\" stroke-width=\"3.5\""));
  EXPECT_EQ(Count(*svg, "stroke-width=\"3.5\""), 2u);  // the wall and its legend swatch
  EXPECT_EQ(Count(*svg, "paint-order=\"stroke\">R</text>"), 1u);
  EXPECT_EQ(Count(*svg, "paint-order=\"stroke\">G</text>"), 1u);
  EXPECT_THAT(*svg, HasSubstr(">wall</text>"));
  p.corner_labels = {"R"};
  EXPECT_EQ(RenderSvgHeatmaps({p}, HeatmapOptions{}).status().code(), absl::StatusCode::kInvalidArgument);
}

// Glyphs take the contrasting ink: white on the dark half of the scale,
// near-black on the light half (visible on yellow and in grayscale).
TEST(SvgHeatmap, GlyphInkContrastsWithTheCell) {
  HeatmapPanel p = TwoByTwo();
  p.values = {0.0, 1.0, 1.0, 1.0};
  p.glyphs = {CellGlyph::kUp, CellGlyph::kDown, CellGlyph::kText, CellGlyph::kNone};
  absl::StatusOr<std::string> svg = RenderSvgHeatmaps({p}, HeatmapOptions{});
  ASSERT_TRUE(svg.ok()) << svg.status();
  EXPECT_EQ(Count(*svg, "stroke=\"white\" stroke-width=\"1.6\""), 1u);    // on the dark cell
  EXPECT_EQ(Count(*svg, "stroke=\"#1a1a1a\" stroke-width=\"1.6\""), 1u);  // on a yellow one
  EXPECT_EQ(Count(*svg, "fill=\"#1a1a1a\">P</text>"), 1u);
}

// A surface panel: round ticks on both axes inside the extent, small
// translucent sample markers.
TEST(SvgHeatmap, ExtentGetsRoundTicksAndTranslucentMarkers) {
  HeatmapPanel p = TwoByTwo();
  p.x_min = 0, p.x_max = 1, p.y_min = -1, p.y_max = 1;
  p.points_x = {0.5};
  p.points_y = {0.0};
  absl::StatusOr<std::string> svg = RenderSvgHeatmaps({p}, HeatmapOptions{});
  ASSERT_TRUE(svg.ok()) << svg.status();
  for (const char* x : {">0<", ">0.2<", ">0.4<", ">0.6<", ">0.8<", ">1.0<", ">-1.0<", ">-0.5<", ">0.5<"}) {
    EXPECT_THAT(*svg, HasSubstr(x)) << x;
  }
  EXPECT_THAT(*svg, HasSubstr("r=\"1.5\" fill=\"white\" fill-opacity=\"0.45\""));
}

}  // namespace
}  // namespace crirl::formats
