// How the web view answers: every response carries the same security
// headers (a strict Content-Security-Policy: scripts, styles and images
// from this origin only, no inline script; nosniff; no referrer; no
// framing), API answers are JSON and never cached, and a gRPC status
// becomes one HTTP status and a JSON error body {"code", "message"}.
#ifndef CRIRL_SERVER_HTTP_HTTP_RESPONSE_H_
#define CRIRL_SERVER_HTTP_HTTP_RESPONSE_H_

#include <string>

#include <grpcpp/support/status.h>

struct mg_connection;

namespace crirl::http {

// The Content-Security-Policy of every response.
extern const char kContentSecurityPolicy[];

// NOT_FOUND 404, INVALID_ARGUMENT / OUT_OF_RANGE 400, UNAUTHENTICATED 401,
// PERMISSION_DENIED 403, ALREADY_EXISTS / ABORTED 409, FAILED_PRECONDITION
// 412, RESOURCE_EXHAUSTED 429, CANCELLED 499, UNIMPLEMENTED 501,
// UNAVAILABLE 503, DEADLINE_EXCEEDED 504, anything else 500.
int HttpStatusOf(grpc::StatusCode code);

// The gRPC code's name ("NOT_FOUND"), as the error body's "code".
const char* CodeName(grpc::StatusCode code);

// Sends `body` with `status`, `content_type` and the security headers.
// `cache`: "no-store" for data, a max-age for static assets.
void SendBody(mg_connection* conn, int status, const std::string& content_type,
              const std::string& body, const char* cache = "no-store",
              const std::string& extra_headers = "");

void SendJson(mg_connection* conn, const std::string& json);

// {"code": "NOT_FOUND", "message": "..."} with HttpStatusOf(code); a 401
// also says `WWW-Authenticate: Bearer`.
void SendError(mg_connection* conn, grpc::StatusCode code, const std::string& message);
inline void SendError(mg_connection* conn, const grpc::Status& status) {
  SendError(conn, status.error_code(), status.error_message());
}

}  // namespace crirl::http

#endif  // CRIRL_SERVER_HTTP_HTTP_RESPONSE_H_
