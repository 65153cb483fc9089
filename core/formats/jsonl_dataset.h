// Demonstrations as JSON Lines: one JSON object per line, blank lines
// skipped. Either every line is one step
//   {"episode": 0, "t": 0, "state": 3, "action": 1, "reward": -1.0, "done": false}
// (the CSV's rules: an episode's lines contiguous, t = 0, 1, ...; done only
// on its last line; reward and done optional), or every line is one episode
//   {"states": [3, 7, ...], "actions": [1, 0, ...], "rewards": [...], "terminated": true}
// (rewards and terminated optional). States and actions are integers
// (finite data) or arrays of reals (continuous: one array per step, or for
// an episode line an array of such arrays). An optional first line
//   {"format": "crirl.trajectories.v1", "num_states": 501, "num_actions": 6, "gamma": 0.99}
// declares sizes and the discount. Keys named "info" or "infos" are
// ignored; any other unknown key is an error (map it with --column
// state=obs, or drop it with --column -=key).
//
// Errors read "<file>:<line>: <key>: <what>", e.g.
//   "d.jsonl:12: state: \"x\" is not a number".
#ifndef CRIRL_CORE_FORMATS_JSONL_DATASET_H_
#define CRIRL_CORE_FORMATS_JSONL_DATASET_H_

#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/formats/dataset_reader.h"

namespace crirl::formats {

absl::StatusOr<TrajectoryData> ReadJsonlDataset(const std::string& path, const DatasetReadOptions& options);

// Writes the header line (format, sizes for finite data, gamma) and one
// episode per line, numbers in shortest round-trip form.
absl::Status WriteJsonlDataset(const TrajectoryData& data, const std::string& path);

}  // namespace crirl::formats

#endif  // CRIRL_CORE_FORMATS_JSONL_DATASET_H_
