// imitation's saved trajectories: a numpy .npz archive (a zip of .npy
// arrays, stored or deflated; libzip) with
//   obs       sum(T_i + 1) rows: each trajectory's T_i observations and
//             the final next-observation (dropped on reading)
//   acts      sum(T_i) rows
//   indices   the n - 1 split points of acts (cumsum of T_i, last omitted)
//   terminal  n booleans: trajectory i ended in a terminal state
//   rews      sum(T_i) rewards (optional: TrajectoryWithRew)
//   infos     per-step dicts, a pickled object array: never read
// Integer obs / acts (Discrete spaces) give finite data, reals continuous
// (sizes from the options, else max id + 1).
//
// Errors name the archive, the member and the index: "t.npz:acts.npy[12]:
// ...". A file that is no zip archive, a truncated member or a member that
// is not a numeric array is InvalidArgument.
#ifndef CRIRL_CORE_FORMATS_NPZ_DATASET_H_
#define CRIRL_CORE_FORMATS_NPZ_DATASET_H_

#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/formats/dataset_reader.h"

namespace crirl::formats {

absl::StatusOr<TrajectoryData> ReadNpzDataset(const std::string& path, const DatasetReadOptions& options);

// Writes the layout above (deflated). The final next-observation of each
// trajectory repeats its last observation (crirl's data have none; the
// reader drops it, so the round trip is exact); `infos` is an all-false
// placeholder of one entry per step, since crirl keeps no infos. Sizes and
// gamma are not stored.
absl::Status WriteNpzDataset(const TrajectoryData& data, const std::string& path);

}  // namespace crirl::formats

#endif  // CRIRL_CORE_FORMATS_NPZ_DATASET_H_
