// The sample clients' one way to give up on a step: a line
// "<program>: <what>: <status>" on stderr and exit code 1.
#ifndef CRIRL_CLIENT_EXAMPLES_FAILURE_H_
#define CRIRL_CLIENT_EXAMPLES_FAILURE_H_

#include <cstdio>

#include "absl/status/status.h"

namespace crirl::examples {

class Failure {
 public:
  explicit constexpr Failure(const char* program) : program_(program) {}

  // Prints the line for `what` (e.g. "upload") and returns 1, for
  // `return Fail("upload", st);` in main.
  int operator()(const char* what, const absl::Status& st) const {
    std::fprintf(stderr, "%s: %s: %s\n", program_, what, st.ToString().c_str());
    return 1;
  }

 private:
  const char* program_;
};

}  // namespace crirl::examples

#endif  // CRIRL_CLIENT_EXAMPLES_FAILURE_H_
