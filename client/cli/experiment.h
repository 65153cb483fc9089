// `crirl experiment <taxi|lqg|car> [--quick] [--runs N] [--seed S] --out DIR`:
// the thesis chapter-5 experiments (core/experiments/experiments.h). Writes into
// DIR, per figure, <id>.csv (series,x,mean,ci_low,ci_high) and <id>.svg;
// per table, <id>.csv; plus report.md (every table, our numbers next to the
// thesis's, the thesis's claim for each figure, the settings) and
// checks.json (the named scalar outcomes the integration test asserts).
// --quick: few runs/iterations (about a minute each on a 2-core machine).
#ifndef CRIRL_CLIENT_CLI_EXPERIMENT_H_
#define CRIRL_CLIENT_CLI_EXPERIMENT_H_

#include <memory>

#include <CLI/CLI.hpp>

#include "client/cli/command_group.h"

namespace crirl::cli {

// Registers the subcommands above on `app` (which must outlive the group).
std::unique_ptr<CommandGroup> AddExperimentCommands(CLI::App& app);

}  // namespace crirl::cli

#endif  // CRIRL_CLIENT_CLI_EXPERIMENT_H_
