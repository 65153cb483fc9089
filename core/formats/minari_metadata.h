// A Minari dataset directory (Minari >= 0.5, minari/dataset/minari_storage.py
// and _storages/hdf5_storage.py): <dataset>/data/metadata.json holds the
// dataset's metadata (JSON: dataset_id, minari_version, data_format,
// total_episodes, total_steps, observation_space / action_space as
// serialised-space strings, env_spec, ...), <dataset>/data/main_data.hdf5 the
// episode_N groups. Minari 0.4 had no metadata.json: the same keys were root
// attributes of main_data.hdf5 (hdf5_dataset.cc reads those).
#ifndef CRIRL_CORE_FORMATS_MINARI_METADATA_H_
#define CRIRL_CORE_FORMATS_MINARI_METADATA_H_

#include <cstdint>
#include <optional>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace crirl::formats {

// The Minari version whose layout crirl writes (metadata.json's
// minari_version; Minari 0.5.x opens datasets of 0.4.0 .. 0.5.3).
inline constexpr char kMinariLayoutVersion[] = "0.5.3";

struct MinariMetadata {
  std::string metadata_path;  // ".../data/metadata.json" ("" for 0.4: none)
  std::string hdf5_path;      // ".../data/main_data.hdf5"
  std::string dataset_id, minari_version;
  std::optional<std::string> observation_space, action_space;  // serialised spaces
  std::optional<int64_t> total_episodes, total_steps;
  std::optional<double> gamma;  // crirl's key (Minari has no discount)
  // False when crirl wrote zero rewards because the data had none (Minari's
  // loader needs a rewards array): metadata "crirl_rewards": false.
  bool rewards_recorded = true;
};

// Finds the metadata of `dir`: the dataset directory (holding data/) or its
// data/ directory itself, with metadata.json (Minari >= 0.5) or only
// main_data.hdf5 (0.4). InvalidArgument naming the file and the key for a
// malformed metadata.json, for data_format other than "hdf5" (Minari's
// arrow storage), and for a directory that is neither.
absl::StatusOr<MinariMetadata> ReadMinariMetadata(const std::string& dir);

// metadata.json's text for a dataset crirl writes (the keys Minari's
// MinariStorage.new and create_dataset_from_buffers write, plus crirl's
// gamma / crirl_rewards / writer).
std::string MinariMetadataJson(const MinariMetadata& m);

// A dataset id Minari's parse_dataset_id accepts, "(namespace/)name-vN",
// from a directory name: "taxi-v3" stays, "my taxi" becomes "my_taxi-v0".
std::string MinariDatasetIdFor(const std::string& dir);

}  // namespace crirl::formats

#endif  // CRIRL_CORE_FORMATS_MINARI_METADATA_H_
