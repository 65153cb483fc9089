// Bearer-token authentication and tenants. A tokens file holds one
// "TOKEN TENANT [ROLE]" a line (ROLE "user", the default, or "admin"; blank
// lines and lines starting with '#' are skipped); clients send
// "authorization: Bearer TOKEN" metadata. Tokens are compared in constant
// time (CRYPTO_memcmp over the sha-256 of every configured token, with no
// early exit), so the time of a refusal says nothing about how much of a
// token matched. Reload() (on SIGHUP) replaces the tokens atomically and
// keeps the old ones when the file is invalid.
#ifndef CRIRL_SERVER_SERVICE_AUTH_H_
#define CRIRL_SERVER_SERVICE_AUTH_H_

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <grpcpp/grpcpp.h>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "server/jobs/job_store.h"

namespace crirl::service {

// Who is calling: their tenant and whether they may see every tenant's rows.
struct Principal {
  std::string tenant;
  bool admin = false;
  jobs::Scope scope() const {
    return admin ? jobs::Scope::All(tenant) : jobs::Scope::Tenant(tenant);
  }
};

class TokenAuthenticator {
 public:
  // Reads and validates the file: InvalidArgument naming "path:line" for a
  // malformed line, an unknown role or a repeated token; NotFound / other
  // codes when it cannot be read.
  static absl::StatusOr<std::unique_ptr<TokenAuthenticator>> FromFile(const std::string& path);

  // Re-reads the file. On error the previous tokens stay in force.
  absl::Status Reload();

  // UNAUTHENTICATED unless `authorization` is "Bearer <token>" for a
  // configured token (the message never echoes the token).
  absl::StatusOr<Principal> Authenticate(const std::string& authorization) const;

  int32_t size() const;

  // Counts the successful Reload()s: a long-lived call re-checks its token
  // when this changed (so a token removed from the file ends its streams).
  uint64_t generation() const { return generation_.load(std::memory_order_acquire); }

 private:
  struct Entry {
    std::array<unsigned char, 32> digest;  // sha-256 of the token
    Principal principal;
  };
  explicit TokenAuthenticator(std::string path) : path_(std::move(path)) {}
  static absl::StatusOr<std::vector<Entry>> Parse(const std::string& path);

  const std::string path_;
  mutable absl::Mutex mu_;
  std::vector<Entry> entries_ ABSL_GUARDED_BY(mu_);
  std::atomic<uint64_t> generation_{0};
};

// PERMISSION_DENIED naming `flag` when every user may write `path` (a
// secrets file anyone could change).
absl::Status RefuseWorldWritable(const std::string& path, const std::string& flag);

// The one token a file holds (surrounding whitespace dropped): 16 to 4096
// characters without spaces; NotFound / PermissionDenied (world-writable) /
// InvalidArgument naming `flag` otherwise.
absl::StatusOr<std::string> ReadTokenFile(const std::string& path, const std::string& flag);

// For a stream: OK while the caller of `context` still authenticates. With
// `auth` null always OK; otherwise the token is checked again only when the
// tokens were reloaded since *seen_generation (updated). UNAUTHENTICATED
// "the token was revoked ..." once it no longer authenticates.
absl::Status StillAuthenticated(const TokenAuthenticator* auth,
                                const grpc::ServerContext& context,
                                uint64_t* seen_generation);

// The caller of `context`: with `auth` null (no --auth_tokens_file), the
// single tenant "" with the admin role (everything is one tenant's).
absl::StatusOr<Principal> Authenticate(const TokenAuthenticator* auth,
                                       const grpc::ServerContext& context);

}  // namespace crirl::service

#endif  // CRIRL_SERVER_SERVICE_AUTH_H_
