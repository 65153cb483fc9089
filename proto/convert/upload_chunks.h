// The client's side of the upload framing (the server's is
// DatasetBuilder::TryAddSerializedChunk): the chunks of a streaming
// continuous upload built as bytes. Each step is encoded once, as the
// canonical content's step field (AppendContinuousStepField), hashed into
// the content id, then relabelled as the chunk's step field (the two differ
// only in the tag byte) and framed as one serialised
// UploadDatasetRequest{chunk}: byte for byte what protobuf would serialise,
// without building a message per step.
#ifndef CRIRL_PROTO_CONVERT_UPLOAD_CHUNKS_H_
#define CRIRL_PROTO_CONVERT_UPLOAD_CHUNKS_H_

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "core/continuous/continuous_dataset.h"
#include "proto/convert/content_id.h"

namespace crirl::convert {

class ContinuousChunkEncoder {
 public:
  // A chunk is full past `chunk_bytes` bytes of steps.
  ContinuousChunkEncoder(int32_t state_dim, int32_t action_dim, size_t chunk_bytes);

  // Appends the episode's steps (numbered `episode`); true when the chunk is
  // full.
  bool Add(const ContinuousEpisodeRows& rows, int64_t episode);

  bool empty() const;
  // Steps added in all (not only the pending chunk's).
  int64_t num_steps() const { return num_steps_; }

  // Hashes the pending steps into `hasher` and returns them as one
  // serialised UploadDatasetRequest{chunk} (empty when nothing is pending);
  // the encoder is empty after. The bytes are valid until the next Add.
  std::string_view Take(ContentHasher* hasher);

 private:
  const int32_t state_dim_, action_dim_;
  const size_t chunk_bytes_;
  std::string message_;               // headroom for the framing, then the steps
  std::vector<size_t> step_offsets_;  // where each pending step's tag is
  bool taken_ = false;                // message_ holds the chunk Take returned
  int64_t num_steps_ = 0;
};

}  // namespace crirl::convert

#endif  // CRIRL_PROTO_CONVERT_UPLOAD_CHUNKS_H_
