// The spellings of an enum written once: one {value, name} table serves its
// ...Name function, its Parse... function and the parse error's list of the
// valid names.
#ifndef CRIRL_CORE_BASE_ENUM_NAMES_H_
#define CRIRL_CORE_BASE_ENUM_NAMES_H_

#include <cstddef>
#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"

namespace crirl {

template <typename Enum>
struct EnumName {
  Enum value;
  std::string_view name;
};

// The name of `value` in `table`; `fallback` for a value it lacks.
template <typename Enum, size_t N>
std::string_view NameIn(const EnumName<Enum> (&table)[N], Enum value,
                        std::string_view fallback) {
  for (const EnumName<Enum>& e : table) {
    if (e.value == value) return e.name;
  }
  return fallback;
}

// The value `table` names `name`; otherwise InvalidArgument
// "<unknown><quote><name><quote> (expected a, b or c)", the names in table
// order, e.g. unknown = "solver: unknown solver path ", quote = '\''.
template <typename Enum, size_t N>
absl::StatusOr<Enum> ParseIn(const EnumName<Enum> (&table)[N], std::string_view name,
                             std::string_view unknown, char quote) {
  std::string expected;
  for (size_t i = 0; i < N; ++i) {
    if (table[i].name == name) return table[i].value;
    const std::string_view separator = i == 0 ? "" : i + 1 == N ? " or " : ", ";
    absl::StrAppend(&expected, std::string(separator), std::string(table[i].name));
  }
  const std::string q(1, quote);
  return absl::InvalidArgumentError(absl::StrCat(std::string(unknown), q, std::string(name), q,
                                                 " (expected ", expected, ")"));
}

}  // namespace crirl

#endif  // CRIRL_CORE_BASE_ENUM_NAMES_H_
