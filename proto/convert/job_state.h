// Job states as text, and which of them are final: the one definition that
// the client (crirl CLI) and the server (handler messages) print.
#ifndef CRIRL_PROTO_CONVERT_JOB_STATE_H_
#define CRIRL_PROTO_CONVERT_JOB_STATE_H_

#include <string>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/string_view.h"
#include "crirl/v1/crirl.pb.h"

namespace crirl::convert {

// SUCCEEDED, FAILED, CANCELLED: the job will not change state again.
inline bool IsFinished(v1::JobState state) {
  return state == v1::JOB_STATE_SUCCEEDED || state == v1::JOB_STATE_FAILED ||
         state == v1::JOB_STATE_CANCELLED;
}

// The enum name without "JOB_STATE_" ("SUCCEEDED"); a value this build does
// not know as its number.
inline std::string StateName(v1::JobState state) {
  std::string name = v1::JobState_Name(state);
  constexpr absl::string_view kPrefix = "JOB_STATE_";
  if (absl::StartsWith(name, kPrefix)) name = name.substr(kPrefix.size());
  return name.empty() ? absl::StrCat(static_cast<int>(state)) : name;
}

}  // namespace crirl::convert

#endif  // CRIRL_PROTO_CONVERT_JOB_STATE_H_
