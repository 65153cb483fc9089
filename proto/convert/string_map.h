// The bounds on the free-form string maps a client attaches (JobSpec.labels,
// DatasetHeader.metadata): every row of a listing carries them, so without a
// bound a few jobs could make every ListJobs response larger than any client
// accepts.
#ifndef CRIRL_PROTO_CONVERT_STRING_MAP_H_
#define CRIRL_PROTO_CONVERT_STRING_MAP_H_

#include <cstddef>
#include <string>

#include <google/protobuf/map.h>

#include "absl/status/status.h"

namespace crirl::convert {

constexpr int kMaxStringMapEntries = 64;
constexpr size_t kMaxStringMapKeyBytes = 128;
constexpr size_t kMaxStringMapValueBytes = 1024;
// Keys and values together.
constexpr size_t kMaxStringMapTotalBytes = 16 << 10;

// OK within the bounds above (an empty key is a key); else InvalidArgument
// naming `field` (e.g. "spec.labels" or "spec.labels[\"owner\"]") and the
// bound.
absl::Status ValidateStringMap(const google::protobuf::Map<std::string, std::string>& map,
                               const std::string& field);

}  // namespace crirl::convert

#endif  // CRIRL_PROTO_CONVERT_STRING_MAP_H_
