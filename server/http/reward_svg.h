// The pictures of a job's result for the web view, drawn by core/figures
// (the code `crirl plot` runs): the recovered reward (a Taxi map for
// Taxi-shaped tables, a state x action heat map for other finite tables, the
// kNN reward surface over a 2-D slice for continuous results) and the
// diagnostics (ECO-Q singular values with the rank cut, Hessian
// eigenvalues).
//
// Bootstrap intervals (issue 25): when the result header carries them, the
// reward picture is where they are drawn (shaded unstable greedy actions on
// the Taxi map, the interval width as a second surface panel); RewardSvg is
// the one place to add them.
#ifndef CRIRL_SERVER_HTTP_REWARD_SVG_H_
#define CRIRL_SERVER_HTTP_REWARD_SVG_H_

#include <string>

#include "absl/status/statusor.h"
#include "core/base/types.h"
#include "crirl/v1/crirl.pb.h"

namespace crirl::http {

struct RewardSvgRequest {
  // Continuous results: the slice's coordinates ("state_<i>" / "action_<i>")
  // and grid cells per side, from the query (?x=&y=&resolution=).
  std::string x = "state_0", y = "action_0";
  int resolution = 60;
  // Continuous results with bootstrap intervals (?width=1): draw the
  // interval's width instead of the reward, as `crirl plot surface
  // --interval-width`.
  bool interval_width = false;
};

// InvalidArgument naming the query parameter ("x: \"state_7\" is not
// state_0..state_1 or action_0..action_0"; "width: ..." for a result
// without bootstrap intervals). A Taxi result with bootstrap intervals has
// the cells whose greedy action they do not settle hatched, as `crirl plot
// taxi --job`.
absl::StatusOr<std::string> RewardSvg(const v1::ResultHeader& header, const Matrix& table,
                                      const RewardSvgRequest& request);

absl::StatusOr<std::string> DiagnosticsSvg(const v1::ResultHeader& header);

}  // namespace crirl::http

#endif  // CRIRL_SERVER_HTTP_REWARD_SVG_H_
