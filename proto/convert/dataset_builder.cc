// Over 500 lines by choice: the upload's one validating builder of the
// canonical dataset content, with its two ways in (StepChunk messages, and
// chunks already in canonical encoding taken as bytes by
// TryAddSerializedChunk, which must accept exactly what the message path
// accepts and fall back to it otherwise); keeping both next to the checks
// they share is what keeps the stored bytes and content ids identical.
#include "proto/convert/dataset_builder.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"
#include "google/protobuf/io/coded_stream.h"
#include "google/protobuf/wire_format_lite.h"
#include "proto/convert/content_id.h"
#include "proto/convert/field_error.h"
#include "proto/convert/string_map.h"

namespace crirl::convert {
namespace {

using google::protobuf::io::CodedOutputStream;

// Bytes a length-delimited field of `payload` bytes adds to its parent
// (one-byte tag: every field number used here is < 16).
int64_t DelimitedFieldSize(size_t payload) {
  return 1 + CodedOutputStream::VarintSize64(payload) + static_cast<int64_t>(payload);
}

absl::Status ValidateFiniteDomain(const v1::FiniteDomain& d) {
  if (d.num_states() <= 0) {
    return Invalid("header.finite.num_states", absl::StrCat(d.num_states(), " must be > 0"));
  }
  if (d.num_actions() <= 0) {
    return Invalid("header.finite.num_actions", absl::StrCat(d.num_actions(), " must be > 0"));
  }
  if (d.state_features_size() > 0) {
    if (d.state_features_size() != d.num_states()) {
      return Invalid("header.finite.state_features",
                     absl::StrCat(d.state_features_size(), " rows, expected num_states = ",
                                  d.num_states()));
    }
    const int width = d.state_features(0).values_size();
    if (width == 0) return Invalid("header.finite.state_features[0]", "row is empty");
    for (int s = 0; s < d.state_features_size(); ++s) {
      const v1::FeatureRow& row = d.state_features(s);
      const std::string field = absl::StrCat("header.finite.state_features[", s, "]");
      if (row.values_size() != width) {
        return Invalid(field, absl::StrCat(row.values_size(), " values, expected ", width,
                                           " (the width of row 0)"));
      }
      for (int f = 0; f < width; ++f) {
        if (!std::isfinite(row.values(f))) {
          return Invalid(absl::StrCat(field, ".values[", f, "]"),
                         absl::StrCat(row.values(f), " is not finite"));
        }
      }
    }
  }
  if (d.has_absorbing_state() &&
      (d.absorbing_state() < -1 || d.absorbing_state() >= d.num_states())) {
    return Invalid("header.finite.absorbing_state",
                   absl::StrCat(d.absorbing_state(), " is out of range [-1, ", d.num_states(),
                                ")"));
  }
  return absl::OkStatus();
}

// The name of step `index` of a chunk's `kind` field as the client wrote it
// ("chunk.finite_steps[3]"); built only for an error message.
struct StepField {
  const char* kind;
  int index;
  std::string Name() const { return absl::StrCat("chunk.", kind, "[", index, "]"); }
  std::string Sub(const char* member) const { return absl::StrCat(Name(), ".", member); }
};

absl::Status CheckReward(const StepField& field, bool has_reward, double reward) {
  if (has_reward && !std::isfinite(reward)) {
    return Invalid(field.Sub("reward"), absl::StrCat(reward, " is not finite"));
  }
  return absl::OkStatus();
}

// CheckFinite's error for the first value of `values` that is not finite.
template <typename Repeated>
absl::Status CheckFiniteValues(const StepField& field, const char* member,
                               const Repeated& values) {
  for (int i = 0; i < values.size(); ++i) {
    if (!std::isfinite(values[i])) return CheckFinite(field.Sub(member), values);
  }
  return absl::OkStatus();
}

// The per-kind value checks of one step against the header.
absl::Status CheckStepValues(const StepField& field, const v1::FiniteStep& step,
                             const v1::DatasetHeader& header) {
  const v1::FiniteDomain& d = header.finite();
  if (step.state() < 0 || step.state() >= d.num_states()) {
    return Invalid(field.Sub("state"),
                   absl::StrCat(step.state(), " is out of range ", Range(0, d.num_states())));
  }
  if (step.action() < 0 || step.action() >= d.num_actions()) {
    return Invalid(field.Sub("action"),
                   absl::StrCat(step.action(), " is out of range ", Range(0, d.num_actions())));
  }
  return CheckReward(field, step.has_reward(), step.reward());
}

absl::Status CheckStepValues(const StepField& field, const v1::ContinuousStep& step,
                             const v1::DatasetHeader& header) {
  const v1::ContinuousDomain& d = header.continuous();
  if (step.state_size() != d.state_dim()) {
    return Invalid(field.Sub("state"),
                   absl::StrCat(step.state_size(), " values, expected state_dim = ",
                                d.state_dim()));
  }
  if (step.action_size() != d.action_dim()) {
    return Invalid(field.Sub("action"),
                   absl::StrCat(step.action_size(), " values, expected action_dim = ",
                                d.action_dim()));
  }
  CRIRL_RETURN_IF_ERROR(CheckFiniteValues(field, "state", step.state()));
  CRIRL_RETURN_IF_ERROR(CheckFiniteValues(field, "action", step.action()));
  return CheckReward(field, step.has_reward(), step.reward());
}

// Appends `message` as a length-delimited field `field_number` (< 16, so a
// one-byte tag) to `out`: the bytes the field contributes to its parent's
// serialisation.
void AppendDelimited(int field_number, const google::protobuf::MessageLite& message,
                     MappedBytes* out) {
  const size_t payload = message.ByteSizeLong();
  auto* target = reinterpret_cast<uint8_t*>(
      out->Extend(static_cast<size_t>(DelimitedFieldSize(payload))));
  target = CodedOutputStream::WriteTagToArray(
      google::protobuf::internal::WireFormatLite::MakeTag(
          field_number, google::protobuf::internal::WireFormatLite::WIRETYPE_LENGTH_DELIMITED),
      target);
  target = CodedOutputStream::WriteVarint64ToArray(payload, target);
  message.SerializeWithCachedSizesToArray(target);
}

// DatasetContent's field numbers (crirl/v1/store.proto).
constexpr int kHeaderField = v1::store::DatasetContent::kHeaderFieldNumber;
constexpr int kFiniteStepsField = v1::store::DatasetContent::kFiniteStepsFieldNumber;
constexpr int kContinuousStepsField = v1::store::DatasetContent::kContinuousStepsFieldNumber;
static_assert(kHeaderField < 16 && kFiniteStepsField < 16 && kContinuousStepsField < 16,
              "one-byte tags");

}  // namespace

// ------------------------------------------------------------------ header

absl::Status ValidateHeader(const v1::DatasetHeader& header) {
  switch (header.domain_case()) {
    case v1::DatasetHeader::kFinite:
      CRIRL_RETURN_IF_ERROR(ValidateFiniteDomain(header.finite()));
      break;
    case v1::DatasetHeader::kContinuous:
      if (header.continuous().state_dim() <= 0) {
        return Invalid("header.continuous.state_dim",
                       absl::StrCat(header.continuous().state_dim(), " must be > 0"));
      }
      if (header.continuous().action_dim() <= 0) {
        return Invalid("header.continuous.action_dim",
                       absl::StrCat(header.continuous().action_dim(), " must be > 0"));
      }
      break;
    default:
      return Invalid("header.domain", "one of finite or continuous is required");
  }
  if (!(header.gamma() > 0.0 && header.gamma() <= 1.0)) {
    return Invalid("header.gamma", absl::StrCat(header.gamma(), " is outside (0, 1]"));
  }
  CRIRL_RETURN_IF_ERROR(ValidateStringMap(header.metadata(), "header.metadata"));
  if (header.horizon() < 0) {
    return Invalid("header.horizon", absl::StrCat(header.horizon(), " must be >= 0"));
  }
  return absl::OkStatus();
}

// ------------------------------------------------------------------ bytes

std::string ContentPrefix(const v1::DatasetHeader& header) {
  v1::DatasetHeader stored = header;
  // The integrity fields describe the transfer, not the data: the stored
  // content (and so the id) is the same with or without them.
  stored.clear_expected_sha256();
  stored.clear_expected_num_steps();
  // The message's serialisation begins with its header field; the header
  // has maps (metadata), so it is serialised deterministically.
  const std::string header_bytes = SerializeDeterministic(stored);
  uint8_t prefix[1 + 10];
  prefix[0] = static_cast<uint8_t>(google::protobuf::internal::WireFormatLite::MakeTag(
      kHeaderField, google::protobuf::internal::WireFormatLite::WIRETYPE_LENGTH_DELIMITED));
  const uint8_t* end = CodedOutputStream::WriteVarint64ToArray(header_bytes.size(), prefix + 1);
  std::string out(reinterpret_cast<const char*>(prefix), end - prefix);
  out += header_bytes;
  return out;
}

namespace {

using google::protobuf::internal::WireFormatLite;

uint8_t* PutVarint(uint64_t value, uint8_t* target) {
  return CodedOutputStream::WriteVarint64ToArray(value, target);
}

uint8_t* PutDoubles(const double* values, int32_t count, uint8_t* target) {
  // Little-endian IEEE doubles, as WireFormatLite writes them on this
  // (little-endian) platform.
  static_assert(sizeof(double) == 8);
  std::memcpy(target, values, 8 * static_cast<size_t>(count));
  return target + 8 * static_cast<size_t>(count);
}

}  // namespace

void AppendContinuousStepField(int field_number, int64_t episode, int32_t t, const double* state,
                               int32_t state_dim, const double* action, int32_t action_dim,
                               const double* reward, bool done, std::string* out) {
  // ContinuousStep's fields in number order, proto3 defaults left out:
  // 1 episode (varint), 2 t (varint, int32 sign-extended), 3 state and 4
  // action (packed doubles), 5 reward (fixed64, explicit presence), 6 done.
  const size_t state_bytes = 8 * static_cast<size_t>(state_dim);
  const size_t action_bytes = 8 * static_cast<size_t>(action_dim);
  size_t payload = 0;
  if (episode != 0) payload += 1 + CodedOutputStream::VarintSize64(static_cast<uint64_t>(episode));
  if (t != 0) payload += 1 + CodedOutputStream::VarintSize64(static_cast<uint64_t>(int64_t{t}));
  if (state_dim > 0) payload += 1 + CodedOutputStream::VarintSize64(state_bytes) + state_bytes;
  if (action_dim > 0) payload += 1 + CodedOutputStream::VarintSize64(action_bytes) + action_bytes;
  if (reward != nullptr) payload += 1 + 8;
  if (done) payload += 2;
  const size_t old_size = out->size();
  out->resize(old_size + 1 + CodedOutputStream::VarintSize64(payload) + payload);
  auto* p = reinterpret_cast<uint8_t*>(out->data() + old_size);
  *p++ = static_cast<uint8_t>(
      WireFormatLite::MakeTag(field_number, WireFormatLite::WIRETYPE_LENGTH_DELIMITED));
  p = PutVarint(payload, p);
  if (episode != 0) {
    *p++ = WireFormatLite::MakeTag(1, WireFormatLite::WIRETYPE_VARINT);
    p = PutVarint(static_cast<uint64_t>(episode), p);
  }
  if (t != 0) {
    *p++ = WireFormatLite::MakeTag(2, WireFormatLite::WIRETYPE_VARINT);
    p = PutVarint(static_cast<uint64_t>(int64_t{t}), p);
  }
  if (state_dim > 0) {
    *p++ = WireFormatLite::MakeTag(3, WireFormatLite::WIRETYPE_LENGTH_DELIMITED);
    p = PutVarint(state_bytes, p);
    p = PutDoubles(state, state_dim, p);
  }
  if (action_dim > 0) {
    *p++ = WireFormatLite::MakeTag(4, WireFormatLite::WIRETYPE_LENGTH_DELIMITED);
    p = PutVarint(action_bytes, p);
    p = PutDoubles(action, action_dim, p);
  }
  if (reward != nullptr) {
    *p++ = WireFormatLite::MakeTag(5, WireFormatLite::WIRETYPE_FIXED64);
    p = PutDoubles(reward, 1, p);
  }
  if (done) {
    *p++ = WireFormatLite::MakeTag(6, WireFormatLite::WIRETYPE_VARINT);
    *p++ = 1;
  }
}

// ------------------------------------------------------------------ builder

absl::StatusOr<DatasetBuilder> DatasetBuilder::Create(const v1::DatasetHeader& header,
                                                      Keep keep) {
  CRIRL_RETURN_IF_ERROR(ValidateHeader(header));
  DatasetBuilder b;
  b.header_ = header;
  // The integrity fields describe the transfer, not the data: the stored
  // content (and so the id) is the same with or without them.
  b.header_.clear_expected_sha256();
  b.header_.clear_expected_num_steps();
  b.keep_ = keep;
  b.finite_ = header.has_finite();
  b.bytes_.Append(ContentPrefix(header));
  b.size_bytes_ = static_cast<int64_t>(b.bytes_.size());
  return b;
}

void DatasetBuilder::AppendStep(int field_number, const google::protobuf::MessageLite& step) {
  const size_t before = bytes_.size();
  AppendDelimited(field_number, step, &bytes_);
  size_bytes_ += static_cast<int64_t>(bytes_.size() - before);
  ++num_steps_;
}

template <typename FieldName>
absl::StatusOr<int64_t> DatasetBuilder::CheckOrder(const FieldName& field, int64_t episode,
                                                   int32_t t, bool has_reward, bool done) {
  const bool same = episodes_ > 0 && episode == last_episode_;
  if (same) {
    if (last_done_) {
      return Invalid(field.Sub("episode"),
                     absl::StrCat("episode ", episode,
                                  " continues after its done step (done is only allowed on "
                                  "the last step of an episode)"));
    }
  } else {
    if (episodes_ > 0) seen_episodes_.insert(last_episode_);
    if (seen_episodes_.count(episode) > 0) {
      return Invalid(field.Sub("episode"),
                     absl::StrCat("episode ", episode, " reappears after episode ", last_episode_,
                                  " (the steps of an episode must be contiguous)"));
    }
    expected_t_ = 0;
  }
  if (t != expected_t_) {
    return Invalid(field.Sub("t"),
                   absl::StrCat(t, ", expected ", expected_t_, " (episode ", episode,
                                " in time order from 0)"));
  }
  const int reward_flag = has_reward ? 1 : 0;
  if (have_reward_ >= 0 && reward_flag != have_reward_) {
    return Invalid(field.Sub("reward"),
                   has_reward ? "present, but earlier steps carry none (rewards on every step "
                                "or none)"
                              : "missing, but earlier steps carry one (rewards on every step "
                                "or none)");
  }
  // Only now that the step is accepted does the builder's state move on.
  have_reward_ = reward_flag;
  if (!same) {
    last_episode_ = episode;
    ++episodes_;
  }
  ++expected_t_;
  last_done_ = done;
  return episodes_ - 1;
}

template <typename StepT>
absl::Status DatasetBuilder::AddSteps(const google::protobuf::RepeatedPtrField<StepT>& steps,
                                      const char* kind, StepT* scratch) {
  for (int i = 0; i < steps.size(); ++i) {
    const StepT& step = steps[i];
    const StepField field{kind, i};
    CRIRL_RETURN_IF_ERROR(CheckStepValues(field, step, header_));
    CRIRL_ASSIGN_OR_RETURN(
        const int64_t episode,
        CheckOrder(field, step.episode(), step.t(), step.has_reward(), step.done()));
    const int field_number = finite_ ? kFiniteStepsField : kContinuousStepsField;
    if (step.episode() == episode) {
      AppendStep(field_number, step);  // numbered 0, 1, ... (as the client library sends)
    } else {
      *scratch = step;
      scratch->set_episode(episode);
      AppendStep(field_number, *scratch);
    }
  }
  return absl::OkStatus();
}

absl::Status DatasetBuilder::Add(const v1::StepChunk& chunk) {
  if (!error_.ok()) return error_;
  if (finished_) {
    error_ = absl::FailedPreconditionError("dataset builder: Add after Finish");
    return error_;
  }
  if (finite_) {
    error_ = chunk.continuous_steps_size() > 0
                 ? Invalid("chunk.continuous_steps", "the dataset is finite; send finite_steps")
                 : AddSteps(chunk.finite_steps(), "finite_steps", &finite_scratch_);
  } else {
    error_ = chunk.finite_steps_size() > 0
                 ? Invalid("chunk.finite_steps",
                           "the dataset is continuous; send continuous_steps")
                 : AddSteps(chunk.continuous_steps(), "continuous_steps", &continuous_scratch_);
  }
  if (!error_.ok()) return error_;
  hasher_.Update(bytes_.view().substr(hashed_));
  hashed_ = bytes_.size();
  if (keep_ == Keep::kIdOnly) {
    bytes_.Clear();  // keeps its mapping for the next chunk
    hashed_ = 0;
  }
  return error_;
}

namespace {

// A shortest-form varint at `*p` (< end) that is not 0; advances `*p`.
bool ReadCanonicalVarint(const uint8_t** p, const uint8_t* end, uint64_t* value) {
  // At most 9 bytes (values < 2^63, all that is accepted here), so no bit
  // is lost to overflow.
  uint64_t v = 0;
  for (int shift = 0; shift <= 56 && *p < end; shift += 7) {
    const uint8_t byte = *(*p)++;
    v |= static_cast<uint64_t>(byte & 0x7f) << shift;
    if ((byte & 0x80) == 0) {
      // A zero last byte would be a longer form than needed (and 0 alone
      // is the default, which protobuf leaves out).
      if (byte == 0 || v == 0) return false;
      *value = v;
      return true;
    }
  }
  return false;
}

bool FiniteDoubles(const uint8_t* p, size_t count) {
  for (size_t i = 0; i < count; ++i) {
    double v;
    std::memcpy(&v, p + 8 * i, 8);
    if (!std::isfinite(v)) return false;
  }
  return true;
}

// One continuous step in canonical form.
struct RawStep {
  int64_t episode = 0;
  int32_t t = 0;
  bool has_reward = false;
  bool done = false;
};

// Parses the step payload [p, end) if it is exactly what
// AppendContinuousStepField writes for some finite step of these dims.
bool ParseCanonicalStep(const uint8_t* p, const uint8_t* end, int32_t state_dim,
                        int32_t action_dim, RawStep* step) {
  uint64_t v = 0;
  if (p < end && *p == 0x08) {  // 1: episode
    ++p;
    if (!ReadCanonicalVarint(&p, end, &v) || v > static_cast<uint64_t>(INT64_MAX)) return false;
    step->episode = static_cast<int64_t>(v);
  }
  if (p < end && *p == 0x10) {  // 2: t
    ++p;
    if (!ReadCanonicalVarint(&p, end, &v) || v > static_cast<uint64_t>(INT32_MAX)) return false;
    step->t = static_cast<int32_t>(v);
  }
  for (const auto& [tag, dim] : {std::pair<uint8_t, int32_t>{0x1a, state_dim},  // 3: state
                                 std::pair<uint8_t, int32_t>{0x22, action_dim}}) {  // 4: action
    if (p >= end || *p != tag) return false;
    ++p;
    if (!ReadCanonicalVarint(&p, end, &v) || v != 8 * static_cast<uint64_t>(dim) ||
        static_cast<uint64_t>(end - p) < v || !FiniteDoubles(p, static_cast<size_t>(dim))) {
      return false;
    }
    p += v;
  }
  if (p < end && *p == 0x29) {  // 5: reward
    if (end - p < 9 || !FiniteDoubles(p + 1, 1)) return false;
    step->has_reward = true;
    p += 9;
  }
  if (p < end && *p == 0x30) {  // 6: done
    if (end - p < 2 || p[1] != 1) return false;
    step->done = true;
    p += 2;
  }
  return p == end;
}

}  // namespace

bool DatasetBuilder::TryAddSerializedChunk(std::string_view chunk_bytes) {
  if (!error_.ok() || finished_ || finite_) return false;
  const int32_t state_dim = header_.continuous().state_dim();
  const int32_t action_dim = header_.continuous().action_dim();
  // Pass 1: parse and check every step against a copy of the order state;
  // nothing of the builder changes unless all are accepted.
  int64_t last_episode = last_episode_, episodes = episodes_;
  int32_t expected_t = expected_t_;
  bool last_done = last_done_;
  int have_reward = have_reward_;
  std::vector<int64_t> closed;  // episodes this chunk closes
  std::vector<size_t> tags;     // offsets of the step tags in chunk_bytes
  const auto* begin = reinterpret_cast<const uint8_t*>(chunk_bytes.data());
  const uint8_t* p = begin;
  const uint8_t* const end = begin + chunk_bytes.size();
  while (p < end) {
    if (*p != 0x12) return false;  // StepChunk.continuous_steps
    tags.push_back(static_cast<size_t>(p - begin));
    ++p;
    uint64_t length = 0;
    if (!ReadCanonicalVarint(&p, end, &length) || static_cast<uint64_t>(end - p) < length) {
      return false;
    }
    RawStep step;
    if (!ParseCanonicalStep(p, p + length, state_dim, action_dim, &step)) return false;
    p += length;
    // CheckOrder's rules, and the episode already renumbered.
    const bool same = episodes > 0 && step.episode == last_episode;
    if (same) {
      if (last_done || step.episode != episodes - 1) return false;
    } else {
      if (step.episode != episodes) return false;
      if (episodes > 0) closed.push_back(last_episode);
      if (seen_episodes_.count(step.episode) > 0) return false;
      for (int64_t id : closed) {
        if (id == step.episode) return false;
      }
      expected_t = 0;
    }
    if (step.t != expected_t) return false;
    const int reward_flag = step.has_reward ? 1 : 0;
    if (have_reward >= 0 && reward_flag != have_reward) return false;
    have_reward = reward_flag;
    if (!same) {
      last_episode = step.episode;
      ++episodes;
    }
    ++expected_t;
    last_done = step.done;
  }
  // Pass 2: the content's step fields are the chunk's with the field
  // number of DatasetContent.continuous_steps in each tag.
  const size_t before = bytes_.size();
  char* out = bytes_.Extend(chunk_bytes.size());
  std::memcpy(out, chunk_bytes.data(), chunk_bytes.size());
  constexpr char kContentTag = (kContinuousStepsField << 3) | 2;
  for (size_t offset : tags) out[offset] = kContentTag;
  size_bytes_ += static_cast<int64_t>(bytes_.size() - before);
  num_steps_ += static_cast<int64_t>(tags.size());
  seen_episodes_.insert(closed.begin(), closed.end());
  last_episode_ = last_episode;
  episodes_ = episodes;
  expected_t_ = expected_t;
  last_done_ = last_done;
  have_reward_ = have_reward;
  hasher_.Update(bytes_.view().substr(hashed_));
  hashed_ = bytes_.size();
  if (keep_ == Keep::kIdOnly) {
    bytes_.Clear();
    hashed_ = 0;
  }
  return true;
}

absl::StatusOr<MappedBytes> DatasetBuilder::FinishBytes(v1::DatasetInfo* info) {
  if (!error_.ok()) return error_;
  if (finished_) {
    error_ = absl::FailedPreconditionError("dataset builder: Finish called twice");
    return error_;
  }
  if (num_steps_ == 0) return Invalid("dataset", "no steps were uploaded");
  finished_ = true;
  hasher_.Update(bytes_.view().substr(hashed_));
  hashed_ = bytes_.size();
  CRIRL_ASSIGN_OR_RETURN(std::string id, hasher_.Finish());
  if (info != nullptr) {
    info->set_dataset_id(std::move(id));
    *info->mutable_header() = header_;
    info->set_num_episodes(episodes_);
    info->set_num_steps(num_steps_);
    info->set_size_bytes(size_bytes_);
  }
  if (keep_ == Keep::kIdOnly) return MappedBytes();
  return std::move(bytes_);
}

absl::StatusOr<v1::store::DatasetContent> DatasetBuilder::Finish(v1::DatasetInfo* info) {
  if (keep_ == Keep::kIdOnly && error_.ok()) {
    return absl::FailedPreconditionError(
        "dataset builder: Finish needs the content (Keep::kContent); use FinishBytes");
  }
  CRIRL_ASSIGN_OR_RETURN(const MappedBytes bytes, FinishBytes(info));
  v1::store::DatasetContent content;
  if (!content.ParseFromArray(bytes.view().data(), static_cast<int>(bytes.size()))) {
    return absl::InternalError("dataset builder: cannot parse the built content");
  }
  return content;
}

}  // namespace crirl::convert
