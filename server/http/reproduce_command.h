// The `crirl submit` line that queues a job with the same spec (the flags
// of client/cli/spec_flags.cc and `submit`'s --seed / --label): shown on
// the job page so a run can be repeated from a shell. Enum fields print as
// the flag's value (CRITERION_TR_HEU -> --criterion tr-heu), unset fields
// are left to the defaults, numbers in shortest round-trip form, every
// value shell-quoted. A spec with user-given theta cannot be written as
// flags alone: `notes` says which file --theta needs.
#ifndef CRIRL_SERVER_HTTP_REPRODUCE_COMMAND_H_
#define CRIRL_SERVER_HTTP_REPRODUCE_COMMAND_H_

#include <string>
#include <vector>

#include "crirl/v1/crirl.pb.h"

namespace crirl::http {

struct ReproduceCommand {
  std::string line;
  std::vector<std::string> notes;
};

// `server`: the gRPC address for --server ("" = no --server flag).
ReproduceCommand ReproduceCommandOf(const v1::JobSpec& spec, const std::string& server);

// POSIX-shell quoting: the text itself when it is only [A-Za-z0-9_./:=@%+,-],
// else single-quoted with ' written as '\''.
std::string ShellQuote(const std::string& text);

}  // namespace crirl::http

#endif  // CRIRL_SERVER_HTTP_REPRODUCE_COMMAND_H_
