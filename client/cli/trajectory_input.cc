#include "client/cli/trajectory_input.h"

#include "absl/strings/str_cat.h"
#include "client/cli/choice_flag.h"
#include "core/base/validate.h"

namespace crirl::cli {

void AddTrajectoryInput(CLI::App* app, TrajectoryInputArgs* args, const std::string& format_flag) {
  app->add_option(format_flag, args->format,
                  "trajectory file format: auto (from the extension; a directory is a Minari "
                  "dataset) | csv | tsv | hdf5 (Minari, D4RL) | minari | d4rl | npz (imitation) | jsonl")
      ->capture_default_str();
  app->add_option("--column", args->columns,
                  "FIELD=NAME: read the file's column/key NAME as crirl's FIELD (episode, t, state, "
                  "action, reward, done), -=NAME drops it (repeatable; csv, tsv, jsonl)");
  app->add_option("--obs-key", args->obs_key,
                  "KEY: read this key of a Dict observation space (HDF5: observations/KEY, e.g. "
                  "observation of Minari's robotics sets)");
  AddChoice(app, "--kind", args->kind, "auto | finite | continuous (auto: from the data)",
            {"auto", "finite", "continuous"});
}

CLI::Option* AddGammaFlag(CLI::App* app, double* gamma) {
  *gamma = 0.0;
  return app->add_option("--gamma", *gamma,
                         "discount factor in (0, 1] (default: the file's gamma, else 0.99)");
}

absl::Status CheckGammaFlag(const CLI::Option* option, double gamma) {
  if (option == nullptr || option->count() == 0) return absl::OkStatus();
  return CheckDiscount(gamma, "--gamma");
}

namespace {

// The reader's format and options for the flags.
absl::StatusOr<std::pair<formats::DatasetFormat, formats::DatasetReadOptions>> ReadOptions(
    const TrajectoryInputArgs& args, int32_t num_states, int32_t num_actions, double gamma) {
  absl::StatusOr<formats::DatasetFormat> format = formats::ParseDatasetFormat(args.format);
  if (!format.ok()) return format.status();
  formats::DatasetReadOptions options;
  options.num_states = num_states;
  options.num_actions = num_actions;
  options.gamma = gamma;
  options.observation_key = args.obs_key;
  options.kind = args.kind == "finite"       ? formats::DataKind::kFinite
                 : args.kind == "continuous" ? formats::DataKind::kContinuous
                                             : formats::DataKind::kAuto;
  for (const std::string& spec : args.columns) {
    absl::StatusOr<std::pair<std::string, std::string>> m = formats::ParseColumnMapping(spec);
    if (!m.ok()) return m.status();
    options.columns.push_back(*m);
  }
  return std::pair{*format, std::move(options)};
}

}  // namespace

absl::StatusOr<formats::TrajectoryData> ReadTrajectoryInput(const std::string& path,
                                                            const TrajectoryInputArgs& args,
                                                            int32_t num_states, int32_t num_actions,
                                                            double gamma, int32_t absorbing_state) {
  auto options = ReadOptions(args, num_states, num_actions, gamma);
  if (!options.ok()) return options.status();
  options->second.absorbing_state = absorbing_state;
  return formats::ReadDataset(path, options->first, options->second);
}

std::unique_ptr<formats::ContinuousCsvStream> OpenTrajectoryStream(
    const std::string& path, const TrajectoryInputArgs& args, int32_t num_states,
    int32_t num_actions, double gamma) {
  auto options = ReadOptions(args, num_states, num_actions, gamma);
  if (!options.ok()) return nullptr;
  return formats::OpenContinuousCsvStream(path, options->first, options->second);
}

std::string TrajectoriesHelp() {
  return "trajectory file: crirl CSV (episode,t,state,action[,reward][,done], or state_0..,"
         "action_0.. for continuous data), TSV, Minari/D4RL HDF5, imitation npz or JSONL "
         "(docs/file-formats.md; format from the extension or --format)";
}

}  // namespace crirl::cli
