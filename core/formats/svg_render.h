// The one rasteriser of crirl's SVG figures: an SVG document to PNG or PDF
// with librsvg + cairo (Debian's librsvg2-dev, libcairo2-dev), for
// `crirl plot --format png|pdf|svg`. Its own CMake target
// (crirl_svg_render) so that only the CLI loads librsvg, cairo and glib:
// crirl_formats, which the server links, stays free of them, and the web
// view keeps serving SVG.
#ifndef CRIRL_CORE_FORMATS_SVG_RENDER_H_
#define CRIRL_CORE_FORMATS_SVG_RENDER_H_

#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace crirl::formats {

enum class ImageFormat { kSvg, kPng, kPdf };

// "svg" | "png" | "pdf".
std::string_view ImageFormatName(ImageFormat format);

// The format named `name` (lower case); InvalidArgument "unknown 'gif'
// (png, pdf, svg)" otherwise (the caller prefixes its flag).
absl::StatusOr<ImageFormat> ParseImageFormat(std::string_view name);

// The format a file name's extension names (.png, .pdf, .svg, any case);
// svg for any other or no extension.
ImageFormat ImageFormatForPath(std::string_view path);

// The SVG's size in CSS pixels (its width/height attributes, else its
// viewBox): InvalidArgument when librsvg cannot parse the document or it
// has no size.
struct SvgSize {
  double width = 0, height = 0;
};
absl::StatusOr<SvgSize> MeasureSvg(std::string_view svg);

// PNG bytes: the SVG drawn at `scale` device pixels per CSS pixel (the
// image is ceil(scale * width) x ceil(scale * height), RGBA, the
// document's own background: crirl's figures paint a white one).
// InvalidArgument for a document librsvg refuses or a scale outside
// (0, 16]; Internal when cairo fails.
absl::StatusOr<std::string> RenderSvgToPng(std::string_view svg, double scale = 1.0);

// PDF bytes: one page of the SVG's size at 96 CSS px per inch (a 720 x 440
// px figure is a 540 x 330 pt page), vector paths and text kept as
// vectors. Same errors as RenderSvgToPng.
absl::StatusOr<std::string> RenderSvgToPdf(std::string_view svg);

// Writes `svg` to `path` as `format` (PNG at `png_scale`): NotFound if the
// file cannot be created, Internal if writing fails, the render errors.
absl::Status WriteFigure(std::string_view svg, const std::string& path, ImageFormat format,
                         double png_scale = 2.0);

}  // namespace crirl::formats

#endif  // CRIRL_CORE_FORMATS_SVG_RENDER_H_
