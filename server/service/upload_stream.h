// Reading an UploadDataset stream: one message at a time off the raw byte
// stream (chunks in canonical framing handed to the DatasetBuilder as bytes,
// without a parse into messages), and the integrity fields a client
// announces in the header or the trailer.
#ifndef CRIRL_SERVER_SERVICE_UPLOAD_STREAM_H_
#define CRIRL_SERVER_SERVICE_UPLOAD_STREAM_H_

#include <cstdint>
#include <string>

#include <google/protobuf/arena.h>
#include <grpcpp/support/byte_buffer.h>
#include <grpcpp/support/sync_stream.h>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "crirl/v1/crirl.pb.h"
#include "proto/convert/dataset_builder.h"

namespace crirl::service {

// Reads the next message of the upload into a new message on `arena`
// (`*message`). False at the end of the stream (or when the call ended); an
// error for bytes that are not an UploadDatasetRequest.
// With `builder` (after the header, before a trailer), a chunk message in
// canonical form goes straight to builder->TryAddSerializedChunk, skipping
// the parse into messages; *message is then null. `flat` holds the bytes of
// a message that arrived in several slices.
absl::StatusOr<bool> ReadUploadMessage(grpc::ServerReader<grpc::ByteBuffer>* reader,
                                       int64_t index, google::protobuf::Arena* arena,
                                       v1::UploadDatasetRequest** message,
                                       convert::DatasetBuilder* builder = nullptr,
                                       std::string* flat = nullptr);

// "sha256:<hex>" or "<hex>" -> "sha256:<hex>" lowercase.
std::string NormalizeSha256(const std::string& value);

struct UploadIntegrity {
  std::string sha256;  // normalised ("sha256:<hex>"); empty: not announced
  const char* sha256_field = "header";
  bool check_steps = false;
  int64_t steps = 0;
  const char* steps_field = "header";

  // `where` is "header" or "trailer". InvalidArgument naming the field
  // for a malformed value or one announced twice.
  absl::Status Announce(const char* where, const std::string& expected_sha256, bool has_steps,
                        int64_t expected_steps);
};

}  // namespace crirl::service

#endif  // CRIRL_SERVER_SERVICE_UPLOAD_STREAM_H_
