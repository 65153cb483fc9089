// The web view's requests and answers, independent of the HTTP library:
// every answer carries the same security headers (SecurityHeaders(): a
// strict Content-Security-Policy: scripts, styles and images from this
// origin only, no inline script; nosniff; no referrer; no framing), API
// answers are JSON and never cached, and a gRPC status becomes one HTTP
// status and a JSON error body {"code", "message"}.
#ifndef CRIRL_SERVER_HTTP_HTTP_RESPONSE_H_
#define CRIRL_SERVER_HTTP_HTTP_RESPONSE_H_

#include <string>
#include <utility>
#include <vector>

#include <grpcpp/support/status.h>

namespace crirl::http {

struct HttpRequest {
  std::string method;  // "GET", ...
  std::string path;    // URL-decoded, without the query
  // Decoded query parameters in their order (a name may repeat).
  std::vector<std::pair<std::string, std::string>> query;
  std::string authorization;  // the Authorization header ("" = none)
  std::string if_none_match;  // the If-None-Match header ("" = none)
};

struct HttpResponse {
  int status = 200;
  std::string content_type;
  std::string body;
  std::string cache = "no-store";  // Cache-Control
  std::vector<std::pair<std::string, std::string>> headers;  // beyond SecurityHeaders()
};

// The Content-Security-Policy of every response.
extern const char kContentSecurityPolicy[];

// The headers every response carries (CSP first).
const std::vector<std::pair<std::string, std::string>>& SecurityHeaders();

// NOT_FOUND 404, INVALID_ARGUMENT / OUT_OF_RANGE 400, UNAUTHENTICATED 401,
// PERMISSION_DENIED 403, ALREADY_EXISTS / ABORTED 409, FAILED_PRECONDITION
// 412, RESOURCE_EXHAUSTED 429, CANCELLED 499, UNIMPLEMENTED 501,
// UNAVAILABLE 503, DEADLINE_EXCEEDED 504, anything else 500.
int HttpStatusOf(grpc::StatusCode code);

// The gRPC code's name ("NOT_FOUND"), as the error body's "code".
const char* CodeName(grpc::StatusCode code);

HttpResponse Body(int status, std::string content_type, std::string body);
HttpResponse Json(std::string json);
// Body(200, ...) with Content-Disposition: attachment; filename="...".
HttpResponse Attachment(std::string content_type, std::string body, const std::string& filename);

// {"code": "NOT_FOUND", "message": "..."} with HttpStatusOf(code); a 401
// also says `WWW-Authenticate: Bearer`.
HttpResponse Error(grpc::StatusCode code, const std::string& message);
inline HttpResponse Error(const grpc::Status& status) {
  return Error(status.error_code(), status.error_message());
}

}  // namespace crirl::http

#endif  // CRIRL_SERVER_HTTP_HTTP_RESPONSE_H_
