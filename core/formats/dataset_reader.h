// One reader interface for expert demonstrations in the formats the field
// keeps them in (docs/file-formats.md):
//
//   kCsv    crirl's CSV (csv.h, continuous_csv.h), with
//           foreign column names mapped by DatasetReadOptions::columns and
//           tab-separated files (.tsv) accepted;
//   kHdf5   Minari (episode_N groups) and D4RL (flat arrays) HDF5 files
//           (hdf5_dataset.h);
//   kNpz    imitation's saved trajectories (obs, acts, infos, terminal, rews,
//           indices) in a numpy .npz archive (npz_dataset.h);
//   kJsonl  one step or one episode per line (jsonl_dataset.h).
//
// Every reader returns either a FiniteDataset (integer / Discrete states and
// actions) or a ContinuousDataset (real / Box ones) that passed the core's
// validation, so a command never sees a format. Errors are InvalidArgument
// naming the file, the dataset or key, and the index ("d.h5:episode_3/actions[7]:
// ..."), NotFound when the file cannot be opened; a file that is not what its
// extension says gets an InvalidArgument saying so, never a crash.
#ifndef CRIRL_CORE_FORMATS_DATASET_READER_H_
#define CRIRL_CORE_FORMATS_DATASET_READER_H_

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/continuous/continuous_dataset.h"
#include "core/finite/trajectory.h"
#include "core/formats/continuous_csv.h"

namespace crirl::formats {

// kMinari and kD4rl read like kHdf5 (the reader tells the layouts apart)
// and choose what WriteDataset writes: a Minari >= 0.5 dataset directory,
// or D4RL's flat arrays; kHdf5 writes one file in Minari's episode layout.
enum class DatasetFormat { kAuto, kCsv, kTsv, kHdf5, kNpz, kJsonl, kMinari, kD4rl };

// "auto", "csv", "tsv", "hdf5" (also "h5"), "npz", "jsonl" (also "ndjson"),
// "minari", "d4rl". InvalidArgument listing the names otherwise.
absl::StatusOr<DatasetFormat> ParseDatasetFormat(std::string_view name);
std::string_view DatasetFormatName(DatasetFormat format);
// The format a path's extension names: .csv, .tsv, .h5/.hdf5/.hdf,
// .npz, .jsonl/.ndjson/.json; an existing directory is a Minari dataset
// directory. InvalidArgument (naming the path and the --format flag) for
// any other extension.
absl::StatusOr<DatasetFormat> FormatFromPath(const std::string& path);

// Which kind of data a reader should produce. kAuto decides from the file
// (integer / Discrete -> finite, real / Box -> continuous).
enum class DataKind { kAuto, kFinite, kContinuous };

// A read dataset: exactly one of the two core types.
using TrajectoryData = std::variant<FiniteDataset, ContinuousDataset>;

inline bool IsFinite(const TrajectoryData& d) { return std::holds_alternative<FiniteDataset>(d); }

struct DatasetReadOptions {
  // Finite sizes. 0: from the file's attributes (Minari's Discrete spaces,
  // our num_states / num_actions attributes), else inferred as max id + 1.
  // When given and the file also declares a size, the two must agree.
  int32_t num_states = 0;
  int32_t num_actions = 0;
  // The absorbing state the caller adds (--absorbing-state), -1 for none.
  // num_states may then exceed a file's declared Discrete(n) by one when
  // absorbing_state == n: gymnasium's Taxi-v3 (Discrete(500)) read with
  // --num-states 501 --absorbing-state 500 is crirl's 501-state Taxi.
  int32_t absorbing_state = -1;
  // Discount; 0 keeps the file's (an HDF5 `gamma` attribute) or the core's
  // default 0.99.
  double gamma = 0.0;
  DataKind kind = DataKind::kAuto;
  // Column / key renames for CSV, TSV and JSONL: {crirl field, name in the
  // file}, e.g. {"state", "observation"}. The crirl fields are episode, t,
  // state, action, reward, done (continuous CSV: state_<i>, action_<i>; a
  // mapped `state` of a continuous file names the prefix, e.g. state=obs
  // reads obs_0, obs_1, ...). The name "-" as the crirl field drops the
  // file's column ({"-", "Unnamed: 0"}, the index column pandas writes).
  std::vector<std::pair<std::string, std::string>> columns;
  // HDF5: the key of a Dict observation space to read (--obs-key), e.g.
  // "observation" of Minari's robotics sets ({"observation", "achieved_goal",
  // "desired_goal"}). Empty: the observations must be one array.
  std::string observation_key;
};

// Reads one file of one format.
class DatasetReader {
 public:
  virtual ~DatasetReader() = default;
  virtual absl::StatusOr<TrajectoryData> Read(const std::string& path,
                                              const DatasetReadOptions& options) const = 0;
};

// The reader of `format` (not kAuto).
std::unique_ptr<DatasetReader> MakeDatasetReader(DatasetFormat format);

// crirl's own continuous CSV, mapped into memory (read-only) and read
// episode by episode, so that it can be sent while it is parsed.
class ContinuousCsvStream {
 public:
  ~ContinuousCsvStream();
  ContinuousCsvStream(const ContinuousCsvStream&) = delete;
  ContinuousCsvStream& operator=(const ContinuousCsvStream&) = delete;

