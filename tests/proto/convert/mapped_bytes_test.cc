// proto/convert/mapped_bytes: the upload content's buffer grows in its own
// mapping keeping its bytes, moves, clears for reuse, and refuses a size it
// cannot map with std::bad_alloc (as std::string does).
#include "proto/convert/mapped_bytes.h"

#include <cstring>
#include <new>
#include <string>
#include <utility>

#include "gtest/gtest.h"

namespace crirl::convert {
namespace {

TEST(MappedBytes, GrowsKeepingItsBytesAndMoves) {
  MappedBytes bytes;
  EXPECT_TRUE(bytes.empty());
  std::string expected;
  for (int i = 0; i < 3000; ++i) {
    const std::string piece(1 + (i * 7919) % 4000, static_cast<char>('a' + i % 26));
    bytes.Append(piece);
    expected += piece;
  }
  ASSERT_GT(expected.size(), size_t{4} << 20);  // crossed several remaps
  EXPECT_TRUE(bytes.view() == expected);
  MappedBytes moved = std::move(bytes);
  EXPECT_TRUE(bytes.empty());
  EXPECT_TRUE(moved.view() == expected);
  moved.Clear();
  moved.Append("xyz");
  EXPECT_EQ(moved.view(), "xyz");
  bytes = std::move(moved);
  EXPECT_EQ(bytes.view(), "xyz");
}

TEST(MappedBytes, ExtendReturnsTheNewBytesAtTheEnd) {
  MappedBytes bytes;
  bytes.Append("head:");
  char* at = bytes.Extend(4);
  std::memcpy(at, "tail", 4);
  EXPECT_EQ(bytes.size(), 9u);
  EXPECT_EQ(bytes.view(), "head:tail");
  bytes.Append("");  // nothing to add
  EXPECT_EQ(bytes.size(), 9u);
}

TEST(MappedBytes, ASizeBeyondWhatCanBeMappedIsBadAlloc) {
  MappedBytes bytes;
  bytes.Append("kept");
  EXPECT_THROW(bytes.Extend(~size_t{0} - 2), std::bad_alloc);
  EXPECT_EQ(bytes.view(), "kept") << "a refused Extend leaves the bytes as they were";
}

}  // namespace
}  // namespace crirl::convert
