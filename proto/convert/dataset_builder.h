// Validation of an upload as it streams in: the dataset header on its own,
// then every step against it, building the canonical stored content.
// Errors are InvalidArgument naming the field as the client wrote it, e.g.
// "header.gamma: 1.5 is outside (0, 1]" or
// "chunk.finite_steps[3].state: 512 is out of range [0, 501)".
#ifndef CRIRL_PROTO_CONVERT_DATASET_BUILDER_H_
#define CRIRL_PROTO_CONVERT_DATASET_BUILDER_H_

#include <cstdint>
#include <string>
#include <string_view>
#include <unordered_set>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "crirl/v1/crirl.pb.h"
#include "crirl/v1/store.pb.h"
#include "proto/convert/content_id.h"
#include "proto/convert/mapped_bytes.h"
#include "google/protobuf/message_lite.h"
#include "google/protobuf/repeated_ptr_field.h"

namespace crirl::convert {

// Checks a dataset header on its own (domain set, sizes > 0, feature rows
// consistent, gamma in (0, 1], horizon >= 0, absorbing state in range).
absl::Status ValidateHeader(const v1::DatasetHeader& header);

// The bytes the canonical content's serialisation begins with: its header
// field (the header without the integrity fields, serialised
// deterministically). The content id is the sha-256 of these bytes followed
// by every step field (AppendContinuousStepField with field number
// v1::store::DatasetContent::kContinuousStepsFieldNumber).
std::string ContentPrefix(const v1::DatasetHeader& header);

// Appends a v1::ContinuousStep as the length-delimited field `field_number`
// (1..15) of its parent to `out`: byte for byte what protobuf's
// serialisation of the parent gives for that element (the message object is
// never built). `reward` is null for a step without one; state and action
// are `state_dim` / `action_dim` values (>= 1).
void AppendContinuousStepField(int field_number, int64_t episode, int32_t t, const double* state,
                               int32_t state_dim, const double* action, int32_t action_dim,
                               const double* reward, bool done, std::string* out);

// Incrementally builds the canonical DatasetContent of an upload: checks every
// step against the header as it arrives (ids in range, dims, finite values,
// episode/time order: t = 0, 1, ... within an episode, an episode id may not
// reappear after another, done only on the last step of an episode,
// rewards on every step or none), renumbers episodes 0, 1, ..., and counts
// bytes so the caller can enforce a size limit.
//
// The content is kept as its deterministic serialisation, appended step by
// step (header first, then the steps in order: exactly the bytes
// SerializeDeterministic gives for the message), and hashed as it grows, so
// an upload costs about its serialised size in memory rather than one heap
// message per step, and the id needs no second pass.
class DatasetBuilder {
 public:
  // What the builder keeps of the accepted steps.
  enum class Keep {
    kContent,  // the serialised content, to store it
    kIdOnly,   // only the running sha-256 and the counts (a client computing
               // the id and step count it announces); Finish has no content
  };

  // InvalidArgument if the header is invalid.
  static absl::StatusOr<DatasetBuilder> Create(const v1::DatasetHeader& header,
                                               Keep keep = Keep::kContent);
  // Appends a chunk; the first error sticks (later calls return it again).
  absl::Status Add(const v1::StepChunk& chunk);
  // Add of a serialised StepChunk without parsing it into messages, when
  // the bytes are continuous steps exactly as protobuf serialises them
  // (AppendContinuousStepField: fields in order, defaults left out, packed
  // values, shortest varints, no unknown fields) with episodes already
  // numbered 0, 1, ..., and every step is accepted: then the same content,
  // counts and hash as Add, and true. Otherwise false with nothing changed:
  // the caller parses the bytes and calls Add, which reports any error.
  bool TryAddSerializedChunk(std::string_view chunk_bytes);
  int64_t num_steps() const { return num_steps_; }
  int64_t num_episodes() const { return episodes_; }
  // Serialized size so far (bytes).
  int64_t size_bytes() const { return size_bytes_; }
  // Finishes: InvalidArgument if no steps. Fills `info` (when not null) with
  // the id ("sha256:<hex>" of the deterministic serialisation of the
  // content), the stored header and the counts, and returns that
  // serialisation (what a store keeps; empty with Keep::kIdOnly).
  absl::StatusOr<MappedBytes> FinishBytes(v1::DatasetInfo* info);
  // FinishBytes parsed back into the message (FailedPrecondition with
  // Keep::kIdOnly). Costs a message per step: for tests and small data.
  absl::StatusOr<v1::store::DatasetContent> Finish(v1::DatasetInfo* info);

 private:
  DatasetBuilder() = default;
  // Checks and appends steps of one kind; `kind` names the chunk field
  // ("finite_steps") for error messages.
  template <typename StepT>
  absl::Status AddSteps(const google::protobuf::RepeatedPtrField<StepT>& steps, const char* kind,
                        StepT* scratch);
  // Episode/time-order checks shared by both step kinds; `field` names the
  // step ("chunk.finite_steps[3]") and is only called on an error. Returns
  // the renumbered episode id.
  template <typename FieldName>
  absl::StatusOr<int64_t> CheckOrder(const FieldName& field, int64_t episode, int32_t t,
                                     bool has_reward, bool done);
  // Appends `step` as one element of the content's repeated step field.
  void AppendStep(int field_number, const google::protobuf::MessageLite& step);

  v1::DatasetHeader header_;  // as stored: without the integrity fields
  Keep keep_ = Keep::kContent;
  MappedBytes bytes_;      // the serialised content (kIdOnly: the current chunk's)
  size_t hashed_ = 0;      // bytes_[0, hashed_) went into hasher_
  ContentHasher hasher_;
  v1::FiniteStep finite_scratch_;  // a step whose episode id is renumbered
  v1::ContinuousStep continuous_scratch_;
  absl::Status error_;
  int64_t last_episode_ = -1;  // the client's id of the current episode
  int64_t episodes_ = 0;
  int32_t expected_t_ = 0;
  bool last_done_ = false;
  int have_reward_ = -1;  // -1 unknown, 0 none, 1 all
  bool finite_ = true;
  bool finished_ = false;
  int64_t num_steps_ = 0;
  int64_t size_bytes_ = 0;
  std::unordered_set<int64_t> seen_episodes_;  // client ids of closed episodes
};

}  // namespace crirl::convert

#endif  // CRIRL_PROTO_CONVERT_DATASET_BUILDER_H_
