// One group of `crirl` subcommands (remote, eval, experiment, data, plot):
// its Add...Commands(app) function registers them on a CLI::App, which must
// outlive the group; after app.parse(), RunParsed() runs the group's
// subcommand that was parsed and returns its exit code, or nullopt when
// none of them was parsed.
#ifndef CRIRL_CLIENT_CLI_COMMAND_GROUP_H_
#define CRIRL_CLIENT_CLI_COMMAND_GROUP_H_

#include <optional>

namespace crirl::cli {

class CommandGroup {
 public:
  virtual ~CommandGroup() = default;
  virtual std::optional<int> RunParsed() = 0;
};

}  // namespace crirl::cli

#endif  // CRIRL_CLIENT_CLI_COMMAND_GROUP_H_
