// The SVG rasteriser (librsvg + cairo): PNG pixels where the SVG puts its
// colours, PDF pages of the SVG's size, format names and their errors.
#include "core/formats/svg_render.h"

#include <cairo.h>

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/formats/svg_plot.h"
#include "tests/support/status_matchers.h"

namespace crirl::formats {
namespace {

using ::crirl::testutil::StatusIs;
using ::testing::HasSubstr;
using ::testing::StartsWith;

// A decoded PNG: width, height and 0xAARRGGBB pixels, row-major.
struct Image {
  int width = 0, height = 0;
  std::vector<uint32_t> argb;
  uint32_t at(int x, int y) const { return argb[static_cast<size_t>(y) * width + x]; }
};

struct Reader {
  const std::string* bytes;
  size_t at = 0;
};

cairo_status_t Read(void* closure, unsigned char* data, unsigned int length) {
  Reader* r = static_cast<Reader*>(closure);
  if (r->at + length > r->bytes->size()) return CAIRO_STATUS_READ_ERROR;
  std::memcpy(data, r->bytes->data() + r->at, length);
  r->at += length;
  return CAIRO_STATUS_SUCCESS;
}

Image Decode(const std::string& png) {
  Reader reader{&png};
  cairo_surface_t* s = cairo_image_surface_create_from_png_stream(Read, &reader);
  Image image;
  if (cairo_surface_status(s) == CAIRO_STATUS_SUCCESS) {
    image.width = cairo_image_surface_get_width(s);
    image.height = cairo_image_surface_get_height(s);
    const int stride = cairo_image_surface_get_stride(s);
    const unsigned char* data = cairo_image_surface_get_data(s);
    for (int y = 0; y < image.height; ++y) {
      const auto* row = reinterpret_cast<const uint32_t*>(data + static_cast<size_t>(y) * stride);
      image.argb.insert(image.argb.end(), row, row + image.width);
    }
  }
  cairo_surface_destroy(s);
  return image;
}

// Left half red, right half blue, a 50 % black square in the blue half's
// top-left pixel.
constexpr char kTwoColours[] =
    "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"4\" height=\"2\">"
    "<rect width=\"2\" height=\"2\" fill=\"#ff0000\"/>"
    "<rect x=\"2\" width=\"2\" height=\"2\" fill=\"#0000ff\"/>"
    "<rect x=\"2\" width=\"1\" height=\"1\" fill=\"black\" fill-opacity=\"0.5\"/></svg>";

TEST(SvgRender, PngHasTheSvgsPixels) {
  absl::StatusOr<std::string> png = RenderSvgToPng(kTwoColours);
  ASSERT_TRUE(png.ok()) << png.status();
  EXPECT_THAT(*png, StartsWith("\x89PNG\r\n\x1a\n"));
  const Image image = Decode(*png);
  ASSERT_EQ(image.width, 4);
  ASSERT_EQ(image.height, 2);
  EXPECT_EQ(image.at(0, 0), 0xffff0000u);
  EXPECT_EQ(image.at(1, 1), 0xffff0000u);
  EXPECT_EQ(image.at(3, 0), 0xff0000ffu);
  EXPECT_EQ(image.at(2, 1), 0xff0000ffu);
  // Half black over blue: blue about 0x80 (cairo rounds), opaque.
  const uint32_t mixed = image.at(2, 0);
  EXPECT_EQ(mixed >> 24, 0xffu);
  EXPECT_EQ((mixed >> 16) & 0xff, 0u);
  EXPECT_NEAR(static_cast<int>(mixed & 0xff), 0x80, 2);
}

TEST(SvgRender, PngScaleMultipliesThePixels) {
  absl::StatusOr<std::string> png = RenderSvgToPng(kTwoColours, 2.5);
  ASSERT_TRUE(png.ok()) << png.status();
  const Image image = Decode(*png);
  ASSERT_EQ(image.width, 10);
  ASSERT_EQ(image.height, 5);
  EXPECT_EQ(image.at(0, 4), 0xffff0000u);
  EXPECT_EQ(image.at(9, 4), 0xff0000ffu);
  EXPECT_THAT(RenderSvgToPng(kTwoColours, 0), StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("scale")));
}

// A crirl figure: white background, the first series' colour on its line.
TEST(SvgRender, PlotFigureRendersItsLine) {
  std::vector<PlotSeries> s = {{"a", {0, 10}, {5, 5}, {}, {}, false}};
  PlotOptions o;
  o.title = "t";
  absl::StatusOr<std::string> svg = RenderSvgPlot(s, o);
  ASSERT_TRUE(svg.ok());
  absl::StatusOr<std::string> png = RenderSvgToPng(*svg);
  ASSERT_TRUE(png.ok()) << png.status();
  const Image image = Decode(*png);
  ASSERT_EQ(image.width, 720);
  ASSERT_EQ(image.height, 440);
  EXPECT_EQ(image.at(3, 3), 0xffffffffu);
  // y = 5 of the range 0..10 (nice ticks over 4.5..5.5): the line runs at
  // the plot's mid height, 40 + 350 / 2 = 215, 1.8 px wide (anti-aliased
  // over two rows): #0072b2 there, white well above and below.
  int blue = 0;
  for (int y = 210; y <= 220; ++y) {
    const uint32_t p = image.at(300, y);
    blue += ((p >> 16) & 0xff) < 0x60 && (p & 0xff) > 0xa0;
  }
  EXPECT_GE(blue, 1);
  EXPECT_LE(blue, 3);
  EXPECT_EQ(image.at(300, 150), 0xffffffffu);
  EXPECT_EQ(image.at(300, 300), 0xffffffffu);
}

TEST(SvgRender, PdfIsOnePageOfTheSvgsSize) {
  std::vector<PlotSeries> s = {{"a", {0, 1}, {0, 1}, {}, {}, false}};
  absl::StatusOr<std::string> svg = RenderSvgPlot(s, PlotOptions{});
  ASSERT_TRUE(svg.ok());
  absl::StatusOr<std::string> pdf = RenderSvgToPdf(*svg);
  ASSERT_TRUE(pdf.ok()) << pdf.status();
  EXPECT_THAT(*pdf, StartsWith("%PDF-"));
  EXPECT_THAT(*pdf, HasSubstr("/MediaBox [ 0 0 540 330 ]"));  // 720 x 440 px at 96 dpi
  EXPECT_THAT(*pdf, HasSubstr("%%EOF"));
  EXPECT_EQ(*pdf, *RenderSvgToPdf(*svg));  // fixed creation date: same bytes
  absl::StatusOr<std::string> small = RenderSvgToPdf(kTwoColours);
  ASSERT_TRUE(small.ok());
  EXPECT_THAT(*small, HasSubstr("/MediaBox [ 0 0 3 1.5 ]"));
}

TEST(SvgRender, BadDocumentsAreInvalidArgument) {
  EXPECT_THAT(RenderSvgToPng("<svg"), StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("librsvg")));
  EXPECT_THAT(RenderSvgToPdf("not svg at all"), StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(MeasureSvg("<svg xmlns=\"http://www.w3.org/2000/svg\"/>"),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("no size")));
  absl::StatusOr<SvgSize> box = MeasureSvg("<svg xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"0 0 30 20\"/>");
  ASSERT_TRUE(box.ok()) << box.status();
  EXPECT_EQ(box->width, 30);
  EXPECT_EQ(box->height, 20);
}

