// Client strings on their way into a log line (server/jobs/safe_log.h).
#include "server/jobs/safe_log.h"

#include <cstdint>
#include <string>

#include <gtest/gtest.h>

#include "server/jobs/job_memory.h"
#include "tests/support/dataset_headers.h"

namespace crirl::jobs {
namespace {

using testutil::ContinuousHeader;
using testutil::FiniteHeader;

// What EstimateJobMemory reads of a dataset: its header and sizes.
v1::DatasetInfo Info(const v1::DatasetHeader& header, int64_t num_steps, int64_t num_episodes) {
  v1::DatasetInfo info;
  *info.mutable_header() = header;
  info.set_num_steps(num_steps);
  info.set_num_episodes(num_episodes);
  return info;
}

TEST(SafeForLog, ControlCharactersQuotesAndNonAsciiAreEscaped) {
  EXPECT_EQ(SafeForLog("job-1\nrpc=Forged code=OK"), "job-1\\nrpc=Forged code=OK");
  EXPECT_EQ(SafeForLog("a\"b\\c\x1b[31m\xff"), "a\\\"b\\\\c\\x1b[31m\\xff");
  EXPECT_EQ(SafeForLog("phase 'bc'"), "phase 'bc'");
}

TEST(SafeForLog, LongStringsAreCutAndSayHowLongTheyWere) {
  const std::string huge(1 << 20, 'x');
  const std::string logged = SafeForLog(huge);
  EXPECT_EQ(logged, std::string(128, 'x') + "...(1048576 bytes)");
  EXPECT_EQ(SafeForLog(std::string(200, '\n'), 10).size(), 10 * 2 + std::string("...(200 bytes)").size());
}

TEST(JobMemory, TabularFeaturesOfFiftyThousandStatesDominateAndAreRefused) {
  const v1::DatasetInfo info = Info(FiniteHeader(50000, 4), /*num_steps=*/1, /*num_episodes=*/1);
  const JobMemoryEstimate e = EstimateJobMemory(info, v1::JobSpec());
  EXPECT_EQ(e.Largest().field, "header.finite.num_states");
  EXPECT_DOUBLE_EQ(e.Largest().bytes, 2.0 * 50000 * 50000 * 8);
  const absl::Status st = CheckJobMemory(e, int64_t{4096} << 20);
  EXPECT_EQ(st.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_NE(std::string(st.message()).find("37.3 GiB"), std::string::npos) << st;
}

TEST(JobMemory, ContinuousActionDimSquaredIsCountedBeforeAnythingIsAllocated) {
  const v1::DatasetInfo info =
      Info(ContinuousHeader(1, 1000000), /*num_steps=*/10, /*num_episodes=*/0);
  const JobMemoryEstimate e = EstimateJobMemory(info, v1::JobSpec());
  EXPECT_EQ(e.Largest().field, "header.continuous.action_dim");
  EXPECT_GT(e.total_bytes, 1e13);  // 4 x 1e12 doubles: not representable in int64 MiB checks
  EXPECT_EQ(CheckJobMemory(e, int64_t{4096} << 20).code(), absl::StatusCode::kResourceExhausted);
}

// The reduced continuous path's n x k value-estimate operator and the
// projector's LU are counted: the estimate without the stored dataset is
// an upper bound, within 1.5x, of the peak RSS measured for 1D LQG by
// bench/continuous_scaling_bench (docs/benchmarks.md, issue 13 fourth round)
// above the process's own 15 MiB (its peak at 1e4 samples).
TEST(JobMemory, ReducedContinuousEstimateBoundsTheMeasuredPeak) {
  struct Measured {
    int64_t samples;
    double peak_mib;
  };
  // Peaks of bench/continuous_scaling_bench (the core's solve alone, less
  // the process's 15 MiB). 1e5 samples are measured as a whole default job
  // by job_memory_test.cc (JobMemoryMeasured), whose held-out diagnostic
  // and scaled-kNN extension the bench does not run.
  for (const Measured m : {Measured{1000000, 478.0 - 15.0}, Measured{10000000, 4626.0 - 15.0}}) {
    const v1::DatasetInfo info =
        Info(ContinuousHeader(1, 1), /*num_steps=*/m.samples, /*num_episodes=*/m.samples / 100);
    const JobMemoryEstimate e = EstimateJobMemory(info, v1::JobSpec());
    const double mib = e.total_bytes / double(1 << 20);
    EXPECT_GE(mib, m.peak_mib) << m.samples << " samples";
    EXPECT_LE(mib, 1.5 * m.peak_mib) << m.samples << " samples";
  }
}

TEST(JobMemory, AnRbfGridOfTooManyCentresIsRefusedOnItsFieldBeforeAnyEstimate) {
  const v1::DatasetInfo info =
      Info(ContinuousHeader(20, 1), /*num_steps=*/1000, /*num_episodes=*/10);
  v1::JobSpec spec;
  spec.mutable_gaussian_rbf()->set_centres_per_dim(200);
  const absl::Status st = CheckJobShape(info, spec);
  EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(st.message(),
            "spec.gaussian_rbf.centres_per_dim: 200 per dimension over state_dim = 20 is 1.05e+46 "
            "centres, more than the 4096 the RBF policy allows (eq. 5.8: "
            "centres_per_dim^state_dim)");
  spec.mutable_gaussian_rbf()->set_centres_per_dim(64);  // 64^2 = 4096 in 2D: allowed
  EXPECT_TRUE(CheckJobShape(Info(ContinuousHeader(2, 1), 1000, 10), spec).ok());
  EXPECT_TRUE(CheckJobShape(info, v1::JobSpec()).ok()) << "the linear policy has no grid";
}

TEST(JobMemory, ASmallTaxiSizedJobFitsTheDefaultLimit) {
  v1::DatasetInfo info = Info(FiniteHeader(501, 6), /*num_steps=*/40 * 50, /*num_episodes=*/40);
  info.set_size_bytes(40 * 50 * 12);
  const JobMemoryEstimate e = EstimateJobMemory(info, v1::JobSpec());
  EXPECT_TRUE(CheckJobMemory(e, int64_t{4096} << 20).ok()) << FormatBytes(e.total_bytes);
}

TEST(JobMemory, RbfFeatureMatrixIsCountedFromTheCentresPerDimension) {
  const v1::DatasetInfo info =
      Info(ContinuousHeader(2, 1), /*num_steps=*/100000, /*num_episodes=*/20);
  v1::JobSpec spec;
  spec.mutable_gaussian_rbf()->set_centres_per_dim(40);  // thesis 5.4: 1600 centres
  spec.mutable_gaussian_rbf()->set_bias(true);
  const JobMemoryEstimate e = EstimateJobMemory(info, spec);
  const double k = 40.0 * 40.0 + 1.0;
  bool found = false;
  for (const JobMemoryTerm& t : e.terms) {
    if (t.field != "spec.gaussian_rbf.centres_per_dim") continue;
    found = true;
    EXPECT_DOUBLE_EQ(t.bytes, (2.0 * 100000 * k + k * 2) * 8);
  }
  EXPECT_TRUE(found);
  // The scores (4 x n x k doubles) are the largest term: 5.1 GB.
  EXPECT_EQ(e.Largest().field, "dataset.num_steps");
  EXPECT_DOUBLE_EQ(e.Largest().bytes, 4.0 * 100000 * k * 8);
  EXPECT_EQ(CheckJobMemory(e, int64_t{4096} << 20).code(), absl::StatusCode::kResourceExhausted);
  // The linear policy on the same data: 2 parameters, far below the limit.
  EXPECT_TRUE(CheckJobMemory(EstimateJobMemory(info, v1::JobSpec()), int64_t{4096} << 20).ok());
}

}  // namespace
}  // namespace crirl::jobs
