// The heat-map writer: one rect per cell coloured on the shared scale (the
// extremes get the ends of the ramp), glyphs and points where asked,
// deterministic output, and size errors naming the panel.
#include "core/formats/svg_heatmap.h"

#include <cmath>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace crirl::formats {
namespace {

using ::testing::HasSubstr;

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

}  // namespace
}  // namespace crirl::formats
