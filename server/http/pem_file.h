// The PEM files of the TLS flags (--tls-cert, --tls-key, --tls-client-ca),
// read whole by both listeners: gRPC's (server/server.cc) and the web
// view's (http_server.cc).
#ifndef CRIRL_SERVER_HTTP_PEM_FILE_H_
#define CRIRL_SERVER_HTTP_PEM_FILE_H_

#include <fstream>
#include <sstream>
#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"

namespace crirl::http {

// The bytes of `path`; NotFound "<flag>: cannot read '<path>'" when it
// cannot be opened.
inline absl::StatusOr<std::string> ReadPemFile(const std::string& flag, const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat(flag, ": cannot read '", path, "'"));
  std::ostringstream out;
  out << in.rdbuf();
  return out.str();
}

}  // namespace crirl::http

#endif  // CRIRL_SERVER_HTTP_PEM_FILE_H_
