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

}  // namespace
}  // namespace crirl::convert
