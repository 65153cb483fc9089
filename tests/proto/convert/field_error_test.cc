// proto/convert/field_error.h: the "field: what" shape of every conversion
// error and the finite checks over repeated fields, naming the index.
#include "proto/convert/field_error.h"

#include <initializer_list>
#include <limits>

#include <google/protobuf/repeated_field.h>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/status_matchers.h"

namespace crirl::convert {
namespace {

using ::crirl::testutil::StatusIs;

google::protobuf::RepeatedField<double> Values(std::initializer_list<double> values) {
  return google::protobuf::RepeatedField<double>(values.begin(), values.end());
}

TEST(FieldError, InvalidNamesTheFieldAndRangeIsHalfOpen) {
  EXPECT_THAT(Invalid("spec.boltzmann.eps", "1.5 is outside [0, 1)"),
              StatusIs(absl::StatusCode::kInvalidArgument, "spec.boltzmann.eps: 1.5 is outside [0, 1)"));
  EXPECT_EQ(Range(0, 501), "[0, 501)");
}

TEST(FieldError, FiniteVectorCopiesFiniteValues) {
  auto v = FiniteVector("spec.theta", Values({0.5, -1.0, 1e-310}));
  ASSERT_TRUE(v.ok()) << v.status();
  ASSERT_EQ(v->size(), 3);
  EXPECT_EQ((*v)(0), 0.5);
  EXPECT_EQ((*v)(1), -1.0);
  EXPECT_EQ((*v)(2), 1e-310);
  EXPECT_TRUE(CheckFinite("spec.theta", Values({})).ok());
}

TEST(FieldError, TheFirstNonFiniteValueIsNamedByItsIndex) {
  const double inf = std::numeric_limits<double>::infinity();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THAT(FiniteVector("spec.theta", Values({0.0, inf, nan})).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "spec.theta[1]: inf is not finite"));
  EXPECT_THAT(CheckFinite("query_states", Values({1.0, 2.0, nan})),
              StatusIs(absl::StatusCode::kInvalidArgument, "query_states[2]: nan is not finite"));
}

}  // namespace
}  // namespace crirl::convert
