// client/cli/wire_text: wire messages as --json text, timestamps in tables.
#include "client/cli/wire_text.h"

#include <string>

#include <google/protobuf/timestamp.pb.h>

#include "crirl/v1/crirl.pb.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace crirl::cli {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

TEST(WireText, AnUnsetTimestampIsADash) {
  EXPECT_EQ(TimestampText(google::protobuf::Timestamp()), "-");
}

TEST(WireText, TimestampsAreRfc3339InUtc) {
  google::protobuf::Timestamp t;
  t.set_seconds(1700000000);
  EXPECT_EQ(TimestampText(t), "2023-11-14T22:13:20Z");
  t.set_nanos(500000000);
  EXPECT_EQ(TimestampText(t), "2023-11-14T22:13:20.500Z");
  // Only the epoch itself reads as unset: a nanosecond after it does not.
  google::protobuf::Timestamp just_after;
  just_after.set_nanos(1);
  EXPECT_EQ(TimestampText(just_after), "1970-01-01T00:00:00.000000001Z");
}

TEST(WireText, MessagesUseTheProtoFieldNamesAndEnumNamesWithoutATrailingNewline) {
  v1::Job job;
  job.set_job_id("job-1");
  job.set_state(v1::JOB_STATE_SUCCEEDED);
  const std::string json = MessageJson(job);
  EXPECT_THAT(json, HasSubstr("\"job_id\": \"job-1\""));
  EXPECT_THAT(json, Not(HasSubstr("jobId")));
  EXPECT_THAT(json, HasSubstr("\"state\": \"JOB_STATE_SUCCEEDED\""));
  EXPECT_EQ(json.front(), '{');
  EXPECT_EQ(json.back(), '}');
}

TEST(WireText, AnEmptyMessageIsAnEmptyObject) {
  EXPECT_EQ(MessageJson(v1::Job()), "{}");
}

}  // namespace
}  // namespace crirl::cli
