// Datasets both ways: stored content -> core datasets (for a job), and core
// datasets -> upload header and steps (for the client library).
#ifndef CRIRL_PROTO_CONVERT_DATASET_H_
#define CRIRL_PROTO_CONVERT_DATASET_H_

#include <cstddef>
#include <cstdint>
#include <map>
#include <optional>
#include <string>

#include "absl/status/statusor.h"
#include "core/base/types.h"
#include "core/continuous/continuous_dataset.h"
#include "core/finite/trajectory.h"
#include "crirl/v1/crirl.pb.h"
#include "crirl/v1/store.pb.h"

namespace crirl::convert {

// Content -> core datasets (content must have passed DatasetBuilder).
absl::StatusOr<FiniteDataset> ToFiniteDataset(const v1::store::DatasetContent& content);
absl::StatusOr<ContinuousDataset> ToContinuousDataset(const v1::store::DatasetContent& content);
// The header's state features as a num_states x F matrix, or an empty
// matrix when the header has none.
Matrix StateFeatures(const v1::FiniteDomain& domain);

// What an upload header carries besides the dataset itself.
struct UploadHeaderOptions {
  const Matrix* features = nullptr;         // finite only: num_states x F state features
  std::optional<int32_t> absorbing_state;   // finite only
  int32_t horizon = 0;                      // 0 = the longest episode
  std::map<std::string, std::string> metadata;
};

// The upload header of a core dataset. InvalidArgument if `options` carries
// finite-only fields for a continuous dataset.
v1::DatasetHeader ToFiniteHeader(const FiniteDataset& dataset, const UploadHeaderOptions& options);
absl::StatusOr<v1::DatasetHeader> ToContinuousHeader(const ContinuousDataset& dataset,
                                                     const UploadHeaderOptions& options);

// What StepSource needs of each kind of episode: its length, and step `t`
// into the wire message (the fields besides episode, t and done).
inline int64_t StepCount(const Episode& episode) {
  return static_cast<int64_t>(episode.steps.size());
}
inline int64_t StepCount(const ContinuousEpisode& episode) { return episode.num_steps(); }
void FillStep(const Episode& episode, int64_t t, v1::FiniteStep* out);
void FillStep(const ContinuousEpisode& episode, int64_t t, v1::ContinuousStep* out);

// The steps of a core dataset in upload order (episode e, time t), one at a
// time, so a client streams them without building all messages at once.
// Borrows the dataset.
template <typename Dataset, typename WireStep>
class StepSource {
 public:
  explicit StepSource(const Dataset& dataset) : dataset_(&dataset) {}
  // Fills `out` with the next step; false after the last.
  bool Next(WireStep* out) {
    const auto& episodes = dataset_->episodes;
    while (episode_ < episodes.size() && t_ >= StepCount(episodes[episode_])) {
      ++episode_;
      t_ = 0;
    }
    if (episode_ >= episodes.size()) return false;
    const auto& episode = episodes[episode_];
    out->set_episode(static_cast<int64_t>(episode_));
    out->set_t(static_cast<int32_t>(t_));
    FillStep(episode, t_, out);
    if (episode.terminated && t_ + 1 == StepCount(episode)) out->set_done(true);
    ++t_;
    return true;
  }

 private:
  const Dataset* dataset_;
  size_t episode_ = 0;
  int64_t t_ = 0;
};
using FiniteStepSource = StepSource<FiniteDataset, v1::FiniteStep>;
using ContinuousStepSource = StepSource<ContinuousDataset, v1::ContinuousStep>;

}  // namespace crirl::convert

#endif  // CRIRL_PROTO_CONVERT_DATASET_H_
