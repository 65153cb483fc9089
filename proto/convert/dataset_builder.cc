#include "proto/convert/dataset_builder.h"

#include <cmath>
#include <utility>

#include "absl/strings/str_cat.h"
#include "core/status_macros.h"
#include "google/protobuf/io/coded_stream.h"
#include "proto/convert/content_id.h"
#include "proto/convert/field_error.h"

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

absl::Status CheckReward(const std::string& field, bool has_reward, double reward) {
  if (has_reward && !std::isfinite(reward)) {
    return Invalid(absl::StrCat(field, ".reward"), absl::StrCat(reward, " is not finite"));
  }
  return absl::OkStatus();
}

// The per-kind value checks of one step against the header.
absl::Status CheckStepValues(const std::string& field, const v1::FiniteStep& step,
                             const v1::DatasetHeader& header) {
  const v1::FiniteDomain& d = header.finite();
  if (step.state() < 0 || step.state() >= d.num_states()) {
    return Invalid(absl::StrCat(field, ".state"),
                   absl::StrCat(step.state(), " is out of range ", Range(0, d.num_states())));
  }
  if (step.action() < 0 || step.action() >= d.num_actions()) {
    return Invalid(absl::StrCat(field, ".action"),
                   absl::StrCat(step.action(), " is out of range ", Range(0, d.num_actions())));
  }
  return CheckReward(field, step.has_reward(), step.reward());
}

absl::Status CheckStepValues(const std::string& field, const v1::ContinuousStep& step,
                             const v1::DatasetHeader& header) {
  const v1::ContinuousDomain& d = header.continuous();
  if (step.state_size() != d.state_dim()) {
    return Invalid(absl::StrCat(field, ".state"),
                   absl::StrCat(step.state_size(), " values, expected state_dim = ",
                                d.state_dim()));
  }
  if (step.action_size() != d.action_dim()) {
    return Invalid(absl::StrCat(field, ".action"),
                   absl::StrCat(step.action_size(), " values, expected action_dim = ",
                                d.action_dim()));
  }
  CRIRL_RETURN_IF_ERROR(CheckFinite(absl::StrCat(field, ".state"), step.state()));
  CRIRL_RETURN_IF_ERROR(CheckFinite(absl::StrCat(field, ".action"), step.action()));
  return CheckReward(field, step.has_reward(), step.reward());
}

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
  if (header.horizon() < 0) {
    return Invalid("header.horizon", absl::StrCat(header.horizon(), " must be >= 0"));
  }
  return absl::OkStatus();
}

// ------------------------------------------------------------------ builder

absl::StatusOr<DatasetBuilder> DatasetBuilder::Create(const v1::DatasetHeader& header) {
  CRIRL_RETURN_IF_ERROR(ValidateHeader(header));
  DatasetBuilder b;
  *b.content_.mutable_header() = header;
  // The integrity fields describe the transfer, not the data: the stored
  // content (and so the id) is the same with or without them.
  b.content_.mutable_header()->clear_expected_sha256();
  b.content_.mutable_header()->clear_expected_num_steps();
  b.finite_ = header.has_finite();
  b.size_bytes_ = DelimitedFieldSize(b.content_.header().ByteSizeLong());
  return b;
}

void DatasetBuilder::CountStep(const google::protobuf::MessageLite& step) {
  size_bytes_ += DelimitedFieldSize(step.ByteSizeLong());
  ++num_steps_;
}

absl::StatusOr<int64_t> DatasetBuilder::CheckOrder(const std::string& field, int64_t episode,
                                                   int32_t t, bool has_reward, bool done) {
  const bool same = episodes_ > 0 && episode == last_episode_;
  if (same) {
    if (last_done_) {
      return Invalid(absl::StrCat(field, ".episode"),
                     absl::StrCat("episode ", episode,
                                  " continues after its done step (done is only allowed on "
                                  "the last step of an episode)"));
    }
  } else {
    if (episodes_ > 0) seen_episodes_.insert(last_episode_);
    if (seen_episodes_.count(episode) > 0) {
      return Invalid(absl::StrCat(field, ".episode"),
                     absl::StrCat("episode ", episode, " reappears after episode ", last_episode_,
                                  " (the steps of an episode must be contiguous)"));
    }
    expected_t_ = 0;
  }
  if (t != expected_t_) {
    return Invalid(absl::StrCat(field, ".t"),
                   absl::StrCat(t, ", expected ", expected_t_, " (episode ", episode,
                                " in time order from 0)"));
  }
  const int reward_flag = has_reward ? 1 : 0;
  if (have_reward_ >= 0 && reward_flag != have_reward_) {
    return Invalid(absl::StrCat(field, ".reward"),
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
                                      const char* kind,
                                      google::protobuf::RepeatedPtrField<StepT>* stored) {
  for (int i = 0; i < steps.size(); ++i) {
    const StepT& step = steps[i];
    const std::string field = absl::StrCat("chunk.", kind, "[", i, "]");
    CRIRL_RETURN_IF_ERROR(CheckStepValues(field, step, content_.header()));
    CRIRL_ASSIGN_OR_RETURN(
        const int64_t episode,
        CheckOrder(field, step.episode(), step.t(), step.has_reward(), step.done()));
    StepT* kept = stored->Add();
    *kept = step;
    kept->set_episode(episode);
    CountStep(*kept);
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
                 : AddSteps(chunk.finite_steps(), "finite_steps",
                            content_.mutable_finite_steps());
  } else {
    error_ = chunk.finite_steps_size() > 0
                 ? Invalid("chunk.finite_steps",
                           "the dataset is continuous; send continuous_steps")
                 : AddSteps(chunk.continuous_steps(), "continuous_steps",
                            content_.mutable_continuous_steps());
  }
  return error_;
}

absl::StatusOr<v1::store::DatasetContent> DatasetBuilder::Finish(v1::DatasetInfo* info) {
  if (!error_.ok()) return error_;
  if (finished_) {
    error_ = absl::FailedPreconditionError("dataset builder: Finish called twice");
    return error_;
  }
  if (num_steps_ == 0) return Invalid("dataset", "no steps were uploaded");
  finished_ = true;
  const std::string bytes = SerializeDeterministic(content_);
  if (info != nullptr) {
    CRIRL_ASSIGN_OR_RETURN(std::string id, ContentId(bytes));
    info->set_dataset_id(std::move(id));
    *info->mutable_header() = content_.header();
    info->set_num_episodes(episodes_);
    info->set_num_steps(num_steps_);
    info->set_size_bytes(static_cast<int64_t>(bytes.size()));
  }
  return std::move(content_);
}

}  // namespace crirl::convert
