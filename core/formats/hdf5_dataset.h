// Minari and D4RL demonstrations in HDF5 (libhdf5, C API).
//
// A Minari dataset directory (minari_metadata.h) reads its
// data/main_data.hdf5 with the spaces, total_episodes and gamma of its
// data/metadata.json.
//
// Minari layout: root groups episode_0, episode_1, ... (read in numeric
// order), each with datasets
//   observations  (T + 1) x d, or T + 1 ids (the last row, the observation
//                 after the final step, is dropped)
//   actions       T x m, or T ids
//   rewards       T (optional)
//   terminations  T booleans; the last one sets the episode's `terminated`
//   truncations   T booleans (informational)
// A group in place of `observations` or `actions` (a gymnasium Dict space)
// is rejected naming its keys unless DatasetReadOptions::observation_key
// (--obs-key) picks one (observations/<key>, and the Dict space's subspace). The spaces come from the root attributes
// `observation_space` / `action_space` (Minari's JSON serialisation:
// {"type": "Discrete", "n": 500, "start": 0} or {"type": "Box", ...}), or
// from our integer attributes `num_states` / `num_actions`; without either
// the data decide (integer ids -> Discrete). A `gamma` attribute is read
// when the caller gives none.
//
// D4RL layout: root datasets `observations` (N x d), `actions` (N x m),
// `rewards` (N), `terminals` (N), `timeouts` (N, optional). An episode ends
// after every step with terminals or timeouts set (terminated when
// terminals); rows after the last such step form a final truncated episode.
//
// Errors name the file, the dataset path and the row: "d.h5:episode_2/
// actions[4]: 7 is out of range [0, 6)". A file that is not HDF5, a
// truncated one and a dataset of a non-numeric type are InvalidArgument.
#ifndef CRIRL_CORE_FORMATS_HDF5_DATASET_H_
#define CRIRL_CORE_FORMATS_HDF5_DATASET_H_

#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/formats/dataset_reader.h"

namespace crirl::formats {

absl::StatusOr<TrajectoryData> ReadHdf5Dataset(const std::string& path,
                                               const DatasetReadOptions& options);

// Writes Minari's layout. Since crirl's data carry no observation after the
// final step, the T + 1-th observation repeats the last one (a reader of
// this file drops it, so the round trip is exact). Finite data get Discrete
// spaces of the dataset's sizes (EffectiveNumStates / Actions), continuous
// data Box spaces with infinite bounds; `gamma`, `total_episodes` and
// `total_steps` are root attributes.
absl::Status WriteHdf5Dataset(const TrajectoryData& data, const std::string& path);

// Writes a Minari >= 0.5 dataset directory that Minari's own loader
// (minari.MinariDataset(dir + "/data"), or minari.load_dataset(id) with `dir`
// under ~/.minari/datasets) opens: `dir`/data/main_data.hdf5 as above plus
// per-episode `total_steps` attributes and a rewards array (zeros, marked in
// the metadata, when the data have none), and `dir`/data/metadata.json
// (minari_metadata.h) with dataset_id from the directory's name.
absl::Status WriteMinariDirectory(const TrajectoryData& data, const std::string& dir);

// Writes D4RL's layout: root arrays observations (N or N x d), actions,
// rewards (when the data have them), terminals and timeouts (each episode's
// last step sets one of the two), and attributes gamma and, for finite data,
// num_states / num_actions.
absl::Status WriteD4rlHdf5(const TrajectoryData& data, const std::string& path);

}  // namespace crirl::formats

#endif  // CRIRL_CORE_FORMATS_HDF5_DATASET_H_
