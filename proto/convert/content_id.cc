#include "proto/convert/content_id.h"

#include <openssl/evp.h>

#include "absl/status/status.h"
#include "google/protobuf/io/coded_stream.h"
#include "google/protobuf/io/zero_copy_stream_impl_lite.h"

namespace crirl::convert {
namespace {

std::string FormatId(const unsigned char* digest, unsigned int length) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out = "sha256:";
  out.reserve(7 + 2 * length);
  for (unsigned int i = 0; i < length; ++i) {
    out.push_back(kHex[digest[i] >> 4]);
    out.push_back(kHex[digest[i] & 0xf]);
  }
  return out;
}

}  // namespace

absl::StatusOr<std::string> ContentId(std::string_view bytes) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  if (EVP_Digest(bytes.data(), bytes.size(), digest, &length, EVP_sha256(), nullptr) != 1) {
    return absl::InternalError("content id: OpenSSL EVP_Digest(sha256) failed");
  }
  return FormatId(digest, length);
}

struct ContentHasher::State {
  EVP_MD_CTX* ctx = nullptr;
  bool ok = false;  // the context is initialised and every update succeeded
  bool finished = false;
  ~State() { EVP_MD_CTX_free(ctx); }
};

ContentHasher::ContentHasher() : state_(std::make_unique<State>()) {
  state_->ctx = EVP_MD_CTX_new();
  state_->ok = state_->ctx != nullptr &&
               EVP_DigestInit_ex(state_->ctx, EVP_sha256(), nullptr) == 1;
}

ContentHasher::~ContentHasher() = default;
ContentHasher::ContentHasher(ContentHasher&&) noexcept = default;
ContentHasher& ContentHasher::operator=(ContentHasher&&) noexcept = default;

void ContentHasher::Update(std::string_view bytes) {
  if (!state_->ok || state_->finished || bytes.empty()) return;
  state_->ok = EVP_DigestUpdate(state_->ctx, bytes.data(), bytes.size()) == 1;
}

absl::StatusOr<std::string> ContentHasher::Finish() {
  if (state_->finished) {
    return absl::FailedPreconditionError("content id: the hash was already finished");
  }
  state_->finished = true;
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  if (!state_->ok || EVP_DigestFinal_ex(state_->ctx, digest, &length) != 1) {
    return absl::InternalError("content id: OpenSSL EVP_Digest(sha256) failed");
  }
  return FormatId(digest, length);
}

std::string SerializeDeterministic(const google::protobuf::MessageLite& message) {
  std::string out;
  {
    google::protobuf::io::StringOutputStream stream(&out);
    google::protobuf::io::CodedOutputStream coded(&stream);
    coded.SetSerializationDeterministic(true);
    // Sizes every sub-message first, then writes through the stream's
    // deterministic flag (map entries in key order).
    message.SerializeToCodedStream(&coded);
  }
  return out;
}

}  // namespace crirl::convert
