// The server's log sink: stderr, as text (spdlog's default pattern) or as
// one JSON object a line ({"time", "level", "logger", "msg"}; UTC, the
// message JSON-escaped) for log collectors.
#ifndef CRIRL_SERVER_SERVICE_LOG_FORMAT_H_
#define CRIRL_SERVER_SERVICE_LOG_FORMAT_H_

#include <string>

#include "absl/status/status.h"

namespace crirl::service {

// `format` is "text" or "json" (InvalidArgument otherwise). Installs the
// default logger named `name`, and routes libprotobuf's and gRPC core's own
// log lines through it (RouteLibraryLogs).

absl::Status ConfigureLogging(const std::string& name, const std::string& format);

// libprotobuf's and gRPC core's log lines go to spdlog's default logger
// ("libprotobuf FILE:LINE: message", "grpc FILE:LINE: message", escaped).
void RouteLibraryLogs();

// `s` as the inside of a JSON string literal.
std::string JsonEscape(const std::string& s);

}  // namespace crirl::service

#endif  // CRIRL_SERVER_SERVICE_LOG_FORMAT_H_
