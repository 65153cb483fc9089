// The web view's HTTP listener (`crirl_server --http-listen HOST:PORT`): an
// embedded civetweb server (Debian libcivetweb, already linked for
// /metrics) serving the JSON API (json_api.h, /api/) and the pages
// (static_pages.h, everything else), over TLS with the gRPC certificate
// when one is given. Owned by the server assembly (server/server.h), which
// starts it after gRPC (its API calls go through gRPC's in-process channel)
// and stops it first.
#ifndef CRIRL_SERVER_HTTP_HTTP_SERVER_H_
#define CRIRL_SERVER_HTTP_HTTP_SERVER_H_

#include <memory>
#include <string>

#include <grpcpp/grpcpp.h>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

class CivetServer;

namespace crirl::http {

class JsonApi;
class StaticPages;

struct HttpOptions {
  // HOST:PORT; "" = no HTTP listener; port 0 picks a free port.
  std::string listen;
  // PEM certificate chain and key (the gRPC ones): "" = plain HTTP.
  std::string tls_cert, tls_key;
  // Request threads (each serves one request at a time).
  int threads = 8;
  // Invalid: listen without ':', a key without a certificate, threads < 1.
  absl::Status Validate() const;
};

class HttpServer {
 public:
  // Serves on options.listen. `channel`: the gRPC server's in-process
  // channel; `grpc_address` for the reproduce command. Unavailable naming
  // --http-listen when the port cannot be bound or TLS cannot be set up.
  static absl::StatusOr<std::unique_ptr<HttpServer>> Start(const HttpOptions& options,
                                                           std::shared_ptr<grpc::Channel> channel,
                                                           const std::string& grpc_address);
  ~HttpServer();  // Stop()
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  int port() const { return port_; }
  // Stops accepting and waits for the requests in flight. Idempotent.
  void Stop();

 private:
  HttpServer() = default;
  HttpOptions options_;
  std::unique_ptr<JsonApi> api_;
  std::unique_ptr<StaticPages> pages_;
  std::unique_ptr<CivetServer> server_;
  int port_ = 0;
};

}  // namespace crirl::http

#endif  // CRIRL_SERVER_HTTP_HTTP_SERVER_H_
