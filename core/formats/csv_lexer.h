// The CSV lexer shared by the finite (csv.cc) and continuous
// (continuous_csv.cc) readers and writers, so both follow one set of rules
// (core/formats/csv.h): trimmed fields, '#' comments, BOM, CRLF, error messages
// "<source>:<line>:<column> (<name>): <what>", shortest round-trip doubles.
// Internal to core/formats.
#ifndef CRIRL_CORE_FORMATS_CSV_LEXER_H_
#define CRIRL_CORE_FORMATS_CSV_LEXER_H_

#include <algorithm>
#include <array>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <istream>
#include <limits>
#include <optional>
#include <ostream>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/escaping.h"
#include "absl/strings/str_cat.h"

namespace crirl::formats::csv_internal {

// ---------------------------------------------------------------------------
// Lexing.

// Debian's abseil has its own absl::string_view (not std::string_view);
// StrCat and friends only take the former.
inline absl::string_view Av(std::string_view s) { return absl::string_view(s.data(), s.size()); }

constexpr std::string_view kWhitespace = " \t\r\v\f";

inline bool IsWhitespace(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f';
}

// s without the kWhitespace around it. (A loop rather than
// find_first_not_of(kWhitespace), which calls memchr over the set for every
// character: Trim runs on every field of every row.)
inline std::string_view Trim(std::string_view s) {
  size_t begin = 0, end = s.size();
  while (begin < end && IsWhitespace(s[begin])) ++begin;
  if (begin == end) return {};
  while (IsWhitespace(s[end - 1])) --end;
  return s.substr(begin, end - begin);
}

// Yields the non-blank, non-comment lines of a stream, trimmed, with their
// 1-based physical line numbers. One line buffer is reused, so reading
// allocates nothing per line once it is as long as the longest line.
// Over text in memory (the string_view constructor) the lines are views into
// it: nothing is copied, and the lines are the same as std::getline would
// give over that text.
class LineReader {
 public:
  explicit LineReader(std::istream& in) : in_(&in) {}
  explicit LineReader(std::string_view text) : rest_(text) {}

  // Advances to the next content line; false at end of input (or on a read
  // error, which status() then reports).
  bool Next() {
    std::string_view line;
    while (NextPhysical(&line)) {
      ++line_number_;
      std::string_view view = line;
      if (line_number_ == 1 && view.substr(0, 3) == "\xEF\xBB\xBF") {
        view.remove_prefix(3);  // UTF-8 byte-order mark
      }
      view = Trim(view);
      if (view.empty() || view.front() == '#') continue;
      text_ = view;
      return true;
    }
    return false;
  }

  int64_t line_number() const { return line_number_; }
  std::string_view text() const { return text_; }
  // Over text in memory: the bytes not read yet.
  std::string_view rest() const { return rest_; }

  absl::Status status(std::string_view source) const {
    if (in_ != nullptr && in_->bad()) {
      return absl::DataLossError(
          absl::StrCat(Av(source), ":", line_number_ + 1, ": read error"));
    }
    return absl::OkStatus();
  }

 private:
  bool NextPhysical(std::string_view* line) {
    if (in_ != nullptr) {
      if (!std::getline(*in_, buffer_)) return false;
      *line = buffer_;
      return true;
    }
    if (rest_.empty()) return false;
    const void* newline = std::memchr(rest_.data(), '\n', rest_.size());
    const size_t length = newline == nullptr
                              ? rest_.size()
                              : static_cast<size_t>(static_cast<const char*>(newline) - rest_.data());
    *line = rest_.substr(0, length);
    rest_.remove_prefix(std::min(rest_.size(), length + 1));
    return true;
  }

