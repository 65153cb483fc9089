#include "proto/convert/string_map.h"

#include <algorithm>
#include <map>

#include "absl/strings/escaping.h"
#include "absl/strings/str_cat.h"
#include "proto/convert/field_error.h"

namespace crirl::convert {
namespace {

// The key as it goes into a message: C-escaped, at most 40 bytes of it.
std::string Quoted(const std::string& key) {
  const bool cut = key.size() > 40;
  return absl::StrCat("\"", absl::CEscape(key.substr(0, 40)), cut ? "...\"" : "\"");
}

}  // namespace

absl::Status ValidateStringMap(const google::protobuf::Map<std::string, std::string>& map,
                               const std::string& field) {
  if (map.size() > static_cast<size_t>(kMaxStringMapEntries)) {
    return Invalid(field,
                   absl::StrCat(map.size(), " entries, at most ", kMaxStringMapEntries));
  }
  // In key order, so the error names the same entry whatever the map's
  // iteration order.
  const std::map<std::string, std::string> sorted(map.begin(), map.end());
  size_t total = 0;
  for (const auto& [key, value] : sorted) {
    if (key.size() > kMaxStringMapKeyBytes) {
      return Invalid(field, absl::StrCat("key ", Quoted(key), " has ", key.size(),
                                         " bytes, at most ", kMaxStringMapKeyBytes));
    }
    if (value.size() > kMaxStringMapValueBytes) {
      return Invalid(absl::StrCat(field, "[", Quoted(key), "]"),
                     absl::StrCat(value.size(), " bytes, at most ", kMaxStringMapValueBytes));
    }
    total += key.size() + value.size();
  }
  if (total > kMaxStringMapTotalBytes) {
    return Invalid(field, absl::StrCat(total, " bytes of keys and values, at most ",
                                       kMaxStringMapTotalBytes));
  }
  return absl::OkStatus();
}

}  // namespace crirl::convert
