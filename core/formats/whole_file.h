// A document written to a file in one go: the one writer of the SVG
// pictures (svg_heatmap, crirl_figures, svg_render's PNG / PDF / SVG) and
// the foreign CSV / TSV (dataset_reader). Header-only, so that
// crirl_svg_render, a target of its own, uses it too.
#ifndef CRIRL_CORE_FORMATS_WHOLE_FILE_H_
#define CRIRL_CORE_FORMATS_WHOLE_FILE_H_

#include <fstream>
#include <ios>
#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace crirl::formats {

// Writes `bytes` to `path`, created or truncated, in binary: NotFound
// "<path>: cannot create" when it cannot be opened, Internal "<path>: write
// failed" when the write fails.
inline absl::Status WriteWholeFile(std::string_view bytes, const std::string& path) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return absl::NotFoundError(absl::StrCat(path, ": cannot create"));
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.flush();
  if (!out) return absl::InternalError(absl::StrCat(path, ": write failed"));
  return absl::OkStatus();
}

}  // namespace crirl::formats

#endif  // CRIRL_CORE_FORMATS_WHOLE_FILE_H_
