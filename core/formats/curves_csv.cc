#include "core/formats/curves_csv.h"

#include <fstream>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/formats/csv_lexer.h"

namespace crirl::formats {

namespace lex = csv_internal;

std::vector<std::string> CurveMetrics(const std::vector<std::string>& header) {
  std::vector<std::string> metrics;
  for (const std::string& h : header) {
    if (absl::EndsWith(h, "_mean")) metrics.push_back(h.substr(0, h.size() - 5));
  }
  return metrics;
}

absl::StatusOr<Curve> ReadEvalCurve(const std::string& path, std::string_view metric) {
  std::ifstream file;
  if (absl::Status st = lex::OpenForReading(path, &file); !st.ok()) return st;
  lex::LineReader reader(file);
  if (absl::Status st = lex::ReadHeaderLine(reader, path); !st.ok()) return st;
  std::vector<std::string> header;
  for (std::string_view f : lex::SplitFields(reader.text())) header.emplace_back(f);
  const int64_t header_line = reader.line_number();
  if (header.empty() || header[0] != "iteration") {
    return lex::FieldError(path, header_line, 0, "", "an eval curves header starts with \"iteration\"");
  }
  int mean = -1, low = -1, high = -1;
  const std::string m(metric.data(), metric.size());
  for (size_t c = 0; c < header.size(); ++c) {
    if (header[c] == m + "_mean") mean = static_cast<int>(c);
    if (header[c] == m + "_ci_low") low = static_cast<int>(c);
    if (header[c] == m + "_ci_high") high = static_cast<int>(c);
  }
  if (mean < 0) {
    return lex::FieldError(path, header_line, 0, "",
                           absl::StrCat("no column ", m, "_mean (metrics: ",
                                        absl::StrJoin(CurveMetrics(header), ", "), ")"));
  }
  const bool band = low >= 0 && high >= 0;
  Curve curve;
  std::vector<std::string_view> fields;
  bool any = false;
  while (reader.Next()) {
    lex::SplitFieldsInto(reader.text(), &fields);
    if (absl::Status st = lex::CheckFieldCount(path, reader.line_number(), fields, header); !st.ok()) {
      return st;
    }
    auto value = [&](int c, std::vector<double>* out) -> absl::Status {
      double v = 0;
      if (auto error = lex::ParseFiniteDouble(fields[static_cast<size_t>(c)], &v)) {
        return lex::FieldError(path, reader.line_number(), static_cast<size_t>(c),
                               header[static_cast<size_t>(c)], *error);
      }
      out->push_back(v);
      return absl::OkStatus();
    };
    if (absl::Status st = value(0, &curve.x); !st.ok()) return st;
    if (absl::Status st = value(mean, &curve.mean); !st.ok()) return st;
    if (band) {
      if (absl::Status st = value(low, &curve.lower); !st.ok()) return st;
      if (absl::Status st = value(high, &curve.upper); !st.ok()) return st;
    }
    any = true;
  }
  if (absl::Status st = lex::EndOfDataRows(reader, path, any); !st.ok()) return st;
  return curve;
}

}  // namespace crirl::formats