  formats::ContinuousCsvEpisodes& episodes() { return *episodes_; }
  // The dataset's discount: options.gamma, or the core's default.
  double gamma() const { return gamma_; }
  int64_t size_bytes() const { return static_cast<int64_t>(size_); }

 private:
  friend std::unique_ptr<ContinuousCsvStream> OpenContinuousCsvStream(
      const std::string&, DatasetFormat, const DatasetReadOptions&);
  ContinuousCsvStream() = default;
  void* data_ = nullptr;  // the mapping, or null for an empty file
  size_t size_ = 0;
  double gamma_ = 0.0;
  std::unique_ptr<formats::ContinuousCsvEpisodes> episodes_;
};

// The stream of `path` when ReadDataset(path, format, options) would read it
// as crirl's own continuous CSV as it is (csv format, no column mapping,
// kind auto, no unnamed index column, a valid gamma) and its header parses;
// null otherwise, including on every error, which ReadDataset then reports.
// The episodes and errors of ReadEpisodes are those of ReadDataset.
std::unique_ptr<ContinuousCsvStream> OpenContinuousCsvStream(const std::string& path,
                                                             DatasetFormat format,
                                                             const DatasetReadOptions& options);

// Reads `path` in `format` (kAuto: FormatFromPath). The dataset is validated
// (ValidateDataset / ValidateContinuousDataset); a forced `options.kind` that
// the file cannot provide is InvalidArgument.
absl::StatusOr<TrajectoryData> ReadDataset(const std::string& path,
                                           DatasetFormat format = DatasetFormat::kAuto,
                                           const DatasetReadOptions& options = {});

// Writes `data` to `path` in `format` (kAuto: FormatFromPath): CSV/TSV as
// crirl's CSV, HDF5 in Minari's layout, kMinari as a Minari dataset
// directory (hdf5_dataset.h), kD4rl as D4RL's arrays, npz in imitation's,
// JSONL one episode per line. Reading the file back gives the same dataset bit for bit
// (sizes and gamma kept where the format has room: HDF5 attributes, JSONL
// header line; CSV and npz keep neither).
absl::Status WriteDataset(const TrajectoryData& data, const std::string& path,
                          DatasetFormat format = DatasetFormat::kAuto);

// Parses "field=name" as given to --column. InvalidArgument otherwise.
absl::StatusOr<std::pair<std::string, std::string>> ParseColumnMapping(std::string_view spec);

}  // namespace crirl::formats

#endif  // CRIRL_CORE_FORMATS_DATASET_READER_H_
