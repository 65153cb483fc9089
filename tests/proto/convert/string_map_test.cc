// The bounds on labels and metadata: each refusal names the field, the entry
// and the bound; maps at the bounds pass.
#include "proto/convert/string_map.h"

#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/status_matchers.h"

namespace crirl::convert {
namespace {

using ::crirl::testutil::StatusIs;
using ::testing::HasSubstr;
using Map = google::protobuf::Map<std::string, std::string>;

TEST(ValidateStringMap, MapsAtEveryBoundPass) {
  Map empty;
  EXPECT_TRUE(ValidateStringMap(empty, "spec.labels").ok());
  Map full;
  // 64 entries of 2-byte keys and 250-byte values: 16128 bytes in all.
  for (int i = 0; i < kMaxStringMapEntries; ++i) {
    full[std::string(1, static_cast<char>('0' + i / 10)) + std::to_string(i % 10)] =
        std::string(250, 'v');
  }
  EXPECT_TRUE(ValidateStringMap(full, "spec.labels").ok());
  Map widest;
  widest[std::string(kMaxStringMapKeyBytes, 'k')] = std::string(kMaxStringMapValueBytes, 'v');
  EXPECT_TRUE(ValidateStringMap(widest, "header.metadata").ok());
}

TEST(ValidateStringMap, TooManyEntriesNameTheFieldAndTheBound) {
  Map m;
  for (int i = 0; i <= kMaxStringMapEntries; ++i) m["k" + std::to_string(i)] = "v";
  const absl::Status st = ValidateStringMap(m, "spec.labels");
  EXPECT_THAT(st, StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_EQ(st.message(), "spec.labels: 65 entries, at most 64");
}

TEST(ValidateStringMap, LongValueNamesItsKey) {
  Map m;
  m["owner"] = "me";
  m["notes"] = std::string(kMaxStringMapValueBytes + 1, 'x');
  EXPECT_EQ(ValidateStringMap(m, "spec.labels").message(),
            "spec.labels[\"notes\"]: 1025 bytes, at most 1024");
}

TEST(ValidateStringMap, LongKeysAreRefusedAndQuotedSafely) {
  Map long_key;
  long_key[std::string(kMaxStringMapKeyBytes + 1, '\n')] = "v";
  const std::string message(ValidateStringMap(long_key, "header.metadata").message());
  EXPECT_THAT(message, HasSubstr("header.metadata: key \"\\n\\n"));
  EXPECT_THAT(message, HasSubstr("...\" has 129 bytes, at most 128"));
  EXPECT_EQ(message.find('\n'), std::string::npos) << "no raw control bytes in the message";
  Map empty_key;  // accepted before the bounds, and still
  empty_key[""] = "v";
  EXPECT_TRUE(ValidateStringMap(empty_key, "spec.labels").ok());
}

TEST(ValidateStringMap, TotalSizeIsBounded) {
  Map m;
  for (int i = 0; i < 20; ++i) m["k" + std::to_string(100 + i)] = std::string(1000, 'v');
  EXPECT_EQ(ValidateStringMap(m, "spec.labels").message(),
            "spec.labels: 20080 bytes of keys and values, at most 16384");
}

}  // namespace
}  // namespace crirl::convert
