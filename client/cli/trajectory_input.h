// The trajectory input flags of every command that takes --trajectories
// (solve, upload, run, convert, plot): --format, --column, --kind, read
// through the one reader interface of core/formats/dataset_reader.h.
#ifndef CRIRL_CLIENT_CLI_TRAJECTORY_INPUT_H_
#define CRIRL_CLIENT_CLI_TRAJECTORY_INPUT_H_

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/formats/dataset_reader.h"

namespace crirl::cli {

struct TrajectoryInputArgs {
  std::string format = "auto";       // --format
  std::vector<std::string> columns;  // --column FIELD=NAME (repeatable)
  std::string kind = "auto";         // --kind auto|finite|continuous
  std::string obs_key;               // --obs-key NAME (a Dict observation space's key)
};

// Adds --format, --column, --kind and --obs-key to `app`. `format_flag` names the
// format flag ("--format", or e.g. "--from" where --format means something
// else).
void AddTrajectoryInput(CLI::App* app, TrajectoryInputArgs* args,
                        const std::string& format_flag = "--format");

// Adds --gamma to `app`, storing into `gamma`, whose default 0 means "the
// file's discount (an HDF5 @gamma, a JSONL header's), else the core's 0.99":
// a file's gamma wins unless --gamma is given. Returns the option for
// CheckGammaFlag.
CLI::Option* AddGammaFlag(CLI::App* app, double* gamma);

// InvalidArgument "--gamma: V is outside (0, 1]" when `option` was given a
// value outside (0, 1] (0 included: it would mean "the file's").
absl::Status CheckGammaFlag(const CLI::Option* option, double gamma);

// Reads `path` with the flags. Sizes and gamma as in DatasetReadOptions
// (0 = from the file or inferred).
absl::StatusOr<formats::TrajectoryData> ReadTrajectoryInput(const std::string& path,
                                                            const TrajectoryInputArgs& args,
                                                            int32_t num_states = 0,
                                                            int32_t num_actions = 0,
                                                            double gamma = 0.0,
                                                            int32_t absorbing_state = -1);

// The file of ReadTrajectoryInput(path, args, ...) as a stream of episodes,
// when it is crirl's own continuous CSV (formats::OpenContinuousCsvStream);
// null otherwise (and on every error, which ReadTrajectoryInput reports).
std::unique_ptr<formats::ContinuousCsvStream> OpenTrajectoryStream(
    const std::string& path, const TrajectoryInputArgs& args, int32_t num_states = 0,
    int32_t num_actions = 0, double gamma = 0.0);

// "[--format hdf5|npz|...] description" help text for --trajectories.
std::string TrajectoriesHelp();

}  // namespace crirl::cli

#endif  // CRIRL_CLIENT_CLI_TRAJECTORY_INPUT_H_
