#include "core/formats/curves_csv.h"

#include <algorithm>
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

absl::StatusOr<bool> IsExperimentFigureCsv(const std::string& path) {
  std::ifstream file;
  if (absl::Status st = lex::OpenForReading(path, &file); !st.ok()) return st;
  lex::LineReader reader(file);
  if (absl::Status st = lex::ReadHeaderLine(reader, path); !st.ok()) return st;
  const std::vector<std::string_view> header = lex::SplitFields(reader.text());
  return !header.empty() && header[0] == "series";
}

absl::StatusOr<std::vector<NamedCurve>> ReadExperimentFigure(const std::string& path) {
  std::ifstream file;
  if (absl::Status st = lex::OpenForReading(path, &file); !st.ok()) return st;
  lex::LineReader reader(file);
  if (absl::Status st = lex::ReadHeaderLine(reader, path); !st.ok()) return st;
  const std::vector<std::string> header = {"series", "x", "mean", "ci_low", "ci_high"};
  std::vector<std::string> got;
  for (std::string_view f : lex::SplitFields(reader.text())) got.emplace_back(f);
  if (got != header) {
    return lex::FieldError(path, reader.line_number(), 0, "",
                           "an experiment figure header is series,x,mean,ci_low,ci_high");
  }
  std::vector<NamedCurve> out;
  std::vector<std::string_view> fields;
  bool any = false;
  while (reader.Next()) {
    const std::string_view line = reader.text();
    const int64_t n = reader.line_number();
    // The label: "..." up to the next quote (experiment.cc writes labels
    // quoted and without quotes inside), or a bare field.
    std::string label;
    std::string_view rest;
    if (!line.empty() && line.front() == '"') {
      const size_t close = line.find('"', 1);
      if (close == std::string_view::npos) return lex::FieldError(path, n, 0, "series", "unterminated quote");
      label = std::string(line.substr(1, close - 1));
      rest = lex::Trim(line.substr(close + 1));
      if (rest.empty() || rest.front() != ',') {
        return lex::FieldError(path, n, 0, "series", "text after the closing quote");
      }
      rest.remove_prefix(1);
    } else {
      const size_t comma = line.find(',');
      label = std::string(lex::Trim(line.substr(0, comma)));
      rest = comma == std::string_view::npos ? std::string_view() : line.substr(comma + 1);
    }
    lex::SplitFieldsInto(rest, &fields);
    fields.insert(fields.begin(), std::string_view(label));
    if (absl::Status st = lex::CheckFieldCount(path, n, fields, header); !st.ok()) return st;
    double v[4];
    for (size_t c = 1; c < 5; ++c) {
      if (auto error = lex::ParseFiniteDouble(fields[c], &v[c - 1])) {
        return lex::FieldError(path, n, c, header[c], *error);
      }
    }
    auto it = std::find_if(out.begin(), out.end(), [&](const NamedCurve& c) { return c.name == label; });
    if (it == out.end()) {
      out.push_back({label, {}});
      it = out.end() - 1;
    }
    it->curve.x.push_back(v[0]);
    it->curve.mean.push_back(v[1]);
    it->curve.lower.push_back(v[2]);
    it->curve.upper.push_back(v[3]);
    any = true;
  }
  if (absl::Status st = lex::EndOfDataRows(reader, path, any); !st.ok()) return st;
  return out;
}

}  // namespace crirl::formats
