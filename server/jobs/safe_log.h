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

// The first `max_bytes` bytes of `s` with control characters, double
// quotes, backslashes and non-ASCII bytes C-escaped (\n, \", \x1b, ...),
// and "...(N bytes)" when cut.
inline std::string SafeForLog(absl::string_view s, size_t max_bytes = 128) {
  const bool cut = s.size() > max_bytes;
  const absl::string_view kept = cut ? s.substr(0, max_bytes) : s;
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out;
  out.reserve(kept.size() + 8);
  for (const char c : kept) {
    const auto u = static_cast<unsigned char>(c);
    switch (c) {
      case '\n': out += "\\n"; break;
      case '\r': out += "\\r"; break;
      case '\t': out += "\\t"; break;
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      default:
        if (u < 0x20 || u >= 0x7f) {
          out += "\\x";
          out.push_back(kHex[u >> 4]);
          out.push_back(kHex[u & 0xf]);
        } else {
          out.push_back(c);
        }
    }
  }
  if (cut) absl::StrAppend(&out, "...(", s.size(), " bytes)");
  return out;
}

}  // namespace crirl::jobs

#endif  // CRIRL_SERVER_JOBS_SAFE_LOG_H_
