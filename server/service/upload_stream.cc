#include "server/service/upload_stream.h"

#include <string_view>
#include <vector>

#include <google/protobuf/io/coded_stream.h>
#include <grpcpp/impl/codegen/proto_utils.h>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"

namespace crirl::service {
namespace {

// UploadDatasetRequest{chunk = 2} whose framing is canonical (one tag, the
// shortest length, nothing after), handed to the builder as bytes.
bool TryAddRawChunk(grpc::ByteBuffer& buffer, convert::DatasetBuilder* builder,
                    std::string* flat) {
  std::vector<grpc::Slice> slices;
  if (!buffer.Dump(&slices).ok() || slices.empty()) return false;
  std::string_view bytes;
  if (slices.size() == 1) {
    bytes = std::string_view(reinterpret_cast<const char*>(slices[0].begin()), slices[0].size());
  } else {
    flat->clear();
    for (const grpc::Slice& s : slices) {
      flat->append(reinterpret_cast<const char*>(s.begin()), s.size());
    }
    bytes = *flat;
  }
  if (bytes.size() < 2 || bytes[0] != static_cast<char>(
                                          (v1::UploadDatasetRequest::kChunkFieldNumber << 3) | 2)) {
    return false;
  }
  google::protobuf::io::CodedInputStream in(reinterpret_cast<const uint8_t*>(bytes.data()) + 1,
                                            static_cast<int>(bytes.size() - 1));
  uint32_t length = 0;
  if (!in.ReadVarint32(&length)) return false;
  const size_t prefix = 1 + static_cast<size_t>(in.CurrentPosition());
  if (prefix != 1 + google::protobuf::io::CodedOutputStream::VarintSize32(length) ||
      prefix + length != bytes.size()) {
    return false;
  }
  return builder->TryAddSerializedChunk(bytes.substr(prefix));
}

}  // namespace

absl::StatusOr<bool> ReadUploadMessage(grpc::ServerReader<grpc::ByteBuffer>* reader,
                                       int64_t index, google::protobuf::Arena* arena,
                                       v1::UploadDatasetRequest** message,
                                       convert::DatasetBuilder* builder, std::string* flat) {
  grpc::ByteBuffer buffer;
  if (!reader->Read(&buffer)) return false;
  if (builder != nullptr && TryAddRawChunk(buffer, builder, flat)) {
    *message = nullptr;
    return true;
  }
  *message = google::protobuf::Arena::CreateMessage<v1::UploadDatasetRequest>(arena);
  const grpc::Status parsed =
      grpc::SerializationTraits<v1::UploadDatasetRequest>::Deserialize(&buffer, *message);
  if (!parsed.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "message ", index, ": not a valid crirl.v1.UploadDatasetRequest (cannot parse); "
        "nothing was stored"));
  }
  return true;
}

// "sha256:<hex>" or "<hex>" -> "sha256:<hex>" lowercase.
std::string NormalizeSha256(const std::string& value) {
  std::string hex = absl::AsciiStrToLower(value);
  if (absl::StartsWith(hex, "sha256:")) hex = hex.substr(7);
  return "sha256:" + hex;
}

absl::Status UploadIntegrity::Announce(const char* where, const std::string& expected_sha256,
                                       bool has_steps, int64_t expected_steps) {
  if (!expected_sha256.empty()) {
    if (!sha256.empty()) {
      return absl::InvalidArgumentError(absl::StrCat(
          where, ".expected_sha256: already announced in the ", sha256_field));
    }
    const std::string normal = NormalizeSha256(expected_sha256);
    if (normal.size() != 7 + 64 ||
        normal.find_first_not_of("0123456789abcdef", 7) != std::string::npos) {
      return absl::InvalidArgumentError(absl::StrCat(
          where, ".expected_sha256: not 64 hex digits (optionally after \"sha256:\")"));
    }
    sha256 = normal;
    sha256_field = where;
  }
  if (has_steps) {
    if (check_steps) {
      return absl::InvalidArgumentError(absl::StrCat(
          where, ".expected_num_steps: already announced in the ", steps_field));
    }
    if (expected_steps < 1) {
      return absl::InvalidArgumentError(absl::StrCat(
          where, ".expected_num_steps: ", expected_steps, " must be >= 1"));
    }
    check_steps = true;
    steps = expected_steps;
    steps_field = where;
  }
  return absl::OkStatus();
}

}  // namespace crirl::service
