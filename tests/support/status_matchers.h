// GoogleTest matchers for absl::Status and absl::StatusOr<T> (abseil
// 20220623 ships none):
//   EXPECT_THAT(st, IsOk());
//   EXPECT_THAT(st, StatusIs(absl::StatusCode::kInvalidArgument));
//   EXPECT_THAT(st, StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("spec.eps")));
//   EXPECT_THAT(value_or, IsOkAndHolds(42));
//   ExpectInvalid(value_or, {"spec.eps", "outside"});  // INVALID_ARGUMENT naming all
//   ExpectValidateNames(Spec(), {{"gamma", [](Spec& s) { s.gamma = 2; }}});
// A failure prints the actual code and message.
#ifndef CRIRL_TESTS_SUPPORT_STATUS_MATCHERS_H_
#define CRIRL_TESTS_SUPPORT_STATUS_MATCHERS_H_

#include <functional>
#include <initializer_list>
#include <ostream>
#include <string>
#include <utility>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "gmock/gmock.h"

namespace crirl::testutil {

inline const absl::Status& GetStatus(const absl::Status& status) { return status; }
template <typename T>
const absl::Status& GetStatus(const absl::StatusOr<T>& status_or) {
  return status_or.status();
}

namespace internal {

template <typename StatusType>
class StatusIsMatcherImpl : public ::testing::MatcherInterface<StatusType> {
 public:
  StatusIsMatcherImpl(absl::StatusCode code, ::testing::Matcher<const std::string&> message)
      : code_(code), message_(std::move(message)) {}

  void DescribeTo(std::ostream* os) const override {
    *os << "has status code " << absl::StatusCodeToString(code_) << " and a message that ";
    message_.DescribeTo(os);
  }
  void DescribeNegationTo(std::ostream* os) const override {
    *os << "does not have status code " << absl::StatusCodeToString(code_)
        << " or has a message that ";
    message_.DescribeNegationTo(os);
  }
  bool MatchAndExplain(StatusType actual,
                       ::testing::MatchResultListener* listener) const override {
    const absl::Status& st = GetStatus(actual);
    *listener << "whose status is " << st;
    if (st.code() != code_) return false;
    return message_.MatchAndExplain(std::string(st.message()), listener);
  }

 private:
  const absl::StatusCode code_;
  const ::testing::Matcher<const std::string&> message_;
};

class StatusIsMatcher {
 public:
  StatusIsMatcher(absl::StatusCode code, ::testing::Matcher<const std::string&> message)
      : code_(code), message_(std::move(message)) {}
  template <typename StatusType>
  operator ::testing::Matcher<StatusType>() const {  // NOLINT: implicit by design
    return ::testing::Matcher<StatusType>(
        new StatusIsMatcherImpl<const StatusType&>(code_, message_));
  }

 private:
  const absl::StatusCode code_;
  const ::testing::Matcher<const std::string&> message_;
};

template <typename StatusOrType>
class IsOkAndHoldsMatcherImpl : public ::testing::MatcherInterface<StatusOrType> {
 public:
  using ValueType = typename std::remove_reference_t<StatusOrType>::value_type;
  template <typename InnerMatcher>
  explicit IsOkAndHoldsMatcherImpl(InnerMatcher&& inner)
      : inner_(::testing::SafeMatcherCast<const ValueType&>(std::forward<InnerMatcher>(inner))) {}

  void DescribeTo(std::ostream* os) const override {
    *os << "is OK and has a value that ";
    inner_.DescribeTo(os);
  }
  void DescribeNegationTo(std::ostream* os) const override {
    *os << "is not OK or has a value that ";
    inner_.DescribeNegationTo(os);
  }
  bool MatchAndExplain(StatusOrType actual,
                       ::testing::MatchResultListener* listener) const override {
    if (!actual.ok()) {
      *listener << "whose status is " << actual.status();
      return false;
    }
    return inner_.MatchAndExplain(*actual, listener);
  }

 private:
  const ::testing::Matcher<const ValueType&> inner_;
};

template <typename InnerMatcher>
class IsOkAndHoldsMatcher {
 public:
  explicit IsOkAndHoldsMatcher(InnerMatcher inner) : inner_(std::move(inner)) {}
  template <typename StatusOrType>
  operator ::testing::Matcher<StatusOrType>() const {  // NOLINT: implicit by design
    return ::testing::Matcher<StatusOrType>(
        new IsOkAndHoldsMatcherImpl<const StatusOrType&>(inner_));
  }

 private:
  const InnerMatcher inner_;
};

}  // namespace internal

// The status (of a Status or StatusOr) has `code` and a message matching
// `message` (default: anything).
inline internal::StatusIsMatcher StatusIs(
    absl::StatusCode code, ::testing::Matcher<const std::string&> message = ::testing::_) {
  return internal::StatusIsMatcher(code, std::move(message));
}

// The status is OK.
inline internal::StatusIsMatcher IsOk() { return StatusIs(absl::StatusCode::kOk); }

// The StatusOr is OK and its value matches `inner`.
template <typename InnerMatcher>
internal::IsOkAndHoldsMatcher<std::decay_t<InnerMatcher>> IsOkAndHolds(InnerMatcher&& inner) {
  return internal::IsOkAndHoldsMatcher<std::decay_t<InnerMatcher>>(
      std::forward<InnerMatcher>(inner));
}

// Expects INVALID_ARGUMENT with `part` (e.g. the field's name) in the message.
inline void ExpectInvalid(const absl::Status& status, const std::string& part) {
  EXPECT_THAT(status, StatusIs(absl::StatusCode::kInvalidArgument)) << status;
  EXPECT_THAT(std::string(status.message()), ::testing::HasSubstr(part)) << status;
}

// Asserts an error, then ExpectInvalid(result.status(), part).
template <typename T>
void ExpectInvalid(const absl::StatusOr<T>& result, const std::string& part) {
  ASSERT_FALSE(result.ok()) << "expected an error naming " << part;
  ExpectInvalid(result.status(), part);
}

// Asserts InvalidArgument with every one of `parts` in the message.
template <typename T>
void ExpectInvalid(const absl::StatusOr<T>& result, std::initializer_list<const char*> parts) {
  ASSERT_FALSE(result.ok());
  EXPECT_THAT(result.status(), StatusIs(absl::StatusCode::kInvalidArgument)) << result.status();
  const std::string message(result.status().message());
  for (const char* part : parts) EXPECT_THAT(message, ::testing::HasSubstr(part));
}

// One field of an options struct broken: `breaks` changes a valid value so
// that Validate() fails, with a message that must contain `part`.
template <typename Options>
struct BrokenField {
  const char* part;
  std::function<void(Options&)> breaks;
};

// For each case, a copy of `valid` broken by it fails Validate() with a
// message containing the case's part.
template <typename Options>
void ExpectValidateNames(const Options& valid, std::initializer_list<BrokenField<Options>> cases) {
  for (const BrokenField<Options>& c : cases) {
    Options broken = valid;
    c.breaks(broken);
    EXPECT_THAT(std::string(broken.Validate().message()), ::testing::HasSubstr(c.part));
  }
}

}  // namespace crirl::testutil

#endif  // CRIRL_TESTS_SUPPORT_STATUS_MATCHERS_H_
