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
#include <optional>

#include <CLI/CLI.hpp>

namespace crirl::cli {

class ExperimentCommands {
 public:
  explicit ExperimentCommands(CLI::App& app);
  ~ExperimentCommands();
  ExperimentCommands(const ExperimentCommands&) = delete;
  ExperimentCommands& operator=(const ExperimentCommands&) = delete;
  std::optional<int> Run();

 private:
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace crirl::cli

#endif  // CRIRL_CLIENT_CLI_EXPERIMENT_H_