  std::istream* in_ = nullptr;  // null: reading `rest_`
  std::string_view rest_;
  std::string buffer_;
  std::string_view text_;
  int64_t line_number_ = 0;
};

// Splits a line at ',' and trims every field, into `fields` (cleared
// first; reusing one vector across lines allocates nothing per line).
// (One pass over the bytes: fields are short, so a memchr per field costs
// more than it saves.)
inline void SplitFieldsInto(std::string_view line, std::vector<std::string_view>* fields) {
  fields->clear();
  size_t start = 0;
  for (size_t i = 0; i < line.size(); ++i) {
    if (line[i] != ',') continue;
    fields->push_back(Trim(line.substr(start, i - start)));
    start = i + 1;
  }
  fields->push_back(Trim(line.substr(start)));
}

inline std::vector<std::string_view> SplitFields(std::string_view line) {
  std::vector<std::string_view> fields;
  SplitFieldsInto(line, &fields);
  return fields;
}

// `"text"` for messages: escaped, and shortened when long.
inline std::string Quote(std::string_view text) {
  constexpr size_t kMax = 40;
  if (text.size() > kMax) {
    return absl::StrCat("\"", absl::CHexEscape(Av(text.substr(0, kMax))), "...\"");
  }
  return absl::StrCat("\"", absl::CHexEscape(Av(text)), "\"");
}

// "<source>:<line>:<column> (<name>): <what>"; `column` is 0-based here and
// printed 1-based; the name part is left out when `name` is empty.
inline absl::Status FieldError(std::string_view source, int64_t line, size_t column,
                        std::string_view name, std::string_view what) {
  if (name.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat(Av(source), ":", line, ":", column + 1, ": ", Av(what)));
  }
  return absl::InvalidArgumentError(absl::StrCat(
      Av(source), ":", line, ":", column + 1, " (", Av(name), "): ", Av(what)));
}

inline absl::Status FileError(std::string_view source, std::string_view what) {
  return absl::InvalidArgumentError(absl::StrCat(Av(source), ": ", Av(what)));
}

// Advances `reader` to the first content line (the header): the read
// error, or FileError "no data rows (the file is empty)" when there is none.
inline absl::Status ReadHeaderLine(LineReader& reader, std::string_view source) {
  if (reader.Next()) return absl::OkStatus();
  if (absl::Status st = reader.status(source); !st.ok()) return st;
  return FileError(source, "no data rows (the file is empty)");
}

// After a header's data rows: the read error, or FileError "no data rows
// (only a header)" when there were none.
inline absl::Status EndOfDataRows(LineReader& reader, std::string_view source, bool any_rows) {
  if (absl::Status st = reader.status(source); !st.ok()) return st;
  if (!any_rows) return FileError(source, "no data rows (only a header)");
  return absl::OkStatus();
}

// Parses a decimal integer (optional sign). On failure returns the reason.
inline std::optional<std::string> ParseInt64(std::string_view text, int64_t* value) {
  std::string_view digits = text;
  if (digits.size() > 1 && digits.front() == '+' && digits[1] != '-') {
    digits.remove_prefix(1);
  }
  const char* end = digits.data() + digits.size();
  const auto [ptr, ec] = std::from_chars(digits.data(), end, *value);
  if (ec == std::errc::result_out_of_range) {
    return absl::StrCat(Quote(text), " is out of range for an integer");
  }
  if (ec != std::errc() || ptr != end) {
    return absl::StrCat(Quote(text), " is not an integer");
  }
  return std::nullopt;
}

inline std::optional<std::string> ParseInt32(std::string_view text, int32_t* value) {
  int64_t wide = 0;
  if (auto error = ParseInt64(text, &wide)) return error;
  if (wide < std::numeric_limits<int32_t>::min() ||
      wide > std::numeric_limits<int32_t>::max()) {
    return absl::StrCat(Quote(text), " is out of range for a 32-bit integer");
  }
  *value = static_cast<int32_t>(wide);
  return std::nullopt;
}

// Parses a finite real number. On failure returns the reason.
inline std::optional<std::string> ParseFiniteDouble(std::string_view text,
                                             double* value) {
  std::string_view digits = text;
  if (digits.size() > 1 && digits.front() == '+' && digits[1] != '-') {
    digits.remove_prefix(1);
  }
  const char* end = digits.data() + digits.size();
  const auto [ptr, ec] =
      std::from_chars(digits.data(), end, *value, std::chars_format::general);
  if (ec == std::errc::result_out_of_range && ptr == end) {
    return absl::StrCat(Quote(text), " is out of the range of a double");
  }
  if (ec != std::errc() || ptr != end) {
    return absl::StrCat(Quote(text), " is not a number");
  }
  if (!std::isfinite(*value)) {
    return absl::StrCat(Quote(text), " is not a finite number");
  }
  return std::nullopt;
}

// Checks that a data row has exactly `header.size()` fields.
inline absl::Status CheckFieldCount(std::string_view source, int64_t line,
                             const std::vector<std::string_view>& fields,
                             const std::vector<std::string>& header) {
  if (fields.size() < header.size()) {
    return FieldError(source, line, fields.size(), header[fields.size()],
                      absl::StrCat("missing field: the row has ", fields.size(),
                                   " fields but the header has ", header.size()));
  }
  if (fields.size() > header.size()) {
    return FieldError(source, line, header.size(), "",
                      absl::StrCat("extra field: the row has ", fields.size(),
                                   " fields but the header has ", header.size()));
  }
  return absl::OkStatus();
}

