#include "core/formats/npy.h"

#include <algorithm>
#include <bit>
#include <charconv>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace crirl::formats {
namespace {

constexpr std::string_view kMagic = "\x93NUMPY";

absl::string_view Av(std::string_view s) { return absl::string_view(s.data(), s.size()); }

// The value of `key` in the header dict, as raw text up to the next
// top-level ',' or '}' (a tuple counts as one value).
std::optional<std::string_view> DictValue(std::string_view header, std::string_view key) {
  for (const char quote : {'\'', '"'}) {
    const std::string needle = std::string(1, quote) + std::string(key) + std::string(1, quote);
    size_t pos = header.find(needle);
    if (pos == std::string_view::npos) continue;
    pos = header.find(':', pos + needle.size());
    if (pos == std::string_view::npos) return std::nullopt;
    ++pos;
    while (pos < header.size() && header[pos] == ' ') ++pos;
    size_t end = pos;
    int depth = 0;
    while (end < header.size()) {
      const char c = header[end];
      if (c == '(' || c == '[') ++depth;
      if (c == ')' || c == ']') --depth;
      if (depth == 0 && (c == ',' || c == '}')) break;
      ++end;
    }
    if (depth > 0 && end < header.size()) ++end;
    return header.substr(pos, end - pos);
  }
  return std::nullopt;
}

template <typename T>
T Load(const char* p, bool swap) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  if (swap && sizeof(T) > 1) {
    unsigned char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    std::reverse(b, b + sizeof(T));
    std::memcpy(&v, b, sizeof(T));
  }
  return v;
}

}  // namespace

