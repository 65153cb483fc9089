#include "server/server.h"

#include <openssl/bio.h>
#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/x509.h>

#include <utility>
#include <vector>

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/health_check_service_interface.h>

#include "absl/strings/str_cat.h"
#include "absl/time/time.h"
#include "core/base/status_macros.h"
#include "server/http/pem_file.h"
#include "server/service/rpc_interceptor.h"

namespace crirl::server {

absl::Status CheckKeyMatchesCertificate(const std::string& cert_pem, const std::string& key_pem,
                                        const std::string& cert_file,
                                        const std::string& key_file) {
  BIO* cert_bio = BIO_new_mem_buf(cert_pem.data(), static_cast<int>(cert_pem.size()));
  X509* x509 = PEM_read_bio_X509(cert_bio, nullptr, nullptr, nullptr);
  BIO_free(cert_bio);
  if (x509 == nullptr) {
    return absl::InvalidArgumentError(
        absl::StrCat("--tls-cert: '", cert_file, "' holds no PEM certificate"));
  }
  BIO* key_bio = BIO_new_mem_buf(key_pem.data(), static_cast<int>(key_pem.size()));
  EVP_PKEY* pkey = PEM_read_bio_PrivateKey(key_bio, nullptr, nullptr, nullptr);
  BIO_free(key_bio);
  absl::Status st;
  if (pkey == nullptr) {
    st = absl::InvalidArgumentError(absl::StrCat(
        "--tls-key: '", key_file, "' holds no PEM private key (or it is encrypted)"));
  } else if (X509_check_private_key(x509, pkey) != 1) {
    st = absl::InvalidArgumentError(
        absl::StrCat("--tls-key: '", key_file, "' is not the private key of the certificate in '",
                     cert_file, "' (--tls-cert); give the key that was made with it"));
  }
  ERR_clear_error();
  EVP_PKEY_free(pkey);
  X509_free(x509);
  return st;
}

absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> TlsCredentials(
    const std::string& cert_file, const std::string& key_file, const std::string& client_ca_file) {
  grpc::SslServerCredentialsOptions ssl(
      client_ca_file.empty() ? GRPC_SSL_DONT_REQUEST_CLIENT_CERTIFICATE
                             : GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY);
  grpc::SslServerCredentialsOptions::PemKeyCertPair pair;
  auto cert = http::ReadPemFile("--tls-cert", cert_file);
  if (!cert.ok()) return cert.status();
  auto key = http::ReadPemFile("--tls-key", key_file);
  if (!key.ok()) return key.status();
  // gRPC reports a key that does not belong to the certificate only when the
  // port is bound ("cannot listen ..."), which reads like a port clash.
  CRIRL_RETURN_IF_ERROR(CheckKeyMatchesCertificate(*cert, *key, cert_file, key_file));
  pair.cert_chain = *std::move(cert);
  pair.private_key = *std::move(key);
  ssl.pem_key_cert_pairs.push_back(std::move(pair));
  if (!client_ca_file.empty()) {
    auto ca = http::ReadPemFile("--tls-client-ca", client_ca_file);
    if (!ca.ok()) return ca.status();
    ssl.pem_root_certs = *std::move(ca);
  }
  return grpc::SslServerCredentials(ssl);
}

std::string BoundAddress(const std::string& listen, int port) {
  return absl::StrCat(listen.substr(0, listen.rfind(':')), ":", port);
}

absl::StatusOr<std::unique_ptr<Server>> Server::BuildAndStart(jobs::JobStore* store,
                                                              ServerOptions options) {
  std::unique_ptr<Server> s(new Server);
  s->options_ = std::move(options);
  const ServerOptions& o = s->options_;
  auto manager = jobs::JobManager::Start(store, o.jobs);
  if (!manager.ok()) {
    return absl::Status(manager.status().code(),
                        absl::StrCat("cannot start the job manager: ", manager.status().ToString()));
  }
  s->manager_ = *std::move(manager);
  s->jobs_stopped_ = false;
  s->service_ = std::make_unique<service::CrIrlServiceImpl>(store, s->manager_.get(), o.service);

  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  // One server per port: a second one on a taken port fails to bind
  // instead of sharing it (and splitting the clients between two stores).
  builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);
  builder.AddListeningPort(o.listen,
                           o.credentials ? o.credentials : grpc::InsecureServerCredentials(),
                           &s->port_);
  service::ConfigureServerBuilder(o.service, &builder);
  std::vector<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>> interceptors;
  interceptors.push_back(service::MakeParseFailureInterceptorFactory());
  builder.experimental().SetInterceptorCreators(std::move(interceptors));
  builder.RegisterService(s->service_.get());
  s->grpc_ = builder.BuildAndStart();
  if (s->grpc_ == nullptr || s->port_ == 0) {
    s->grpc_.reset();
    s->manager_->Shutdown();
    s->jobs_stopped_ = true;
    s->shut_down_ = true;
    return absl::UnavailableError(
        absl::StrCat("cannot listen on ", o.listen, " (is another server using the port?)"));
  }
  if (!o.http.listen.empty()) {
    grpc::ChannelArguments args;
    args.SetMaxReceiveMessageSize(-1);
    auto http = http::HttpServer::Start(o.http, s->grpc_->InProcessChannel(args), s->address());
    if (!http.ok()) {
      s->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(2),
                  absl::InfiniteFuture());
      return http.status();
    }
    s->http_ = *std::move(http);
  }
  return s;
}

Server::~Server() {
  Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(2), absl::InfiniteFuture());
}

std::string Server::address() const { return BoundAddress(options_.listen, port_); }

bool Server::Shutdown(std::chrono::system_clock::time_point deadline) {
  return Shutdown(deadline, absl::FromChrono(deadline));
}

bool Server::Shutdown(std::chrono::system_clock::time_point deadline, absl::Time jobs_deadline) {
  if (shut_down_) return jobs_stopped_;
  shut_down_ = true;
  if (http_ != nullptr) http_->Stop();
  if (grpc::HealthCheckServiceInterface* health = grpc_->GetHealthCheckService()) {
    health->Shutdown();
  }
  manager_->BeginShutdown();
  service_->BeginShutdown();
  grpc_->Shutdown(deadline);
  grpc_->Wait();
  jobs_stopped_ = manager_->Shutdown(jobs_deadline);
  return jobs_stopped_;
}

}  // namespace crirl::server
