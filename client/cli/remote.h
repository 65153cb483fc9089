// The remote subcommands of `crirl`, talking to a crirl_server through the
// client library (client/lib/client.h):
//
//   upload     --trajectories F [--features F] [--num-states N] [--num-actions N]
//              [--gamma G] [--absorbing-state S] [--horizon H] [--metadata K=V]...
//   submit     --dataset ID [spec flags] [--request-id R]
//   status     --job J
//   watch      --job J [--wait SECONDS]
//   result     --job J [--format json|csv] [--out PATH] [--table PATH]
//   list       [--state S] [--dataset ID] [--page-size N] [--page-token T] [--all]
//   cancel     --job J
//   reward eval --job J --points P.csv [--out PATH]
//   run        upload flags + spec flags [--wait SECONDS] [--out PATH] [--table PATH]
//
// Every one takes --server (default localhost:50051) and --timeout (seconds
// per call, default 30, 0 = none). `--job J` may also be given as the first
// positional argument. Exit codes are those of main.cc's header comment;
// errors from the server print "crirl: error: CODE: message".
#ifndef CRIRL_CLIENT_CLI_REMOTE_H_
#define CRIRL_CLIENT_CLI_REMOTE_H_

#include <memory>

#include <CLI/CLI.hpp>

#include "client/cli/command_group.h"

namespace crirl::cli {

// Registers the subcommands above on `app` (which must outlive the group).
std::unique_ptr<CommandGroup> AddRemoteCommands(CLI::App& app);

}  // namespace crirl::cli

#endif  // CRIRL_CLIENT_CLI_REMOTE_H_
