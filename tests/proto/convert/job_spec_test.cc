// proto/convert/job_spec: what a wire JobSpec means as core options.
#include "proto/convert/job_spec.h"

#include <cstring>
#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/dataset_headers.h"
#include "tests/support/status_matchers.h"

namespace crirl::convert {
namespace {

using ::crirl::testutil::ContinuousHeader;

// A penalised kNN spec with every field but alpha.
v1::JobSpec PenalizedSpec() {
  v1::JobSpec spec;
  spec.mutable_knn()->set_penalize(true);
  return spec;
}

TEST(ToContinuousOptions, ExplicitAlphaZeroIsAlphaZero) {
  v1::JobSpec spec = PenalizedSpec();
  spec.mutable_knn()->set_alpha(0.0);
  absl::StatusOr<ContinuousCrIrlOptions> o = ToContinuousOptions(spec, ContinuousHeader(1, 1));
  ASSERT_TRUE(o.ok()) << o.status();
  EXPECT_TRUE(o->knn.penalty.enabled);
  EXPECT_EQ(o->knn.penalty.alpha, 0.0);
}

TEST(ToContinuousOptions, UnsetAlphaIsTheCoreDefault) {
  absl::StatusOr<ContinuousCrIrlOptions> o =
      ToContinuousOptions(PenalizedSpec(), ContinuousHeader(1, 1));
  ASSERT_TRUE(o.ok()) << o.status();
  EXPECT_EQ(o->knn.penalty.alpha, KnnRewardOptions{}.penalty.alpha);
  EXPECT_EQ(o->knn.penalty.alpha, 0.5);
}

// The bytes an older client (alpha a plain proto3 double) puts on the wire:
// a non-zero alpha is field 5, fixed64; alpha 0 is not sent at all. Both
// keep their meaning under field presence.
TEST(ToContinuousOptions, OldClientSpecsKeepTheirMeaning) {
  auto knn_bytes = [](double alpha) {
    std::string bytes;
    bytes.push_back(0x20);  // field 4 (penalize), varint
    bytes.push_back(0x01);
    if (alpha != 0.0) {
      bytes.push_back(0x29);  // field 5 (alpha), fixed64
      char raw[8];
      std::memcpy(raw, &alpha, sizeof raw);  // little-endian hosts only
      bytes.append(raw, sizeof raw);
    }
    return bytes;
  };
  for (const double sent : {0.4, 0.0}) {
    v1::JobSpec spec;
    ASSERT_TRUE(spec.mutable_knn()->ParseFromString(knn_bytes(sent)));
    absl::StatusOr<ContinuousCrIrlOptions> o = ToContinuousOptions(spec, ContinuousHeader(1, 1));
    ASSERT_TRUE(o.ok()) << o.status();
    EXPECT_EQ(o->knn.penalty.alpha, sent == 0.0 ? 0.5 : sent) << "sent " << sent;
  }
}

TEST(KnnOptions, RoundTripKeepsAlphaZero) {
  KnnRewardOptions options;
  options.penalty.enabled = true;
  options.penalty.alpha = 0.0;
  EXPECT_EQ(ToKnnOptions(FromKnnOptions(options)).penalty.alpha, 0.0);
}

// The options `crirl solve` had in-process only (JobSpec fields 18-23).
TEST(ToJobOptions, OccupancyAndValueOptionsReachTheSolver) {
  v1::JobSpec finite;
  finite.set_occupancy(v1::OCCUPANCY_ESTIMATOR_MONTE_CARLO);
  absl::StatusOr<CrIrlOptions> f = ToFiniteOptions(finite, testutil::FiniteHeader(2, 2));
  ASSERT_TRUE(f.ok()) << f.status();
  EXPECT_EQ(f->occupancy, OccupancyEstimator::kMonteCarlo);

  v1::JobSpec continuous;
  continuous.set_value_estimator(v1::VALUE_ESTIMATOR_AUTHORS);
  continuous.set_value_neighbors(3);
  continuous.set_value_bandwidth(0.5);
  continuous.set_value_bandwidth_rule(v1::VALUE_BANDWIDTH_RULE_SCALE);
  continuous.set_max_samples(50);
  absl::StatusOr<ContinuousCrIrlOptions> c = ToContinuousOptions(continuous, ContinuousHeader(1, 1));
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->value_estimator, ValueEstimator::kAuthors);
  EXPECT_EQ(c->value_neighbors, 3);
  EXPECT_EQ(c->value_bandwidth, 0.5);
  EXPECT_EQ(c->value_bandwidth_rule, ValueBandwidthRule::kStateScale);
  EXPECT_EQ(c->max_samples, 50);
  // Unset: the core's defaults.
  c = ToContinuousOptions(v1::JobSpec(), ContinuousHeader(1, 1));
  ASSERT_TRUE(c.ok()) << c.status();
  const ContinuousCrIrlOptions defaults;
  EXPECT_EQ(c->value_neighbors, defaults.value_neighbors);
  EXPECT_EQ(c->value_bandwidth_rule, defaults.value_bandwidth_rule);
  EXPECT_EQ(c->max_samples, defaults.max_samples);
}

TEST(ToJobOptions, FieldsOfTheOtherDomainAreRefusedByName) {
  v1::JobSpec spec;
  spec.set_value_neighbors(3);
  testutil::ExpectInvalid(ToFiniteOptions(spec, testutil::FiniteHeader(2, 2)).status(),
                          "spec.value_neighbors: only applies to continuous datasets");
  spec = v1::JobSpec();
  spec.set_max_samples(10);
  testutil::ExpectInvalid(ToFiniteOptions(spec, testutil::FiniteHeader(2, 2)).status(),
                          "spec.max_samples");
  spec = v1::JobSpec();
  spec.set_occupancy(v1::OCCUPANCY_ESTIMATOR_MONTE_CARLO);
  testutil::ExpectInvalid(ToContinuousOptions(spec, ContinuousHeader(1, 1)).status(),
                          "spec.occupancy: only applies to finite datasets");
}

TEST(ToContinuousOptions, BadValueOptionsNameTheField) {
  v1::JobSpec spec;
  spec.set_value_neighbors(0);
  testutil::ExpectInvalid(ToContinuousOptions(spec, ContinuousHeader(1, 1)).status(),
                          "spec.value_neighbors: 0 must be >= 1");
  spec = v1::JobSpec();
  spec.set_value_bandwidth(-1);
  testutil::ExpectInvalid(ToContinuousOptions(spec, ContinuousHeader(1, 1)).status(),
                          "spec.value_bandwidth");
  spec = v1::JobSpec();
  spec.set_max_samples(0);
  testutil::ExpectInvalid(ToContinuousOptions(spec, ContinuousHeader(1, 1)).status(),
                          "spec.max_samples: 0 must be >= 1");
  spec = v1::JobSpec();
  spec.set_value_estimator(static_cast<v1::ValueEstimator>(9));
  testutil::ExpectInvalid(ToContinuousOptions(spec, ContinuousHeader(1, 1)).status(),
                          "spec.value_estimator: unknown value 9");
}

}  // namespace
}  // namespace crirl::convert
