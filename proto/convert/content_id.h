// Content ids of stored messages: the sha-256 of a deterministic
// serialisation, so equal content gives equal ids whatever the order in
// which map entries were inserted.
#ifndef CRIRL_PROTO_CONVERT_CONTENT_ID_H_
#define CRIRL_PROTO_CONVERT_CONTENT_ID_H_

#include <memory>
#include <string>
#include <string_view>

#include "absl/status/statusor.h"
#include "google/protobuf/message_lite.h"

namespace crirl::convert {

// sha-256 of `bytes` as "sha256:<64 lowercase hex>". Internal if OpenSSL
// fails (only on allocation failure inside it).
absl::StatusOr<std::string> ContentId(std::string_view bytes);

// The same id computed over bytes that arrive in pieces: Update(a);
// Update(b); Finish() == ContentId(a + b). Finish ends the hash (a second
// call is FailedPrecondition); Internal as for ContentId.
class ContentHasher {
 public:
  ContentHasher();
  ~ContentHasher();
  ContentHasher(ContentHasher&&) noexcept;
  ContentHasher& operator=(ContentHasher&&) noexcept;

  void Update(std::string_view bytes);
  absl::StatusOr<std::string> Finish();

 private:
  struct State;
  std::unique_ptr<State> state_;
};

// The deterministic serialisation of `message` (map entries sorted by key),
// so equal messages give equal bytes whatever the map insertion order. Used
// for content ids and for comparing job specs (request_id idempotency).
std::string SerializeDeterministic(const google::protobuf::MessageLite& message);

}  // namespace crirl::convert

#endif  // CRIRL_PROTO_CONVERT_CONTENT_ID_H_
