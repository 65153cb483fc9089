#include "core/formats/whole_file.h"

#include <fstream>
#include <iterator>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "tests/support/status_matchers.h"
#include "tests/support/temp_dir.h"

namespace crirl::formats {
namespace {

using testutil::StatusIs;
using ::testing::Eq;

std::string Contents(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

TEST(WholeFile, WritesTheBytesAsTheyAreAndTruncatesALongerFile) {
  testutil::TempDir dir("whole_file");
  const std::string path = dir.File("out.bin");
  ASSERT_TRUE(WriteWholeFile(std::string(64, 'x'), path).ok());
  // A NUL, a CR LF and a byte above 0x7f: binary, no newline translation.
  const std::string bytes("a\0b\r\n\xff", 6);
  ASSERT_TRUE(WriteWholeFile(bytes, path).ok());
  EXPECT_EQ(Contents(path), bytes);
  ASSERT_TRUE(WriteWholeFile("", path).ok());
  EXPECT_EQ(Contents(path), "");
}

TEST(WholeFile, AnUncreatableFileIsNotFoundNamingThePath) {
  testutil::TempDir dir("whole_file");
  const std::string path = dir.File("missing/out.svg");
  EXPECT_THAT(WriteWholeFile("<svg/>", path),
              StatusIs(absl::StatusCode::kNotFound, Eq(path + ": cannot create")));
}

TEST(WholeFile, AFailedWriteIsInternalNamingThePath) {
  if (!std::ifstream("/dev/full")) GTEST_SKIP() << "no /dev/full on this machine";
  // /dev/full opens, and every write to it fails with ENOSPC.
  EXPECT_THAT(WriteWholeFile(std::string(1 << 16, 'x'), "/dev/full"),
              StatusIs(absl::StatusCode::kInternal, Eq("/dev/full: write failed")));
}

}  // namespace
}  // namespace crirl::formats
