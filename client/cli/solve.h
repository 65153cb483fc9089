// `crirl solve`: CR-IRL in-process on a trajectory file, finite or (by the
// file's header: a column named state_<i> or action_<i>,
// core/formats/continuous_csv.h) continuous.
//
//   solve --trajectories F [input flags] [--gamma G] [spec flags]
//         finite data:     [--features F] [--num-states N] [--num-actions N]
//                          [--absorbing-state S] [--table PATH]
//         continuous data: [--model PATH]
//         [--out PATH] [--quiet]
//
// The spec flags are those of `submit`/`run` (client/cli/spec_flags.h): the
// command builds the same wire JobSpec and resolves it with the server's
// conversion (convert::ToJobOptions), so a flag means the same thing in
// process and on a server. --out writes the result JSON (finite:
// result_json.h; continuous: reward_model_json.h), --model the continuous
// reward model alone, --table the completed reward table CSV. A flag of the
// other domain is an error naming it. Exit codes: client/cli/exit_codes.h;
// a continuous dataset above --max-samples (ResourceExhausted) exits 6.
#ifndef CRIRL_CLIENT_CLI_SOLVE_H_
#define CRIRL_CLIENT_CLI_SOLVE_H_

#include <memory>

#include <CLI/CLI.hpp>

#include "client/cli/command_group.h"

namespace crirl::cli {

// Registers `solve` on `app` (which must outlive the group).
std::unique_ptr<CommandGroup> AddSolveCommand(CLI::App& app);

}  // namespace crirl::cli

#endif  // CRIRL_CLIENT_CLI_SOLVE_H_
