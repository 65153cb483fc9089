#include "proto/convert/upload_chunks.h"

#include <cstring>

#include <google/protobuf/io/coded_stream.h>

#include "crirl/v1/crirl.pb.h"
#include "crirl/v1/store.pb.h"
#include "proto/convert/dataset_builder.h"

namespace crirl::convert {
namespace {

// Room before the steps for the request's tag and length (1 + 10 bytes).
constexpr size_t kHeadroom = 11;
constexpr int kContentField = v1::store::DatasetContent::kContinuousStepsFieldNumber;
// Length-delimited tags: StepChunk.continuous_steps and
// UploadDatasetRequest.chunk.
constexpr char kChunkStepTag = (v1::StepChunk::kContinuousStepsFieldNumber << 3) | 2;
constexpr uint8_t kRequestChunkTag = (v1::UploadDatasetRequest::kChunkFieldNumber << 3) | 2;

}  // namespace

ContinuousChunkEncoder::ContinuousChunkEncoder(int32_t state_dim, int32_t action_dim,
                                               size_t chunk_bytes)
    : state_dim_(state_dim), action_dim_(action_dim), chunk_bytes_(chunk_bytes) {
  message_.reserve(kHeadroom + chunk_bytes + 4096);
  message_.resize(kHeadroom);
}

bool ContinuousChunkEncoder::Add(const ContinuousEpisodeRows& rows, int64_t episode) {
  if (taken_) {  // the bytes Take returned are no longer needed
    message_.resize(kHeadroom);
    taken_ = false;
  }
  for (int64_t t = 0; t < rows.num_steps; ++t) {
    step_offsets_.push_back(message_.size());
    AppendContinuousStepField(kContentField, episode, static_cast<int32_t>(t),
                              rows.states + t * state_dim_, state_dim_,
                              rows.actions + t * action_dim_, action_dim_,
                              rows.rewards != nullptr ? rows.rewards + t : nullptr,
                              rows.terminated && t + 1 == rows.num_steps, &message_);
  }
  num_steps_ += rows.num_steps;
  return message_.size() - kHeadroom >= chunk_bytes_;
}

bool ContinuousChunkEncoder::empty() const { return taken_ || message_.size() == kHeadroom; }

std::string_view ContinuousChunkEncoder::Take(ContentHasher* hasher) {
  if (empty()) return {};
  const size_t payload = message_.size() - kHeadroom;
  hasher->Update(std::string_view(message_).substr(kHeadroom));
  for (const size_t offset : step_offsets_) message_[offset] = kChunkStepTag;
  // UploadDatasetRequest.chunk = the StepChunk bytes, framed in the headroom.
  uint8_t prefix[1 + 10];
  prefix[0] = kRequestChunkTag;
  const size_t prefix_size =
      google::protobuf::io::CodedOutputStream::WriteVarint64ToArray(payload, prefix + 1) - prefix;
  char* start = message_.data() + kHeadroom - prefix_size;
  std::memcpy(start, prefix, prefix_size);
  step_offsets_.clear();
  taken_ = true;
  return std::string_view(start, prefix_size + payload);
}

}  // namespace crirl::convert
