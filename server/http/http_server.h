// The web view's HTTP listener (`crirl_server --http-listen HOST:PORT`):
// GNU libmicrohttpd (Debian libmicrohttpd12; one thread per connection, at
// most `max_connections`) serving the JSON API (json_api.h, /api/) and the
// pages (static_pages.h, everything else), over TLS (GnuTLS) with the gRPC
// certificate chain and key when --tls-cert is set. (civetweb, which
// serves /metrics, cannot: Debian 12's 1.15 loads OpenSSL 1.1 names that
// OpenSSL 3 no longer exports, civetweb issue #1334.) Owned by the server
// assembly (server/server.h), which starts it after gRPC (its API calls go
// through gRPC's in-process channel) and stops it first.
#ifndef CRIRL_SERVER_HTTP_HTTP_SERVER_H_
#define CRIRL_SERVER_HTTP_HTTP_SERVER_H_

#include <memory>
#include <string>

#include <grpcpp/grpcpp.h>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "server/http/http_response.h"

struct MHD_Daemon;

namespace crirl::http {

class JsonApi;

struct HttpOptions {
  // HOST:PORT; "" = no HTTP listener; port 0 picks a free port.
  std::string listen;
  // PEM certificate chain and key (the gRPC ones): "" = plain HTTP.
  std::string tls_cert, tls_key;
  // Open connections (one thread each); more are refused.
  int max_connections = 256;
  // Invalid: listen without ':', a key without a certificate, max_connections < 1.
  absl::Status Validate() const;
};

class HttpServer {
 public:
  // Serves on options.listen. `channel`: the gRPC server's in-process
  // channel; `grpc_address` for the reproduce command. NotFound naming
  // --tls-cert / --tls-key for an unreadable file; Unavailable naming
  // --http-listen when the address cannot be resolved or bound or TLS
  // cannot be set up.
  static absl::StatusOr<std::unique_ptr<HttpServer>> Start(const HttpOptions& options,
                                                           std::shared_ptr<grpc::Channel> channel,
                                                           const std::string& grpc_address);
  ~HttpServer();  // Stop()
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  int port() const { return port_; }
  // Stops accepting and waits for the requests in flight. Idempotent.
  void Stop();

  // Routes one request: /api/... to the JSON API, the rest to the pages.
  HttpResponse Route(const HttpRequest& request) const;

 private:
  HttpServer() = default;
  std::unique_ptr<JsonApi> api_;
  std::string tls_cert_pem_, tls_key_pem_;  // must outlive the daemon
  MHD_Daemon* daemon_ = nullptr;
  int port_ = 0;
};

}  // namespace crirl::http

#endif  // CRIRL_SERVER_HTTP_HTTP_SERVER_H_
