// Client-supplied strings on their way into a log line: capped and escaped,
// so a 1 MiB id costs a few hundred bytes of log and a newline or an escape
// sequence in an id cannot forge or garble a line.
#ifndef CRIRL_SERVER_JOBS_SAFE_LOG_H_
#define CRIRL_SERVER_JOBS_SAFE_LOG_H_

#include <cstddef>
#include <string>

#include "absl/strings/str_cat.h"
#include "absl/strings/string_view.h"

namespace crirl::jobs {

// Appends `s` to `out` with \n, \r, \t, \" and \\ escaped by name and
// every other byte passed to `append_byte(u, out)`, which escapes what its
// format needs (SafeForLog, JSON strings).
template <typename AppendByte>
void AppendEscaped(absl::string_view s, std::string* out, AppendByte append_byte) {
  for (const char c : s) {
    switch (c) {
      case '\n': *out += "\\n"; break;
      case '\r': *out += "\\r"; break;
      case '\t': *out += "\\t"; break;
      case '"': *out += "\\\""; break;
      case '\\': *out += "\\\\"; break;
      default: append_byte(static_cast<unsigned char>(c), out);
    }
  }
}

// The first `max_bytes` bytes of `s` with control characters, double
// quotes, backslashes and non-ASCII bytes C-escaped (\n, \", \x1b, ...),
// and "...(N bytes)" when cut.
inline std::string SafeForLog(absl::string_view s, size_t max_bytes = 128) {
  const bool cut = s.size() > max_bytes;
  const absl::string_view kept = cut ? s.substr(0, max_bytes) : s;
  std::string out;
  out.reserve(kept.size() + 8);
  AppendEscaped(kept, &out, [](unsigned char u, std::string* dest) {
    static constexpr char kHex[] = "0123456789abcdef";
    if (u < 0x20 || u >= 0x7f) {
      *dest += "\\x";
      dest->push_back(kHex[u >> 4]);
      dest->push_back(kHex[u & 0xf]);
    } else {
      dest->push_back(static_cast<char>(u));
    }
  });
  if (cut) absl::StrAppend(&out, "...(", s.size(), " bytes)");
  return out;
}

}  // namespace crirl::jobs

#endif  // CRIRL_SERVER_JOBS_SAFE_LOG_H_
