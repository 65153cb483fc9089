// server/service/stream_limits: per-tenant caps on the long-lived calls.
#include "server/service/stream_limits.h"

#include <algorithm>
#include <cstdint>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/status_matchers.h"

namespace crirl::service {
namespace {

using ::crirl::testutil::StatusIs;
using ::testing::AllOf;
using ::testing::HasSubstr;

TEST(StreamLimits, PastTheCapIsResourceExhaustedNamingTheCountTheCapAndTheFlag) {
  StreamLimits limits("open WatchJob streams", "--max-watch-streams-per-tenant", 2);
  absl::StatusOr<StreamLimits::Slot> a = limits.Acquire("t");
  absl::StatusOr<StreamLimits::Slot> b = limits.Acquire("t");
  ASSERT_TRUE(a.ok()) << a.status();
  ASSERT_TRUE(b.ok()) << b.status();
  EXPECT_EQ(limits.InUse("t"), 2);
  EXPECT_THAT(limits.Acquire("t").status(),
              StatusIs(absl::StatusCode::kResourceExhausted,
                       AllOf(HasSubstr("already has 2 open WatchJob streams"),
                             HasSubstr("--max-watch-streams-per-tenant = 2"))));
  EXPECT_EQ(limits.InUse("t"), 2) << "a refused call holds no slot";
}

TEST(StreamLimits, TenantsAreCountedApart) {
  StreamLimits limits("uploads in progress", "--max-uploads-per-tenant", 1);
  absl::StatusOr<StreamLimits::Slot> a = limits.Acquire("a");
  ASSERT_TRUE(a.ok());
  absl::StatusOr<StreamLimits::Slot> b = limits.Acquire("b");
  ASSERT_TRUE(b.ok()) << "tenant a's slot does not count against tenant b";
  EXPECT_EQ(limits.InUse("a"), 1);
  EXPECT_EQ(limits.InUse("b"), 1);
  EXPECT_EQ(limits.InUse("c"), 0);
}

TEST(StreamLimits, ASlotIsGivenBackWhenDestroyedAndNotTwiceWhenMoved) {
  StreamLimits limits("uploads in progress", "--max-uploads-per-tenant", 1);
  {
    absl::StatusOr<StreamLimits::Slot> held = limits.Acquire("t");
    ASSERT_TRUE(held.ok());
    std::optional<StreamLimits::Slot> moved(std::move(*held));
    EXPECT_EQ(limits.InUse("t"), 1);
    moved.reset();
    EXPECT_EQ(limits.InUse("t"), 0);
    // `held` (moved from) ends here: it gives nothing back.
  }
  EXPECT_EQ(limits.InUse("t"), 0);
  EXPECT_TRUE(limits.Acquire("t").ok());
}

TEST(StreamLimits, ACapOfZeroOrLessMeansNoCap) {
  for (const int32_t cap : {0, -1}) {
    StreamLimits limits("open WatchJob streams", "--max-watch-streams-per-tenant", cap);
    std::vector<StreamLimits::Slot> slots;
    for (int i = 0; i < 100; ++i) {
      absl::StatusOr<StreamLimits::Slot> s = limits.Acquire("t");
      ASSERT_TRUE(s.ok()) << "cap " << cap << ", slot " << i << ": " << s.status();
      slots.push_back(*std::move(s));
    }
    EXPECT_EQ(limits.InUse("t"), 100);
  }
}

TEST(StreamLimits, ConcurrentCallsNeverHoldMoreThanTheCap) {
  constexpr int kCap = 3;
  StreamLimits limits("open WatchJob streams", "--max-watch-streams-per-tenant", kCap);
  std::vector<std::thread> threads;
  std::vector<int> most_seen(8, 0);
  for (int t = 0; t < 8; ++t) {
    threads.emplace_back([&limits, &most_seen, t] {
      for (int i = 0; i < 500; ++i) {
        absl::StatusOr<StreamLimits::Slot> s = limits.Acquire("t");
        if (s.ok()) most_seen[t] = std::max(most_seen[t], limits.InUse("t"));
      }
    });
  }
  for (std::thread& t : threads) t.join();
  for (int seen : most_seen) EXPECT_LE(seen, kCap);
  EXPECT_EQ(limits.InUse("t"), 0);
}

}  // namespace
}  // namespace crirl::service
