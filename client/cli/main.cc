// The `crirl` command line: in-process CR-IRL (`solve`, on finite or, by the
// trajectory header, continuous data: solve.h), the expert generators
// (`taxi generate` of taxi.cc; `lqg generate`, `car generate` of continuous.h), local
// evaluation of a continuous reward model (`reward eval-model`,
// continuous.h) and the remote subcommands of remote.cc
// (`upload`, `submit`, `status`, `watch`, `result`, `list`, `cancel`,
// `reward eval`, `run`) that talk to a crirl_server, the forward-RL reward
// evaluator `eval` (eval.h; also built as `crirl-eval`, this program with
// `eval` implied: CRIRL_IMPLIED_SUBCOMMAND) and the thesis experiments
// `experiment` (experiment.cc). Exit codes: the one table of
// client/cli/exit_codes.h (docs/file-formats.md, "Exit codes"); an exception
// that escapes a command is reported there too (FailException), never as an
// abort.
#include <malloc.h>

#include <cstdio>
#include <exception>
#include <filesystem>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "client/cli/solve.h"
#include "client/cli/continuous.h"
#include "client/cli/command_group.h"
#include "client/cli/eval.h"
#include "client/cli/exit_codes.h"
#include "client/cli/plot.h"

namespace {

// After parse: the exit code of the one subcommand that was parsed.
int RunParsed(crirl::cli::CommandGroup& solve, crirl::cli::CommandGroup& taxi,
              crirl::cli::ContinuousCommands& continuous, crirl::cli::CommandGroup& remote,
              crirl::cli::CommandGroup& eval, crirl::cli::CommandGroup& experiment,
              crirl::cli::CommandGroup& data, crirl::cli::CommandGroup& plot) {
  if (std::optional<int> code = solve.RunParsed()) return *code;
  if (std::optional<int> code = continuous.Run()) return *code;
  for (crirl::cli::CommandGroup* group : {&taxi, &remote, &eval, &experiment, &data, &plot}) {
    if (std::optional<int> code = group->RunParsed()) return *code;
  }
  return crirl::cli::kUsageExitCode;
}

}  // namespace

int main(int argc, char** argv) {
  // crirl is a one-shot process: keep freed memory in its heap instead of
  // handing it back to the kernel and faulting it in again. With glibc's
  // defaults, page faults were about a fifth of a whole `crirl solve` (Taxi,
  // 1.81e6 steps: 1.50 -> 1.25 s wall; 1D LQG, 1e6 samples: 4.6 -> 3.4 s,
  // peak RSS 503 -> 575 MiB; docs/benchmarks.md). Results are unchanged. The
  // server keeps the defaults, so its memory goes back after each job.
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  mallopt(M_TOP_PAD, 256 << 20);
#ifndef CRIRL_VERSION
#define CRIRL_VERSION "unknown"
#endif
  if (argc == 2 && std::string(argv[1]) == "--version") {
    std::printf("%s %s\n", std::filesystem::path(argv[0]).filename().c_str(), CRIRL_VERSION);
    return 0;
  }
#ifdef CRIRL_IMPLIED_SUBCOMMAND
  // crirl-eval: `crirl-eval ARGS` is `crirl eval ARGS`.
  std::vector<char*> implied_argv(argv, argv + argc);
  static char implied[] = CRIRL_IMPLIED_SUBCOMMAND;
  implied_argv.insert(implied_argv.begin() + 1, implied);
  argc = static_cast<int>(implied_argv.size());
  argv = implied_argv.data();
#endif
  CLI::App app{"crirl: Compatible Reward Inverse Reinforcement Learning"};
  app.require_subcommand(1);

  const std::unique_ptr<crirl::cli::CommandGroup> solve = crirl::cli::AddSolveCommand(app);

  const std::unique_ptr<crirl::cli::CommandGroup> taxi = crirl::cli::AddTaxiCommands(app);

  const std::unique_ptr<crirl::cli::CommandGroup> remote = crirl::cli::AddRemoteCommands(app);
  // After `remote`: `reward eval-model` joins its `reward` subcommand.
  crirl::cli::ContinuousCommands continuous(app);
  const std::unique_ptr<crirl::cli::CommandGroup> eval = crirl::cli::AddEvalCommands(app);
  const std::unique_ptr<crirl::cli::CommandGroup> experiment = crirl::cli::AddExperimentCommands(app);
  const std::unique_ptr<crirl::cli::CommandGroup> data = crirl::cli::AddDataCommands(app);  // convert, datasets, jobs
  const std::unique_ptr<crirl::cli::CommandGroup> plot = crirl::cli::AddPlotCommands(app);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : crirl::cli::kUsageExitCode;
  }
  try {
    return RunParsed(*solve, *taxi, continuous, *remote, *eval, *experiment, *data, *plot);
  } catch (const std::exception& e) {
    return crirl::cli::FailException(e);
  }
}
