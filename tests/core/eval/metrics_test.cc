#include "core/eval/metrics.h"

#include <cmath>
#include <vector>

#include "absl/status/status.h"
#include "core/base/types.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/status_matchers.h"

namespace crirl::eval {
namespace {

using ::crirl::testutil::StatusIs;

using ::testing::HasSubstr;

TEST(Metrics, StudentTQuantileMatchesTables) {
  // Reference values: t tables (R qt), the 39-dof one checked by Simpson
  // quadrature of the density (CDF error 1e-14).
  EXPECT_NEAR(*StudentTQuantile(0.975, 1), 12.706204736, 1e-8);
  EXPECT_NEAR(*StudentTQuantile(0.975, 2), 4.302652730, 1e-8);
  EXPECT_NEAR(*StudentTQuantile(0.975, 4), 2.776445105, 1e-8);
  EXPECT_NEAR(*StudentTQuantile(0.975, 10), 2.228138852, 1e-8);
  EXPECT_NEAR(*StudentTQuantile(0.975, 39), 2.02269092, 1e-8);  // checked by quadrature
  EXPECT_NEAR(*StudentTQuantile(0.95, 5), 2.015048373, 1e-8);
  EXPECT_NEAR(*StudentTQuantile(0.995, 3), 5.840909310, 1e-8);
  EXPECT_NEAR(*StudentTQuantile(0.025, 4), -2.776445105, 1e-8);
  EXPECT_NEAR(*StudentTQuantile(0.975, 1000000), 1.959966, 1e-5);
  EXPECT_EQ(*StudentTQuantile(0.5, 3), 0.0);
  EXPECT_THAT(StudentTQuantile(1.0, 3).status(), StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(StudentTQuantile(0.9, 0).status(), StatusIs(absl::StatusCode::kInvalidArgument));
}

TEST(Metrics, ConfidenceIntervalMatchesHandComputedTInterval) {
  Vector v(5);
  v << 1, 2, 3, 4, 5;
  // mean 3, s = sqrt(2.5), t_{0.975,4} = 2.776445105: hw = 1.963243.
  const ConfidenceInterval ci = *MeanConfidenceInterval(v);
  EXPECT_EQ(ci.n, 5);
  EXPECT_DOUBLE_EQ(ci.mean, 3.0);
  EXPECT_NEAR(ci.std_dev, std::sqrt(2.5), 1e-12);
  EXPECT_NEAR(ci.half_width, 2.776445105 * std::sqrt(2.5) / std::sqrt(5.0), 1e-8);
  EXPECT_NEAR(ci.lower, 3.0 - ci.half_width, 1e-15);
  EXPECT_NEAR(ci.upper, 3.0 + ci.half_width, 1e-15);
  // Two runs: t_{0.975,1} = 12.706, far wider than the normal 1.96.
  Vector two(2);
  two << 0.0, 2.0;
  EXPECT_NEAR(MeanConfidenceInterval(two)->half_width, 12.706204736 * std::sqrt(2.0) / std::sqrt(2.0),
              1e-7);
  const ConfidenceInterval one = *MeanConfidenceInterval(Vector::Constant(1, 4.0));
  EXPECT_EQ(one.mean, 4.0);
  EXPECT_TRUE(std::isinf(one.half_width));
  EXPECT_THAT(MeanConfidenceInterval(Vector()).status(), StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(MeanConfidenceInterval(v, 1.0).status(), StatusIs(absl::StatusCode::kInvalidArgument));
}

TEST(Metrics, AggregateCurvesIsPointwise) {
  std::vector<Vector> runs(3, Vector(2));
  runs[0] << 1, 10;
  runs[1] << 2, 10;
  runs[2] << 3, 10;
  const CurveSummary s = *AggregateCurves(runs);
  EXPECT_EQ(s.num_runs, 3);
  EXPECT_DOUBLE_EQ(s.mean(0), 2.0);
  EXPECT_NEAR(s.half_width(0), 4.302652730 * 1.0 / std::sqrt(3.0), 1e-8);
  EXPECT_DOUBLE_EQ(s.mean(1), 10.0);
  EXPECT_DOUBLE_EQ(s.half_width(1), 0.0);
  runs[2] = Vector(3);
  EXPECT_THAT(AggregateCurves(runs).status().message(), HasSubstr("runs[2]"));
}

TEST(Metrics, LearningSpeedFindsFirstIterationReachingFraction) {
  const std::vector<int32_t> its = {0, 10, 20, 30};
  Vector j(4);
  j << -100, -40, -15, -5;  // reference -100, expert 0
  const LearningSpeed ls = *MeasureLearningSpeed(its, j, -100.0, 0.0, 0.8);
  ASSERT_TRUE(ls.iteration.has_value());
  EXPECT_EQ(*ls.iteration, 20);  // normalised 0, 0.6, 0.85, 0.95
  EXPECT_NEAR(ls.final_normalised, 0.95, 1e-12);
  EXPECT_NEAR(ls.best_normalised, 0.95, 1e-12);
  // Exactly at the fraction counts as reached.
  EXPECT_EQ(*MeasureLearningSpeed(its, j, -100.0, 0.0, 0.6)->iteration, 10);
  // Already there at iteration 0 (fraction <= 0).
  EXPECT_EQ(*MeasureLearningSpeed(its, j, -100.0, 0.0, 0.0)->iteration, 0);
}

TEST(Metrics, LearningSpeedEdgeCases) {
  const std::vector<int32_t> its = {0, 5};
  Vector j(2);
  j << -100, -60;
  // Never reached: explicit nullopt, not a sentinel iteration.
  const LearningSpeed never = *MeasureLearningSpeed(its, j, -100.0, 0.0, 0.9);
  EXPECT_FALSE(never.iteration.has_value());
  EXPECT_NEAR(never.final_normalised, 0.4, 1e-12);
  // Overshooting the expert (normalised > 1) is reached.
  Vector over(2);
  over << -100, 10;
  EXPECT_EQ(*MeasureLearningSpeed(its, over, -100.0, 0.0, 0.9)->iteration, 5);
  // Degenerate normalisation and malformed curves.
  EXPECT_THAT(MeasureLearningSpeed(its, j, -1.0, -1.0).status().message(), HasSubstr("j_expert"));
  EXPECT_THAT(MeasureLearningSpeed({0}, j, -100.0, 0.0).status().message(),
              HasSubstr("iterations"));
  EXPECT_THAT(MeasureLearningSpeed({5, 5}, j, -100.0, 0.0).status().message(),
              HasSubstr("increasing"));
  EXPECT_EQ(MeasureLearningSpeed({}, Vector(), -100.0, 0.0).status().code(),
            absl::StatusCode::kInvalidArgument);
  // An expert below the reference (e.g. costs) still normalises 0 -> 1.
  Vector down(2);
  down << 5, 1;
  EXPECT_NEAR((*NormalisedReturn(down, 5.0, 1.0))(1), 1.0, 1e-15);
}

}  // namespace
}  // namespace crirl::eval
