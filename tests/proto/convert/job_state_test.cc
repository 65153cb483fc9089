#include "proto/convert/job_state.h"

#include "gtest/gtest.h"

namespace crirl::convert {
namespace {

TEST(JobState, NamesDropThePrefixAndUnknownValuesPrintAsNumbers) {
  EXPECT_EQ(JobStateName(v1::JOB_STATE_SUCCEEDED), "SUCCEEDED");
  EXPECT_EQ(JobStateName(v1::JOB_STATE_QUEUED), "QUEUED");
  EXPECT_EQ(JobStateName(v1::JOB_STATE_UNSPECIFIED), "UNSPECIFIED");
  EXPECT_EQ(JobStateName(static_cast<v1::JobState>(42)), "42");
}

TEST(JobState, OnlySucceededFailedAndCancelledAreFinished) {
  EXPECT_TRUE(IsFinished(v1::JOB_STATE_SUCCEEDED));
  EXPECT_TRUE(IsFinished(v1::JOB_STATE_FAILED));
  EXPECT_TRUE(IsFinished(v1::JOB_STATE_CANCELLED));
  EXPECT_FALSE(IsFinished(v1::JOB_STATE_QUEUED));
  EXPECT_FALSE(IsFinished(v1::JOB_STATE_RUNNING));
  EXPECT_FALSE(IsFinished(v1::JOB_STATE_UNSPECIFIED));
}

}  // namespace
}  // namespace crirl::convert
