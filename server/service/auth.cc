#include "server/service/auth.h"

#include <sys/stat.h>

#include <openssl/crypto.h>
#include <openssl/evp.h>

#include <fstream>
#include <set>
#include <sstream>
#include <utility>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "core/base/status_macros.h"

namespace crirl::service {
namespace {

std::array<unsigned char, 32> Sha256(absl::string_view bytes) {
  std::array<unsigned char, 32> out{};
  unsigned int length = 0;
  EVP_Digest(bytes.data(), bytes.size(), out.data(), &length, EVP_sha256(), nullptr);
  return out;
}

constexpr size_t kMaxTokenLength = 4096;

}  // namespace

absl::Status RefuseWorldWritable(const std::string& path, const std::string& flag) {
  // Whoever can write the file can give themselves a token (an admin one):
  // a file every user may write is refused, not silently trusted.
  struct stat st {};
  if (stat(path.c_str(), &st) == 0 && (st.st_mode & S_IWOTH) != 0) {
    return absl::PermissionDeniedError(absl::StrFormat(
        "%s: '%s' is writable by every user (mode %04o), so anyone on this host could change "
        "the token; chmod o-w '%s' (0600 is usual)",
        flag, path, st.st_mode & 07777, path));
  }
  return absl::OkStatus();
}

absl::StatusOr<std::string> ReadTokenFile(const std::string& path, const std::string& flag) {
  std::ifstream in(path);
  if (!in) return absl::NotFoundError(absl::StrCat(flag, ": cannot read '", path, "'"));
  CRIRL_RETURN_IF_ERROR(RefuseWorldWritable(path, flag));
  std::ostringstream text;
  text << in.rdbuf();
  const std::string token(absl::StripAsciiWhitespace(text.str()));
  if (token.size() < 16 || token.size() > kMaxTokenLength ||
      token.find_first_of(" \t\r\n") != std::string::npos) {
    return absl::InvalidArgumentError(absl::StrCat(
        flag, ": '", path, "' must hold one token of 16 to ", kMaxTokenLength,
        " characters without spaces"));
  }
  return token;
}

absl::StatusOr<std::vector<TokenAuthenticator::Entry>> TokenAuthenticator::Parse(
    const std::string& path) {
  std::ifstream in(path);
  if (!in) return absl::NotFoundError(absl::StrCat("--auth-tokens-file: cannot read '", path, "'"));
  CRIRL_RETURN_IF_ERROR(RefuseWorldWritable(path, "--auth-tokens-file"));
  std::vector<Entry> entries;
  std::set<std::array<unsigned char, 32>> seen;
  std::string line;
  int line_number = 0;
  while (std::getline(in, line)) {
    ++line_number;
    const absl::string_view trimmed = absl::StripAsciiWhitespace(line);
    if (trimmed.empty() || absl::StartsWith(trimmed, "#")) continue;
    const std::vector<absl::string_view> fields =
        absl::StrSplit(trimmed, absl::ByAnyChar(" \t"), absl::SkipEmpty());
    const std::string where = absl::StrCat(path, ":", line_number);
    if (fields.size() < 2 || fields.size() > 3) {
      return absl::InvalidArgumentError(absl::StrCat(
          where, ": expected \"TOKEN TENANT [ROLE]\", found ", fields.size(), " field(s)"));
    }
    if (fields[0].size() < 16 || fields[0].size() > kMaxTokenLength) {
      return absl::InvalidArgumentError(
          absl::StrCat(where, ": the token must have 16 to ", kMaxTokenLength, " characters"));
    }
    Entry e;
    e.digest = Sha256(fields[0]);
    e.principal.tenant = std::string(fields[1]);
    if (fields.size() == 3) {
      if (fields[2] == "admin") {
        e.principal.admin = true;
      } else if (fields[2] != "user") {
        return absl::InvalidArgumentError(
            absl::StrCat(where, ": role '", fields[2], "' is not user or admin"));
      }
    }
    if (!seen.insert(e.digest).second) {
      return absl::InvalidArgumentError(absl::StrCat(where, ": the token repeats an earlier one"));
    }
    entries.push_back(std::move(e));
  }
  if (entries.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("--auth-tokens-file: '", path, "' has no tokens (nobody could call)"));
  }
  return entries;
}

absl::StatusOr<std::unique_ptr<TokenAuthenticator>> TokenAuthenticator::FromFile(
    const std::string& path) {
  std::unique_ptr<TokenAuthenticator> auth(new TokenAuthenticator(path));
  CRIRL_RETURN_IF_ERROR(auth->Reload());
  return auth;
}

absl::Status TokenAuthenticator::Reload() {
  CRIRL_ASSIGN_OR_RETURN(std::vector<Entry> entries, Parse(path_));
  {
    absl::MutexLock lock(&mu_);
    entries_ = std::move(entries);
  }
  generation_.fetch_add(1, std::memory_order_acq_rel);
  return absl::OkStatus();
}

int32_t TokenAuthenticator::size() const {
  absl::MutexLock lock(&mu_);
  return static_cast<int32_t>(entries_.size());
}

absl::StatusOr<Principal> TokenAuthenticator::Authenticate(
    const std::string& authorization) const {
  constexpr absl::string_view kBearer = "Bearer ";
  if (authorization.empty()) {
    return absl::UnauthenticatedError(
        "authorization: this server needs a bearer token (metadata \"authorization: Bearer "
        "<token>\"; the CLI takes --token or CRIRL_TOKEN)");
  }
  if (!absl::StartsWithIgnoreCase(authorization, kBearer) ||
      authorization.size() > kBearer.size() + kMaxTokenLength) {
    return absl::UnauthenticatedError("authorization: not \"Bearer <token>\"");
  }
  const std::array<unsigned char, 32> digest =
      Sha256(absl::string_view(authorization).substr(kBearer.size()));
  absl::MutexLock lock(&mu_);
  const Entry* match = nullptr;
  // Every entry is compared: no early exit.
  for (const Entry& e : entries_) {
    if (CRYPTO_memcmp(e.digest.data(), digest.data(), digest.size()) == 0) match = &e;
  }
  if (match == nullptr) return absl::UnauthenticatedError("authorization: unknown token");
  return match->principal;
}

absl::StatusOr<Principal> Authenticate(const TokenAuthenticator* auth,
                                       const grpc::ServerContext& context) {
  if (auth == nullptr) return Principal{"", true};
  const auto& metadata = context.client_metadata();
  const auto it = metadata.find("authorization");
  const std::string value =
      it == metadata.end() ? std::string() : std::string(it->second.data(), it->second.size());
  return auth->Authenticate(value);
}

absl::Status StillAuthenticated(const TokenAuthenticator* auth,
                                const grpc::ServerContext& context,
                                uint64_t* seen_generation) {
  if (auth == nullptr) return absl::OkStatus();
  const uint64_t now = auth->generation();
  if (now == *seen_generation) return absl::OkStatus();
  *seen_generation = now;
  const absl::Status st = Authenticate(auth, context).status();
  if (st.ok()) return st;
  return absl::UnauthenticatedError(
      "the token was revoked while the stream was open (the server reloaded its tokens "
      "file); the stream ended");
}

}  // namespace crirl::service
