// One group of `crirl` subcommands (remote, eval, experiment, data, plot, taxi):
// its Add...Commands(app) function registers them on a CLI::App, which must
// outlive the group; after app.parse(), RunParsed() runs the group's
// subcommand that was parsed and returns its exit code, or nullopt when
// none of them was parsed.
#ifndef CRIRL_CLIENT_CLI_COMMAND_GROUP_H_
#define CRIRL_CLIENT_CLI_COMMAND_GROUP_H_

#include <functional>
#include <memory>
#include <optional>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

namespace crirl::cli {

class CommandGroup {
 public:
  virtual ~CommandGroup() = default;
  // Unless a group overrides it: the `run` of the parsed subcommand among
  // those registered with Runs().
  virtual std::optional<int> RunParsed() {
    for (const auto& [sub, run] : runs_) {
      if (sub->parsed()) return run();
    }
    return std::nullopt;
  }
  // Registers `run` as what RunParsed() does when `sub` was parsed, next to
  // the subcommand's definition; returns `sub`.
  CLI::App* Runs(CLI::App* sub, std::function<int()> run) {
    runs_.emplace_back(sub, std::move(run));
    return sub;
  }

 private:
  std::vector<std::pair<CLI::App*, std::function<int()>>> runs_;
};

// The registrars of the groups that export nothing else, each documented at
// the top of its .cc (eval.h and plot.h declare theirs beside their other
// functions). Each registers its subcommands on `app` (which must outlive
// the group).
std::unique_ptr<CommandGroup> AddDataCommands(CLI::App& app);        // data.cc
std::unique_ptr<CommandGroup> AddExperimentCommands(CLI::App& app);  // experiment.cc
std::unique_ptr<CommandGroup> AddRemoteCommands(CLI::App& app);      // remote.cc
std::unique_ptr<CommandGroup> AddTaxiCommands(CLI::App& app);        // taxi.cc

}  // namespace crirl::cli

#endif  // CRIRL_CLIENT_CLI_COMMAND_GROUP_H_