absl::StatusOr<NumericArray> ParseNpy(std::string_view bytes, const std::string& label) {
  auto bad = [&](std::string_view what) {
    return absl::InvalidArgumentError(absl::StrCat(label, ": ", Av(what)));
  };
  if (bytes.size() < 10 || bytes.substr(0, kMagic.size()) != kMagic) return bad("not a .npy array (bad magic)");
  const int major = static_cast<unsigned char>(bytes[6]);
  size_t header_len = 0, offset = 0;
  if (major == 1) {
    header_len = static_cast<unsigned char>(bytes[8]) | (static_cast<unsigned char>(bytes[9]) << 8);
    offset = 10;
  } else if (major == 2 || major == 3) {
    if (bytes.size() < 12) return bad("truncated .npy header");
    header_len = 0;
    for (int i = 0; i < 4; ++i) header_len |= static_cast<size_t>(static_cast<unsigned char>(bytes[8 + i])) << (8 * i);
    offset = 12;
  } else {
    return bad(absl::StrCat(".npy version ", major, " is not supported"));
  }
  if (bytes.size() < offset + header_len) return bad("truncated .npy header");
  const std::string_view header = bytes.substr(offset, header_len);
  const std::string_view data = bytes.substr(offset + header_len);

  std::optional<std::string_view> descr = DictValue(header, "descr");
  std::optional<std::string_view> fortran = DictValue(header, "fortran_order");
  std::optional<std::string_view> shape_text = DictValue(header, "shape");
  if (!descr || !fortran || !shape_text) return bad("the .npy header lacks descr, fortran_order or shape");
  std::string_view d = *descr;
  if (d.size() < 2 || (d.front() != '\'' && d.front() != '"')) {
    return bad(absl::StrCat("structured dtype ", Av(d), " (crirl reads plain numeric arrays)"));
  }
  d = d.substr(1, d.size() - 2);
  if (d.size() < 2) return bad(absl::StrCat("dtype '", Av(d), "' is not supported"));
  const char order = d[0];
  const char kind = d[1];
  int size = 0;
  std::from_chars(d.data() + 2, d.data() + d.size(), size);
  if (kind == 'O') return bad("an object array (pickled Python objects), not numbers");
  const bool swap = (order == '>') == (std::endian::native == std::endian::little);
  const bool ok_kind = (kind == 'b' && size == 1) || ((kind == 'i' || kind == 'u') && (size == 1 || size == 2 || size == 4 || size == 8)) ||
                       (kind == 'f' && (size == 4 || size == 8));
  if (!ok_kind || (order != '<' && order != '>' && order != '|' && order != '=')) {
    return bad(absl::StrCat("dtype '", Av(d), "' is not supported (booleans, integers, float32, float64)"));
  }
  const bool fortran_order = *fortran == "True";

  // shape: "(3, 4)", "(3,)", "()".
  std::string_view s = *shape_text;
  if (s.size() < 2 || s.front() != '(' || s.back() != ')') return bad(absl::StrCat("bad shape ", Av(s)));
  s = s.substr(1, s.size() - 2);
  NumericArray a;
  while (!s.empty()) {
    while (!s.empty() && (s.front() == ' ' || s.front() == ',')) s.remove_prefix(1);
    if (s.empty()) break;
    int64_t dim = 0;
    auto r = std::from_chars(s.data(), s.data() + s.size(), dim);
    if (r.ec != std::errc() || dim < 0) return bad(absl::StrCat("bad shape (", Av(*shape_text), ")"));
    a.shape.push_back(dim);
    s.remove_prefix(r.ptr - s.data());
  }
  if (a.shape.empty() || a.shape.size() > 2) {
    return bad(absl::StrCat("rank ", a.shape.size(), " array; crirl reads one row per step (rank 1 or 2)"));
  }
  const int64_t rows = a.shape[0], cols = a.shape.size() == 2 ? a.shape[1] : 1;
  if (cols > 0 && rows > std::numeric_limits<int64_t>::max() / cols / 8) return bad("array too large");
  const size_t count = static_cast<size_t>(rows * cols);
  if (data.size() < count * size) {
    return bad(absl::StrCat("truncated data: ", data.size(), " bytes for ", count, " values of ", size, " bytes"));
  }
  a.integral = kind != 'f';
  a.values.resize(count);
  for (size_t i = 0; i < count; ++i) {
    const char* p = data.data() + i * size;
    double v = 0;
    switch (kind) {
      case 'b': v = *p != 0 ? 1.0 : 0.0; break;
      case 'i':
        v = size == 1 ? Load<int8_t>(p, swap) : size == 2 ? Load<int16_t>(p, swap)
          : size == 4 ? Load<int32_t>(p, swap) : static_cast<double>(Load<int64_t>(p, swap));
        break;
      case 'u':
        v = size == 1 ? Load<uint8_t>(p, swap) : size == 2 ? Load<uint16_t>(p, swap)
          : size == 4 ? Load<uint32_t>(p, swap) : static_cast<double>(Load<uint64_t>(p, swap));
        break;
      default: v = size == 4 ? Load<float>(p, swap) : Load<double>(p, swap);
    }
    // Fortran order stores column by column; we keep rows.
    const size_t dest = fortran_order && a.shape.size() == 2 ? (i % rows) * cols + i / rows : i;
    a.values[dest] = v;
  }
  return a;
}

std::string SerializeNpy(const NumericArray& array, bool as_bool) {
  const std::string descr = as_bool ? "|b1" : array.integral ? "<i8" : "<f8";
  const std::string shape = array.shape.size() == 1 ? absl::StrCat("(", array.shape[0], ",)")
                                                    : absl::StrCat("(", absl::StrJoin(array.shape, ", "), ")");
  std::string header = absl::StrCat("{'descr': '", descr, "', 'fortran_order': False, 'shape': ", shape, ", }");
  // Pad so that magic + len + header + '\n' is a multiple of 64.
  const size_t total = kMagic.size() + 4 + header.size() + 1;
  header.append((64 - total % 64) % 64, ' ');
  header.push_back('\n');
  std::string out(kMagic);
  out.push_back('\x01');
  out.push_back('\x00');
  out.push_back(static_cast<char>(header.size() & 0xff));
  out.push_back(static_cast<char>(header.size() >> 8));
  out += header;
  for (const double v : array.values) {
    char buf[8];
    if (as_bool) {
      out.push_back(v != 0 ? '\x01' : '\x00');
      continue;
    }
    if (array.integral) {
      const int64_t x = static_cast<int64_t>(v);
      std::memcpy(buf, &x, 8);
    } else {
      std::memcpy(buf, &v, 8);
    }
    if constexpr (std::endian::native == std::endian::big) std::reverse(buf, buf + 8);
    out.append(buf, 8);
  }
  return out;
}

}  // namespace crirl::formats
