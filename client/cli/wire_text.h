// How the CLI prints wire values: a message as --json output, a timestamp in
// a table. One place, so `crirl status --json` and `crirl datasets show
// --json` print the same shape.
#ifndef CRIRL_CLIENT_CLI_WIRE_TEXT_H_
#define CRIRL_CLIENT_CLI_WIRE_TEXT_H_

#include <string>

#include <google/protobuf/message.h>
#include <google/protobuf/timestamp.pb.h>

namespace crirl::cli {

// The proto3 JSON mapping of `m` (field names as in the .proto, indented),
// without a trailing newline.
std::string MessageJson(const google::protobuf::Message& m);

// RFC 3339, or "-" for an unset timestamp.
std::string TimestampText(const google::protobuf::Timestamp& t);

}  // namespace crirl::cli

#endif  // CRIRL_CLIENT_CLI_WIRE_TEXT_H_
