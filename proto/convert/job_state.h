// The job states' wire names and the one definition of a finished job, for
// the server's log lines and messages and the client's output alike.
#ifndef CRIRL_PROTO_CONVERT_JOB_STATE_H_
#define CRIRL_PROTO_CONVERT_JOB_STATE_H_

#include <string>

#include "crirl/v1/crirl.pb.h"

namespace crirl::convert {

// "SUCCEEDED" for JOB_STATE_SUCCEEDED; the number for a value this build
// does not know.
std::string JobStateName(v1::JobState state);

// SUCCEEDED, FAILED or CANCELLED: the job will not change any more.
bool IsFinished(v1::JobState state);

}  // namespace crirl::convert

#endif  // CRIRL_PROTO_CONVERT_JOB_STATE_H_
