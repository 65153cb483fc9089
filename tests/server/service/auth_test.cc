// server/service/auth: bearer tokens and tenants from a tokens file.
#include "server/service/auth.h"

#include <fstream>
#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/status_matchers.h"
#include "tests/support/temp_dir.h"

namespace crirl::service {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

void WriteFile(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
}

TEST(TokenAuthenticator, TenantsRolesAndRefusals) {
  testutil::TempDir dir("crirl_auth_test");
  WriteFile(dir.File("tokens"),
            "# tenants\n\ntoken-a-0123456789 a\ntoken-b-0123456789 b user\n"
            "token-ops-0123456789 ops admin\n");
  auto auth = TokenAuthenticator::FromFile(dir.File("tokens"));
  ASSERT_TRUE(auth.ok()) << auth.status();
  EXPECT_EQ((*auth)->size(), 3);
  absl::StatusOr<Principal> a = (*auth)->Authenticate("Bearer token-a-0123456789");
  ASSERT_TRUE(a.ok()) << a.status();
  EXPECT_EQ(a->tenant, "a");
  EXPECT_FALSE(a->admin);
  absl::StatusOr<Principal> ops = (*auth)->Authenticate("Bearer token-ops-0123456789");
  ASSERT_TRUE(ops.ok()) << ops.status();
  EXPECT_TRUE(ops->admin);
  for (const char* wrong : {"", "Bearer ", "Bearer token-c-0123456789", "token-a-0123456789",
                            "Basic token-a-0123456789"}) {
    const absl::Status st = (*auth)->Authenticate(wrong).status();
    EXPECT_EQ(st.code(), absl::StatusCode::kUnauthenticated) << wrong;
    EXPECT_THAT(std::string(st.message()), Not(HasSubstr("token-c"))) << "echoes the token";
  }
}

TEST(TokenAuthenticator, ReloadKeepsTheOldTokensWhenTheFileIsInvalid) {
  testutil::TempDir dir("crirl_auth_test");
  WriteFile(dir.File("tokens"), "token-a-0123456789 a\n");
  auto auth = TokenAuthenticator::FromFile(dir.File("tokens"));
  ASSERT_TRUE(auth.ok()) << auth.status();
  WriteFile(dir.File("tokens"), "token-a-0123456789 a superuser\n");
  testutil::ExpectInvalid((*auth)->Reload(), ":1");
  EXPECT_TRUE((*auth)->Authenticate("Bearer token-a-0123456789").ok());
  WriteFile(dir.File("tokens"), "token-b-0123456789 b\n");
  ASSERT_TRUE((*auth)->Reload().ok());
  EXPECT_FALSE((*auth)->Authenticate("Bearer token-a-0123456789").ok());
  EXPECT_TRUE((*auth)->Authenticate("Bearer token-b-0123456789").ok());
}

TEST(TokenAuthenticator, RepeatedTokenNamesTheLine) {
  testutil::TempDir dir("crirl_auth_test");
  WriteFile(dir.File("tokens"), "token-a-0123456789 a\ntoken-a-0123456789 b\n");
  testutil::ExpectInvalid(TokenAuthenticator::FromFile(dir.File("tokens")).status(), ":2");
  const absl::Status missing = TokenAuthenticator::FromFile(dir.File("missing")).status();
  EXPECT_EQ(missing.code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(std::string(missing.message()), HasSubstr("--auth-tokens-file: cannot read"));
  WriteFile(dir.File("empty"), "# nobody\n");
  testutil::ExpectInvalid(TokenAuthenticator::FromFile(dir.File("empty")).status(),
                          "has no tokens");
}

}  // namespace
}  // namespace crirl::service
