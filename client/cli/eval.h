// `crirl eval` (and the `crirl-eval` executable, the same program with
// `eval` implied): judge a reward by forward RL on a built-in environment,
// measured on the environment's TRUE reward (core/eval/evaluate.h).
//
//   crirl eval --env taxi|lqg|car
//              (--table R.csv | --model M.json | --job ID [--server H:P] | --true-reward)
//              [--learner reinforce|gpomdp|value-iteration] [--runs N] [--seed S]
//              [--iterations N] [--episodes N] [--learning-rate A] [--eval-every N]
//              [--expert-eps E] [--sigma2 V] [--random-episodes N] [--trees N]
//              [--timeout SECONDS] --out DIR [--quiet]
//
// Inputs: --table is a reward table CSV (state,a0,a1,...; `crirl solve
// --table`), for taxi; --model a kNN reward model or continuous result JSON
// (`crirl solve --model/--out`), for lqg and car; --job fetches the result
// of a finished job from the server (its table for a finite job, its model
// for a continuous one); --true-reward evaluates the environment's own
// reward (the reference curve).
// Outputs in DIR: curves.csv (iteration, then <metric>_mean,
// <metric>_ci_low, <metric>_ci_high per metric; 95% Student-t over runs),
// summary.json (settings, seeds, references, first/final values with CIs,
// learning speed) and, on stdout, a short table.
// Exit codes as main.cc: 0 ok, 2 usage, 3 invalid input / NOT_FOUND,
// 4 FAILED_PRECONDITION (e.g. an unfinished job), 5 UNAVAILABLE /
// DEADLINE_EXCEEDED, 1 other.
#ifndef CRIRL_CLIENT_CLI_EVAL_H_
#define CRIRL_CLIENT_CLI_EVAL_H_

#include <memory>
#include <string>

#include <CLI/CLI.hpp>

#include "absl/status/status.h"
#include "client/cli/command_group.h"
#include "core/eval/evaluate.h"

namespace crirl::cli {

// Registers the subcommands above on `app` (which must outlive the group).
std::unique_ptr<CommandGroup> AddEvalCommands(CLI::App& app);

// Writes result curves as the curves.csv of the header comment.
absl::Status WriteCurvesCsv(const eval::EvaluationResult& result, const std::string& path);

}  // namespace crirl::cli

#endif  // CRIRL_CLIENT_CLI_EVAL_H_