// ---------------------------------------------------------------------------
// Formatting.

// Shortest representation that reads back bit-identically.
inline void AppendDouble(double value, std::string* out) {
  std::array<char, 32> buffer;
  const auto result = std::to_chars(buffer.data(), buffer.data() + buffer.size(), value);
  out->append(buffer.data(), result.ptr);
}

// Accumulates output and writes it to a stream in chunks.
class ChunkedWriter {
 public:
  explicit ChunkedWriter(std::ostream& out) : out_(out) {}
  std::string* buffer() { return &buffer_; }
  void MaybeFlush() {
    if (buffer_.size() >= (1 << 16)) Flush();
  }
  absl::Status Finish() {
    Flush();
    out_.flush();
    if (!out_.good()) return absl::InternalError("writing the CSV output failed");
    return absl::OkStatus();
  }

 private:
  void Flush() {
    out_.write(buffer_.data(), static_cast<std::streamsize>(buffer_.size()));
    buffer_.clear();
  }
  std::ostream& out_;
  std::string buffer_;
};

// ---------------------------------------------------------------------------
// Files.

// Opens `file` on `path` in `mode`; NotFound "cannot open <path><purpose>:
// <the OS's reason>" when it cannot.
template <typename FileStream>
absl::Status OpenStream(const std::string& path, std::ios::openmode mode,
                        std::string_view purpose, FileStream* file) {
  errno = 0;
  file->open(path, mode);
  if (!file->is_open()) {
    const int saved = errno;
    return absl::NotFoundError(absl::StrCat("cannot open ", path, Av(purpose), ": ",
                                            saved != 0 ? std::strerror(saved) : "failed"));
  }
  return absl::OkStatus();
}

inline absl::Status OpenForReading(const std::string& path, std::ifstream* file) {
  std::error_code error;
  if (std::filesystem::is_directory(path, error)) {
    return absl::NotFoundError(absl::StrCat("cannot open ", path, ": it is a directory"));
  }
  return OpenStream(path, std::ios::in | std::ios::binary, "", file);
}

// The file form of a stream reader: opens `path` (OpenForReading) and
// returns read(stream).
template <typename ReadFn>
auto ReadFile(const std::string& path, ReadFn read)
    -> decltype(read(std::declval<std::istream&>())) {
  std::ifstream file;
  if (absl::Status st = OpenForReading(path, &file); !st.ok()) return st;
  return read(file);
}

// `status` with "<source>: " before its message; OK stays OK.
inline absl::Status PrefixSource(std::string_view source, const absl::Status& status) {
  if (status.ok()) return status;
  return absl::Status(status.code(), absl::StrCat(Av(source), ": ", status.message()));
}

// `dataset` once validate(dataset) passes; otherwise its error with
// "<source>: " before the message (PrefixSource).
template <typename Dataset, typename Validate>
absl::StatusOr<Dataset> Validated(std::string_view source, Dataset dataset,
                                  const Validate& validate) {
  if (absl::Status st = validate(dataset); !st.ok()) return PrefixSource(source, st);
  return std::move(dataset);
}

// Opens `path` for writing (truncated, binary); NotFound with the OS's
// reason when it cannot.
inline absl::Status OpenForWriting(const std::string& path, std::ofstream* file) {
  return OpenStream(path, std::ios::out | std::ios::binary | std::ios::trunc, " for writing", file);
}

template <typename WriteFn>
absl::Status WriteFile(const std::string& path, WriteFn write) {
  std::ofstream file;
  if (absl::Status st = OpenForWriting(path, &file); !st.ok()) return st;
  absl::Status status = write(file);
  if (!status.ok()) {
    if (status.code() == absl::StatusCode::kInternal) {
      return absl::InternalError(absl::StrCat(path, ": ", status.message()));
    }
    return status;
  }
  file.close();
  if (file.fail()) return absl::InternalError(absl::StrCat("closing ", path, " failed"));
  return absl::OkStatus();
}

// True if a header cell looks like a number (a hint that the header is missing).
inline bool LooksNumeric(std::string_view text) {
  return !text.empty() && (std::isdigit(static_cast<unsigned char>(text.front())) ||
                           text.front() == '-' || text.front() == '+' || text.front() == '.');
}

}  // namespace crirl::formats::csv_internal

#endif  // CRIRL_CORE_FORMATS_CSV_LEXER_H_
