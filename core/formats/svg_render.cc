#include "core/formats/svg_render.h"

#include <cairo-pdf.h>
#include <cairo.h>
#include <librsvg/rsvg.h>

#include <cctype>
#include <cmath>
#include <memory>

#include "absl/strings/str_cat.h"
#include "core/formats/whole_file.h"

namespace crirl::formats {
namespace {

struct HandleDeleter {
  void operator()(RsvgHandle* h) const { g_object_unref(h); }
};
struct SurfaceDeleter {
  void operator()(cairo_surface_t* s) const { cairo_surface_destroy(s); }
};
struct ContextDeleter {
  void operator()(cairo_t* c) const { cairo_destroy(c); }
};
using Handle = std::unique_ptr<RsvgHandle, HandleDeleter>;
using Surface = std::unique_ptr<cairo_surface_t, SurfaceDeleter>;
using Context = std::unique_ptr<cairo_t, ContextDeleter>;

// The parsed document and its size in CSS px (96 per inch).
struct Document {
  Handle handle;
  SvgSize size;
};

absl::StatusOr<Document> Parse(std::string_view svg) {
  GError* error = nullptr;
  Handle handle(rsvg_handle_new_from_data(reinterpret_cast<const guint8*>(svg.data()), svg.size(), &error));
  if (!handle) {
    const std::string why = error != nullptr ? error->message : "unknown error";
    if (error != nullptr) g_error_free(error);
    return absl::InvalidArgumentError(absl::StrCat("SVG: librsvg cannot read it: ", why));
  }
  rsvg_handle_set_dpi(handle.get(), 96.0);
  Document doc{std::move(handle), {}};
  gdouble w = 0, h = 0;
  if (!rsvg_handle_get_intrinsic_size_in_pixels(doc.handle.get(), &w, &h)) {
    // No width/height in absolute units: the viewBox's size.
    gboolean has_w = FALSE, has_h = FALSE, has_box = FALSE;
    RsvgLength lw, lh;
    RsvgRectangle box;
    rsvg_handle_get_intrinsic_dimensions(doc.handle.get(), &has_w, &lw, &has_h, &lh, &has_box, &box);
    if (has_box) {
      w = box.width;
      h = box.height;
    }
  }
  if (!(w > 0 && h > 0 && std::isfinite(w) && std::isfinite(h))) {
    return absl::InvalidArgumentError("SVG: no size (width/height or a viewBox)");
  }
  doc.size = {w, h};
  return doc;
}

absl::Status Render(const Document& doc, cairo_t* cr) {
  const RsvgRectangle viewport{0, 0, doc.size.width, doc.size.height};
  GError* error = nullptr;
  if (!rsvg_handle_render_document(doc.handle.get(), cr, &viewport, &error)) {
    const std::string why = error != nullptr ? error->message : "unknown error";
    if (error != nullptr) g_error_free(error);
    return absl::InternalError(absl::StrCat("SVG: librsvg cannot draw it: ", why));
  }
  if (cairo_status(cr) != CAIRO_STATUS_SUCCESS) {
    return absl::InternalError(absl::StrCat("cairo: ", cairo_status_to_string(cairo_status(cr))));
  }
  return absl::OkStatus();
}

cairo_status_t Append(void* closure, const unsigned char* data, unsigned int length) {
  static_cast<std::string*>(closure)->append(reinterpret_cast<const char*>(data), length);
  return CAIRO_STATUS_SUCCESS;
}

}  // namespace

std::string_view ImageFormatName(ImageFormat format) {
  switch (format) {
    case ImageFormat::kPng: return "png";
    case ImageFormat::kPdf: return "pdf";
    case ImageFormat::kSvg: break;
  }
  return "svg";
}

absl::StatusOr<ImageFormat> ParseImageFormat(std::string_view name) {
  if (name == "svg") return ImageFormat::kSvg;
  if (name == "png") return ImageFormat::kPng;
  if (name == "pdf") return ImageFormat::kPdf;
  return absl::InvalidArgumentError(
      absl::StrCat("unknown '", absl::string_view(name.data(), name.size()), "' (png, pdf, svg)"));
}

ImageFormat ImageFormatForPath(std::string_view path) {
  const size_t dot = path.rfind('.');
  const size_t slash = path.find_last_of("/\\");
  if (dot == std::string_view::npos || (slash != std::string_view::npos && dot < slash)) {
    return ImageFormat::kSvg;
  }
  std::string ext(path.substr(dot + 1));
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  absl::StatusOr<ImageFormat> f = ParseImageFormat(ext);
  return f.ok() ? *f : ImageFormat::kSvg;
}

absl::StatusOr<SvgSize> MeasureSvg(std::string_view svg) {
  absl::StatusOr<Document> doc = Parse(svg);
  if (!doc.ok()) return doc.status();
  return doc->size;
}

absl::StatusOr<std::string> RenderSvgToPng(std::string_view svg, double scale) {
  if (!(scale > 0 && scale <= 16)) {
    return absl::InvalidArgumentError(absl::StrCat("scale: ", scale, " is outside (0, 16]"));
  }
  absl::StatusOr<Document> doc = Parse(svg);
  if (!doc.ok()) return doc.status();
  const int w = static_cast<int>(std::ceil(scale * doc->size.width - 1e-9));
  const int h = static_cast<int>(std::ceil(scale * doc->size.height - 1e-9));
  if (static_cast<double>(w) * h > 1e8) {
    return absl::InvalidArgumentError(absl::StrCat("SVG: ", w, " x ", h, " pixels is too large a PNG"));
  }
  Surface surface(cairo_image_surface_create(CAIRO_FORMAT_ARGB32, w, h));
  if (cairo_surface_status(surface.get()) != CAIRO_STATUS_SUCCESS) {
    return absl::InternalError(absl::StrCat("cairo: ", cairo_status_to_string(cairo_surface_status(surface.get()))));
  }
  {
    Context cr(cairo_create(surface.get()));
    cairo_scale(cr.get(), scale, scale);
    if (absl::Status st = Render(*doc, cr.get()); !st.ok()) return st;
  }
  std::string png;
  if (cairo_surface_write_to_png_stream(surface.get(), Append, &png) != CAIRO_STATUS_SUCCESS) {
    return absl::InternalError("cairo: writing the PNG failed");
  }
  return png;
}

absl::StatusOr<std::string> RenderSvgToPdf(std::string_view svg) {
  absl::StatusOr<Document> doc = Parse(svg);
  if (!doc.ok()) return doc.status();
  // 72 pt per inch over 96 CSS px per inch.
  constexpr double kPtPerPx = 72.0 / 96.0;
  std::string pdf;
  {
    Surface surface(cairo_pdf_surface_create_for_stream(Append, &pdf, doc->size.width * kPtPerPx,
                                                        doc->size.height * kPtPerPx));
    if (cairo_surface_status(surface.get()) != CAIRO_STATUS_SUCCESS) {
      return absl::InternalError(absl::StrCat("cairo: ", cairo_status_to_string(cairo_surface_status(surface.get()))));
    }
    // A fixed creation date: the same figure gives the same bytes.
    cairo_pdf_surface_set_metadata(surface.get(), CAIRO_PDF_METADATA_CREATE_DATE, "2000-01-01T00:00:00Z");
    {
      Context cr(cairo_create(surface.get()));
      cairo_scale(cr.get(), kPtPerPx, kPtPerPx);
      if (absl::Status st = Render(*doc, cr.get()); !st.ok()) return st;
      cairo_show_page(cr.get());
    }
    cairo_surface_finish(surface.get());
    if (cairo_surface_status(surface.get()) != CAIRO_STATUS_SUCCESS) {
      return absl::InternalError(absl::StrCat("cairo: ", cairo_status_to_string(cairo_surface_status(surface.get()))));
    }
  }
  return pdf;
}

absl::Status WriteFigure(std::string_view svg, const std::string& path, ImageFormat format,
                         double png_scale) {
  std::string bytes;
  if (format == ImageFormat::kSvg) {
    bytes.assign(svg.data(), svg.size());
  } else {
    absl::StatusOr<std::string> rendered =
        format == ImageFormat::kPng ? RenderSvgToPng(svg, png_scale) : RenderSvgToPdf(svg);
    if (!rendered.ok()) return rendered.status();
    bytes = std::move(*rendered);
  }
  return WriteWholeFile(bytes, path);
}

}  // namespace crirl::formats
