// server/http/http_response: one HTTP status per gRPC code, the JSON error
// body {"code", "message"} (escaped), the bearer challenge on a 401, and the
// security headers of every answer.
#include "server/http/http_response.h"

#include <string>
#include <utility>

#include <nlohmann/json.hpp>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace crirl::http {
namespace {

using ::testing::Contains;
using ::testing::Pair;

TEST(HttpStatusOf, EachGrpcCodeHasItsStatus) {
  const std::pair<grpc::StatusCode, int> expected[] = {
      {grpc::StatusCode::OK, 200},
      {grpc::StatusCode::INVALID_ARGUMENT, 400},
      {grpc::StatusCode::OUT_OF_RANGE, 400},
      {grpc::StatusCode::UNAUTHENTICATED, 401},
      {grpc::StatusCode::PERMISSION_DENIED, 403},
      {grpc::StatusCode::NOT_FOUND, 404},
      {grpc::StatusCode::ALREADY_EXISTS, 409},
      {grpc::StatusCode::ABORTED, 409},
      {grpc::StatusCode::FAILED_PRECONDITION, 412},
      {grpc::StatusCode::RESOURCE_EXHAUSTED, 429},
      {grpc::StatusCode::CANCELLED, 499},
      {grpc::StatusCode::UNIMPLEMENTED, 501},
      {grpc::StatusCode::UNAVAILABLE, 503},
      {grpc::StatusCode::DEADLINE_EXCEEDED, 504},
      {grpc::StatusCode::INTERNAL, 500},
      {grpc::StatusCode::DATA_LOSS, 500},
      {grpc::StatusCode::UNKNOWN, 500},
  };
  for (const auto& [code, status] : expected) {
    EXPECT_EQ(HttpStatusOf(code), status) << CodeName(code);
  }
}

TEST(HttpError, IsJsonWithTheCodeNameAndTheEscapedMessage) {
  const HttpResponse r = Error(grpc::Status(grpc::StatusCode::NOT_FOUND, "job \"x\"\n not found"));
  EXPECT_EQ(r.status, 404);
  EXPECT_EQ(r.content_type, "application/json; charset=utf-8");
  EXPECT_EQ(r.cache, "no-store");
  EXPECT_EQ(r.body, R"({"code":"NOT_FOUND","message":"job \"x\"\n not found"})");
  EXPECT_TRUE(r.headers.empty());
  // Bytes that are not UTF-8 are replaced, not a broken body.
  const HttpResponse bad = Error(grpc::StatusCode::INVALID_ARGUMENT, "id: \xff");
  EXPECT_FALSE(nlohmann::json::parse(bad.body, nullptr, false).is_discarded()) << bad.body;
}

TEST(HttpError, UnauthenticatedAsksForABearerToken) {
  const HttpResponse r = Error(grpc::StatusCode::UNAUTHENTICATED, "no token");
  EXPECT_EQ(r.status, 401);
  EXPECT_THAT(r.headers, Contains(Pair("WWW-Authenticate", "Bearer")));
}

TEST(HttpResponse, AttachmentsNameTheirFileAndEveryAnswerHasTheSecurityHeaders) {
  const HttpResponse r = Attachment("text/csv", "1,2\n", "reward_table.csv");
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(r.body, "1,2\n");
  EXPECT_THAT(r.headers,
              Contains(Pair("Content-Disposition", "attachment; filename=\"reward_table.csv\"")));
  ASSERT_FALSE(SecurityHeaders().empty());
  EXPECT_EQ(SecurityHeaders()[0], (std::pair<std::string, std::string>(
                                      "Content-Security-Policy", kContentSecurityPolicy)));
  EXPECT_THAT(SecurityHeaders(), Contains(Pair("X-Frame-Options", "DENY")));
  EXPECT_THAT(std::string(kContentSecurityPolicy), ::testing::HasSubstr("script-src 'self'"));
}

}  // namespace
}  // namespace crirl::http
