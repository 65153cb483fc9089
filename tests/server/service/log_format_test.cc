// server/service/log_format: the JSON log line's message escaping and the
// --log-format choice.
#include "server/service/log_format.h"

#include <string>

#include <nlohmann/json.hpp>

#include "absl/status/status.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/status_matchers.h"

namespace crirl::service {
namespace {

using ::crirl::testutil::StatusIs;
using ::testing::HasSubstr;

TEST(JsonEscape, QuotesBackslashesAndLineBreaksAreEscapedByName) {
  EXPECT_EQ(JsonEscape("say \"hi\"\\n\n\r\t"), "say \\\"hi\\\"\\\\n\\n\\r\\t");
}

TEST(JsonEscape, OtherControlBytesAndDelAreUnicodeEscapes) {
  EXPECT_EQ(JsonEscape(std::string("a\x01" "b\x1b[31m\x7f", 9)), "a\\u0001b\\u001b[31m\\u007f");
  EXPECT_EQ(JsonEscape(std::string("\0", 1)), "\\u0000");
}

TEST(JsonEscape, PrintableAndUtf8BytesPassThrough) {
  EXPECT_EQ(JsonEscape("job 7: ok"), "job 7: ok");
  EXPECT_EQ(JsonEscape("\xc3\xa9t\xc3\xa9"), "\xc3\xa9t\xc3\xa9");
}

TEST(JsonEscape, EveryByteBelow0x80MakesAValidJsonString) {
  std::string all;
  for (int c = 0; c < 0x80; ++c) all.push_back(static_cast<char>(c));
  const nlohmann::json parsed = nlohmann::json::parse("\"" + JsonEscape(all) + "\"");
  EXPECT_EQ(parsed.get<std::string>(), all);
}

TEST(ConfigureLogging, AFormatOtherThanTextOrJsonIsInvalidNamingTheFlag) {
  EXPECT_THAT(ConfigureLogging("crirl_test", "xml"),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("\"xml\" is not text or json")));
  EXPECT_THAT(ConfigureLogging("crirl_test", ""),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("--log-format: \"\" is not")));
}

}  // namespace
}  // namespace crirl::service
