// server/service/upload_stream: the integrity fields a client announces.
#include "server/service/upload_stream.h"

#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/status_matchers.h"

namespace crirl::service {
namespace {

const std::string kHex(64, 'a');

TEST(NormalizeSha256, PrefixAndLowerCase) {
  EXPECT_EQ(NormalizeSha256("ABC"), "sha256:abc");
  EXPECT_EQ(NormalizeSha256("SHA256:ABC"), "sha256:abc");
  EXPECT_EQ(NormalizeSha256("sha256:" + kHex), "sha256:" + kHex);
}

TEST(UploadIntegrity, HeaderThenTrailerEachFieldOnce) {
  UploadIntegrity u;
  ASSERT_TRUE(u.Announce("header", "SHA256:" + std::string(64, 'A'), false, 0).ok());
  EXPECT_EQ(u.sha256, "sha256:" + kHex);
  EXPECT_STREQ(u.sha256_field, "header");
  ASSERT_TRUE(u.Announce("trailer", "", true, 12).ok());
  EXPECT_TRUE(u.check_steps);
  EXPECT_EQ(u.steps, 12);
  EXPECT_STREQ(u.steps_field, "trailer");
  testutil::ExpectInvalid(u.Announce("trailer", kHex, false, 0),
                          "trailer.expected_sha256: already announced in the header");
  testutil::ExpectInvalid(u.Announce("trailer", "", true, 3),
                          "trailer.expected_num_steps: already announced in the trailer");
}

TEST(UploadIntegrity, MalformedValuesNameTheField) {
  UploadIntegrity u;
  testutil::ExpectInvalid(u.Announce("header", "sha256:xyz", false, 0),
                          "header.expected_sha256: not 64 hex digits");
  testutil::ExpectInvalid(u.Announce("trailer", "", true, 0),
                          "trailer.expected_num_steps: 0 must be >= 1");
  EXPECT_TRUE(u.sha256.empty());
  EXPECT_FALSE(u.check_steps);
}

}  // namespace
}  // namespace crirl::service
