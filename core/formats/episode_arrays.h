// The format-neutral middle of every array reader (HDF5, npz, JSONL): an
// episode as numeric arrays with the type the file gave them, and the one
// function that turns such episodes into a FiniteDataset or a
// ContinuousDataset, so every format follows the same rules (which kind of
// data, id ranges, error wording). Internal to core/formats.
#ifndef CRIRL_CORE_FORMATS_EPISODE_ARRAYS_H_
#define CRIRL_CORE_FORMATS_EPISODE_ARRAYS_H_

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "core/formats/dataset_reader.h"

namespace crirl::formats {

// A numeric array of rank 1 or 2 in row-major order. `integral` is true when
// the file stores integers or booleans (the values are then exact integers).
struct NumericArray {
  std::vector<int64_t> shape;  // {rows} or {rows, cols}
  std::vector<double> values;
  bool integral = false;
  int64_t rows() const { return shape.empty() ? 0 : shape[0]; }
  int64_t cols() const { return shape.size() < 2 ? 1 : shape[1]; }
  // Rows [begin, end), same rank and columns.
  NumericArray Rows(int64_t begin, int64_t end) const {
    NumericArray s;
    s.integral = integral;
    s.shape = shape;
    s.shape[0] = end - begin;
    s.values.assign(values.begin() + begin * cols(), values.begin() + end * cols());
    return s;
  }
};

// One episode of T steps. `label` names it in messages, e.g.
// "d.h5:episode_3"; `observations_label` etc. name the arrays
// ("d.h5:episode_3/observations"), the readers' indices being added after
// them ("[7]"). `observations` may hold T or T + 1 rows (Minari, imitation:
// the final next-observation, dropped here).
struct RawEpisode {
  std::string label;
  NumericArray observations, actions;
  std::optional<NumericArray> rewards;
  bool terminated = false;
  std::string observations_label, actions_label, rewards_label;
  // Row offset of this episode inside a flat array (D4RL, npz), so errors
  // can name the file's index rather than the episode's.
  int64_t observations_offset = 0, actions_offset = 0, rewards_offset = 0;
};

// What a file declares about a space (Minari's serialised gymnasium spaces,
// our num_states / num_actions attributes). Both empty: decide by the data.
struct SpaceInfo {
  std::optional<int64_t> discrete_n;  // Discrete(n, start)
  int64_t discrete_start = 0;
  bool box = false;
};

// Builds the dataset: finite when both spaces are Discrete (or, undeclared,
// when the arrays are integral with one column), continuous when both are
// Box (real arrays; integral Box data is converted). options.kind forces a
// kind (a real-valued array cannot be read as finite). Mixed spaces
// (continuous observations, discrete actions) are InvalidArgument. Finite
// ids are value - start, checked against the sizes (options, else the
// declared n, else max + 1). Then ValidateDataset /
// ValidateContinuousDataset, whose messages are prefixed with `source`.
absl::StatusOr<TrajectoryData> BuildDataset(std::vector<RawEpisode> episodes,
                                            const SpaceInfo& observation_space,
                                            const SpaceInfo& action_space,
                                            const DatasetReadOptions& options,
                                            std::string_view source, double file_gamma = 0.0);

// The reverse, for writers: per episode the states (T rows), actions and
// rewards (absent when the dataset has none) as arrays; finite data gives
// integral rank-1 arrays.
std::vector<RawEpisode> ToRawEpisodes(const TrajectoryData& data);

// Shortest decimal that reads back as the same double (the CSV writers'
// form), for JSON and messages.
std::string FormatDouble(double v);

}  // namespace crirl::formats

#endif  // CRIRL_CORE_FORMATS_EPISODE_ARRAYS_H_
