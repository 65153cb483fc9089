// Data and store management subcommands of `crirl`:
//
//   convert IN OUT [--format F] [--to F] [--column FIELD=NAME]... [--kind K]
//                  [--num-states N] [--num-actions N] [--gamma G]
//        any trajectory format -> any (csv, tsv, hdf5 = Minari layout,
//        npz = imitation layout, jsonl), by OUT's extension or --to
//   datasets list [--json]          every stored dataset (all pages)
//   datasets show ID [--json]
//   datasets delete ID
//   jobs delete ID
//
// The remote ones take --server and --timeout like remote.h's. Tabular
// output starts with a header line; --json prints the wire messages as JSON
// (proto3 JSON mapping).
#ifndef CRIRL_CLIENT_CLI_DATA_H_
#define CRIRL_CLIENT_CLI_DATA_H_

#include <memory>

#include <CLI/CLI.hpp>

#include "client/cli/command_group.h"

namespace crirl::cli {

// Registers the subcommands above on `app` (which must outlive the group).
std::unique_ptr<CommandGroup> AddDataCommands(CLI::App& app);

}  // namespace crirl::cli

#endif  // CRIRL_CLIENT_CLI_DATA_H_