TEST(SvgRender, FormatNamesAndExtensions) {
  EXPECT_EQ(*ParseImageFormat("png"), ImageFormat::kPng);
  EXPECT_EQ(*ParseImageFormat("pdf"), ImageFormat::kPdf);
  EXPECT_EQ(*ParseImageFormat("svg"), ImageFormat::kSvg);
  EXPECT_THAT(ParseImageFormat("gif"),
              StatusIs(absl::StatusCode::kInvalidArgument, "unknown 'gif' (png, pdf, svg)"));
  EXPECT_EQ(ImageFormatForPath("out/fig.PNG"), ImageFormat::kPng);
  EXPECT_EQ(ImageFormatForPath("fig.pdf"), ImageFormat::kPdf);
  EXPECT_EQ(ImageFormatForPath("fig.svg"), ImageFormat::kSvg);
  EXPECT_EQ(ImageFormatForPath("fig"), ImageFormat::kSvg);
  EXPECT_EQ(ImageFormatForPath("fig.gif"), ImageFormat::kSvg);
  EXPECT_EQ(ImageFormatForPath("dir.png/fig"), ImageFormat::kSvg);
  EXPECT_EQ(ImageFormatName(ImageFormat::kPdf), "pdf");
}

TEST(SvgRender, WriteFigureReportsAnUncreatableFile) {
  EXPECT_THAT(WriteFigure(kTwoColours, "/nonexistent/dir/x.png", ImageFormat::kPng),
              StatusIs(absl::StatusCode::kNotFound));
}

}  // namespace
}  // namespace crirl::formats
