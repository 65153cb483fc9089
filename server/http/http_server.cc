#include "server/http/http_server.h"

#include <openssl/err.h>
#include <openssl/ssl.h>

#include <CivetServer.h>

#include <exception>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "server/http/json_api.h"
#include "server/http/static_pages.h"

namespace crirl::http {
namespace {

// civetweb's init_ssl callback: the certificate chain and key come from the
// gRPC flags' two files (civetweb's own option wants both in one file).
// CivetServer hands itself as the user data; the options are its user
// context.
int InitSsl(void* ssl_ctx, void* user_data) {
  const auto* options =
      static_cast<const HttpOptions*>(static_cast<CivetServer*>(user_data)->getUserContext());
  SSL_CTX* ctx = static_cast<SSL_CTX*>(ssl_ctx);
  if (SSL_CTX_use_certificate_chain_file(ctx, options->tls_cert.c_str()) != 1 ||
      SSL_CTX_use_PrivateKey_file(ctx, options->tls_key.c_str(), SSL_FILETYPE_PEM) != 1 ||
      SSL_CTX_check_private_key(ctx) != 1) {
    ERR_clear_error();
    return -1;
  }
  return 1;
}

}  // namespace

absl::Status HttpOptions::Validate() const {
  if (!listen.empty() && listen.find(':') == std::string::npos) {
    return absl::InvalidArgumentError(absl::StrCat("--http-listen: \"", listen,
                                                   "\" is not HOST:PORT"));
  }
  if (tls_cert.empty() != tls_key.empty()) {
    return absl::InvalidArgumentError("--tls-cert and --tls-key: give both or neither");
  }
  if (threads < 1) return absl::InvalidArgumentError("http threads: must be >= 1");
  return absl::OkStatus();
}

absl::StatusOr<std::unique_ptr<HttpServer>> HttpServer::Start(
    const HttpOptions& options, std::shared_ptr<grpc::Channel> channel,
    const std::string& grpc_address) {
  if (absl::Status st = options.Validate(); !st.ok()) return st;
  std::unique_ptr<HttpServer> s(new HttpServer);
  s->options_ = options;
  s->api_ = std::make_unique<JsonApi>(std::move(channel), grpc_address);
  s->pages_ = std::make_unique<StaticPages>();
  const bool tls = !options.tls_cert.empty();
  // civetweb marks a TLS port with a trailing "s".
  std::vector<std::string> civet_options = {
      "listening_ports", tls ? options.listen + "s" : options.listen,
      "num_threads", absl::StrCat(options.threads),
      "request_timeout_ms", "60000",
      "enable_keep_alive", "yes",
      // No file system: every page is in the binary.
      "enable_directory_listing", "no"};
  CivetCallbacks callbacks;
  if (tls) {
    // Loads civetweb's TLS support (libssl) once per process.
    static const unsigned initialised = mg_init_library(MG_FEATURES_SSL);
    if ((initialised & MG_FEATURES_SSL) == 0) {
      // Debian 12's civetweb 1.15 looks up OpenSSL 1.1 names that OpenSSL 3
      // no longer exports (SSL_get_peer_certificate; civetweb issue #1334),
      // so it cannot serve HTTPS there: refuse rather than serve the
      // tokens in clear next to a TLS gRPC port.
      return absl::UnavailableError(
          "--http-listen with --tls-cert: this civetweb cannot load OpenSSL (libssl.so) to serve "
          "HTTPS (Debian 12's civetweb 1.15 predates OpenSSL 3, civetweb issue #1334); serve the "
          "web view from a server without --tls-cert on loopback behind a TLS proxy");
    }
    callbacks.init_ssl = InitSsl;
  }
  try {
    s->server_ = std::make_unique<CivetServer>(civet_options, &callbacks, &s->options_);
  } catch (const std::exception& e) {
    return absl::UnavailableError(absl::StrCat("--http-listen: cannot serve HTTP", tls ? "S" : "",
                                               " on ", options.listen, ": ", e.what()));
  }
  const std::vector<int> ports = s->server_->getListeningPorts();
  if (ports.empty()) {
    return absl::UnavailableError(absl::StrCat("--http-listen: cannot serve on ", options.listen));
  }
  s->port_ = ports.front();
  s->server_->addHandler("/api", s->api_.get());
  s->server_->addHandler("/", s->pages_.get());
  return s;
}

HttpServer::~HttpServer() { Stop(); }

void HttpServer::Stop() {
  if (server_ == nullptr) return;
  server_->close();
  server_.reset();
}

}  // namespace crirl::http
