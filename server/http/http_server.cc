#include "server/http/http_server.h"

#include <netdb.h>
#include <sys/socket.h>

#include <microhttpd.h>

#include <cstring>
#include <utility>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "server/http/json_api.h"
#include "server/http/pem_file.h"
#include "server/http/static_pages.h"

namespace crirl::http {
namespace {

MHD_Result CollectQuery(void* cls, MHD_ValueKind /*kind*/, const char* key, const char* value) {
  auto* query = static_cast<std::vector<std::pair<std::string, std::string>>*>(cls);
  query->emplace_back(key != nullptr ? key : "", value != nullptr ? value : "");
  return MHD_YES;
}

MHD_Result Answer(void* cls, MHD_Connection* connection, const char* url, const char* method,
                  const char* /*version*/, const char* /*upload_data*/,
                  size_t* upload_data_size, void** request_state) {
  // No request body is read (the API is read-only): answer on the first
  // call, whatever follows.
  (void)request_state;
  *upload_data_size = 0;
  const auto* server = static_cast<const HttpServer*>(cls);
  HttpRequest request;
  request.method = method != nullptr ? method : "";
  request.path = url != nullptr ? url : "";
  MHD_get_connection_values(connection, MHD_GET_ARGUMENT_KIND, &CollectQuery, &request.query);
  if (const char* authorization =
          MHD_lookup_connection_value(connection, MHD_HEADER_KIND, MHD_HTTP_HEADER_AUTHORIZATION)) {
    request.authorization = authorization;
  }
  if (const char* etag =
          MHD_lookup_connection_value(connection, MHD_HEADER_KIND, MHD_HTTP_HEADER_IF_NONE_MATCH)) {
    request.if_none_match = etag;
  }
  HttpResponse answer;
  try {
    answer = server->Route(request);
  } catch (const std::exception& e) {
    // Allocation failures and the like: an answer, never a dropped connection.
    answer = Error(grpc::StatusCode::RESOURCE_EXHAUSTED, e.what());
  }
  MHD_Response* response = MHD_create_response_from_buffer(
      answer.body.size(), answer.body.data(), MHD_RESPMEM_MUST_COPY);
  if (response == nullptr) return MHD_NO;
  MHD_add_response_header(response, MHD_HTTP_HEADER_CONTENT_TYPE, answer.content_type.c_str());
  MHD_add_response_header(response, MHD_HTTP_HEADER_CACHE_CONTROL, answer.cache.c_str());
  for (const auto& [name, value] : SecurityHeaders()) {
    MHD_add_response_header(response, name.c_str(), value.c_str());
  }
  for (const auto& [name, value] : answer.headers) {
    MHD_add_response_header(response, name.c_str(), value.c_str());
  }
  const MHD_Result queued =
      MHD_queue_response(connection, static_cast<unsigned>(answer.status), response);
  MHD_destroy_response(response);
  return queued;
}

// HOST:PORT -> one socket address ([::1]:80 for IPv6).
absl::StatusOr<sockaddr_storage> Resolve(const std::string& listen, socklen_t* length) {
  const size_t colon = listen.rfind(':');
  std::string host = listen.substr(0, colon);
  const std::string port = listen.substr(colon + 1);
  if (absl::StartsWith(host, "[") && absl::EndsWith(host, "]")) host = host.substr(1, host.size() - 2);
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  hints.ai_flags = AI_PASSIVE | AI_NUMERICSERV;
  addrinfo* found = nullptr;
  const int rc = getaddrinfo(host.empty() ? nullptr : host.c_str(), port.c_str(), &hints, &found);
  if (rc != 0 || found == nullptr) {
    return absl::UnavailableError(absl::StrCat("--http-listen: cannot resolve \"", listen,
                                               "\": ", gai_strerror(rc)));
  }
  sockaddr_storage address{};
  std::memcpy(&address, found->ai_addr, found->ai_addrlen);
  *length = found->ai_addrlen;
  freeaddrinfo(found);
  return address;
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
  if (max_connections < 1) return absl::InvalidArgumentError("http connections: must be >= 1");
  return absl::OkStatus();
}

absl::StatusOr<std::unique_ptr<HttpServer>> HttpServer::Start(
    const HttpOptions& options, std::shared_ptr<grpc::Channel> channel,
    const std::string& grpc_address) {
  if (absl::Status st = options.Validate(); !st.ok()) return st;
  std::unique_ptr<HttpServer> s(new HttpServer);
  s->api_ = std::make_unique<JsonApi>(std::move(channel), grpc_address);
  const bool tls = !options.tls_cert.empty();
  if (tls) {
    absl::StatusOr<std::string> cert = ReadPemFile("--tls-cert", options.tls_cert);
    if (!cert.ok()) return cert.status();
    absl::StatusOr<std::string> key = ReadPemFile("--tls-key", options.tls_key);
    if (!key.ok()) return key.status();
    s->tls_cert_pem_ = *std::move(cert);
    s->tls_key_pem_ = *std::move(key);
  }
  socklen_t length = 0;
  absl::StatusOr<sockaddr_storage> address = Resolve(options.listen, &length);
  if (!address.ok()) return address.status();
  unsigned flags = MHD_USE_INTERNAL_POLLING_THREAD | MHD_USE_THREAD_PER_CONNECTION;
  if (address->ss_family == AF_INET6) flags |= MHD_USE_IPv6;
  if (tls) flags |= MHD_USE_TLS;
  MHD_OptionItem items[] = {
      {MHD_OPTION_SOCK_ADDR, 0, &*address},
      {MHD_OPTION_CONNECTION_LIMIT, options.max_connections, nullptr},
      {MHD_OPTION_CONNECTION_TIMEOUT, 120, nullptr},
      {tls ? MHD_OPTION_HTTPS_MEM_CERT : MHD_OPTION_END, 0,
       tls ? const_cast<char*>(s->tls_cert_pem_.c_str()) : nullptr},
      {tls ? MHD_OPTION_HTTPS_MEM_KEY : MHD_OPTION_END, 0,
       tls ? const_cast<char*>(s->tls_key_pem_.c_str()) : nullptr},
      {MHD_OPTION_END, 0, nullptr}};
  s->daemon_ = MHD_start_daemon(flags, 0, nullptr, nullptr, &Answer, s.get(), MHD_OPTION_ARRAY,
                                items, MHD_OPTION_END);
  if (s->daemon_ == nullptr) {
    return absl::UnavailableError(absl::StrCat(
        "--http-listen: cannot serve HTTP", tls ? "S" : "", " on ", options.listen,
        tls ? " (is the port taken, or --tls-cert / --tls-key not a PEM certificate chain and its key?)"
            : " (is the port taken?)"));
  }
  const MHD_DaemonInfo* info = MHD_get_daemon_info(s->daemon_, MHD_DAEMON_INFO_BIND_PORT);
  s->port_ = info != nullptr ? info->port : 0;
  if (s->port_ == 0) {
    s->Stop();
    return absl::UnavailableError(absl::StrCat("--http-listen: cannot serve on ", options.listen));
  }
  return s;
}

HttpServer::~HttpServer() { Stop(); }

void HttpServer::Stop() {
  if (daemon_ == nullptr) return;
  MHD_stop_daemon(daemon_);
  daemon_ = nullptr;
}

HttpResponse HttpServer::Route(const HttpRequest& request) const {
  if (request.path == "/api" || absl::StartsWith(request.path, "/api/")) {
    return api_->Handle(request);
  }
  if (request.method != "GET" && request.method != "HEAD") {
    HttpResponse r = Body(405, "text/plain; charset=utf-8", "the pages are read-only (GET)\n");
    r.headers.emplace_back("Allow", "GET");
    return r;
  }
  return StaticPage(request);
}

}  // namespace crirl::http
