// The tokens file: a file every user may write is refused; a reload counts
// in generation() and a removed token stops authenticating.
#include "server/service/auth.h"

#include <sys/stat.h>

#include <fstream>
#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/temp_dir.h"

namespace crirl::service {
namespace {

using ::testing::HasSubstr;

constexpr char kToken[] = "token-of-tenant-a-0123456789";

std::string WriteTokens(const testutil::TempDir& dir, const std::string& text, mode_t mode) {
  const std::string path = dir.File("tokens");
  std::ofstream(path) << text;
  chmod(path.c_str(), mode);
  return path;
}

TEST(TokenAuthenticator, AFileEveryUserMayWriteIsRefusedNamingTheFix) {
  testutil::TempDir dir;
  const std::string path = WriteTokens(dir, std::string(kToken) + " a\n", 0666);
  auto auth = TokenAuthenticator::FromFile(path);
  EXPECT_EQ(auth.status().code(), absl::StatusCode::kPermissionDenied);
  EXPECT_THAT(std::string(auth.status().message()),
              HasSubstr("is writable by every user (mode 0666)"));
  EXPECT_THAT(std::string(auth.status().message()), HasSubstr("chmod o-w"));
  chmod(path.c_str(), 0600);
  EXPECT_TRUE(TokenAuthenticator::FromFile(path).ok());
}

TEST(TokenAuthenticator, ReloadCountsGenerationsAndDropsRemovedTokens) {
  testutil::TempDir dir;
  const std::string path = WriteTokens(dir, std::string(kToken) + " a\n", 0600);
  auto auth = TokenAuthenticator::FromFile(path);
  ASSERT_TRUE(auth.ok()) << auth.status();
  const uint64_t first = (*auth)->generation();
  EXPECT_TRUE((*auth)->Authenticate(std::string("Bearer ") + kToken).ok());
  WriteTokens(dir, "another-token-of-tenant-b-000 b\n", 0600);
  ASSERT_TRUE((*auth)->Reload().ok());
  EXPECT_EQ((*auth)->generation(), first + 1);
  EXPECT_EQ((*auth)->Authenticate(std::string("Bearer ") + kToken).status().code(),
            absl::StatusCode::kUnauthenticated);
  // A bad file keeps the tokens in force and the generation.
  WriteTokens(dir, "short b\n", 0600);
  EXPECT_FALSE((*auth)->Reload().ok());
  EXPECT_EQ((*auth)->generation(), first + 1);
  EXPECT_TRUE((*auth)->Authenticate("Bearer another-token-of-tenant-b-000").ok());
}

}  // namespace
}  // namespace crirl::service
