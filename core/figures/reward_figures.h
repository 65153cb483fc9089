// The pictures of a CR-IRL result, as SVG documents: what `crirl plot`
// writes to a file and what the web view's /api/v1/jobs/ID/*.svg serve.
// Each builds the panels or series from a result's values and renders them
// with core/formats' SVG writers (same input, same bytes).
#ifndef CRIRL_CORE_FIGURES_REWARD_FIGURES_H_
#define CRIRL_CORE_FIGURES_REWARD_FIGURES_H_

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "core/base/types.h"
#include "core/continuous/continuous_crirl.h"
#include "core/continuous/knn_reward.h"
#include "core/steps/bootstrap.h"

namespace crirl::figures {

// True when a num_states x num_actions table is Taxi-shaped (thesis 5.2:
// 500 grid states, optionally the absorbing state 500, 6 actions).
bool IsTaxiShaped(Eigen::Index num_states, Eigen::Index num_actions);

// Twenty 5 x 5 panels (passenger x destination) on Taxi-v3's map (the
// walls of core/envs/taxi.h drawn thick, the R/G/Y/B landmarks lettered in
// their cells): max_a R(s, a) per cell and the greedy action's glyph (none
// where all actions tie). InvalidArgument naming `source` ("--table:
// reward table is 10 x 3, Taxi needs 501 x 6") unless IsTaxiShaped. Empty
// `title` = the default.
// `unstable` (empty, or one flag per state): hatch the cells whose greedy
// action the bootstrap intervals do not settle (UnstableGreedy, issue 25).
// `visited` (empty, or rows x cols flags, s * cols + a; VisitedPairFlags):
// the pairs the data visit. The colour scale spans R over the visited
// pairs only, and a state without one is drawn unvisited (grey,
// back-hatched, named in the legend). Empty: InferVisitedPairs(table).
absl::StatusOr<std::string> TaxiRewardSvg(const Matrix& table, const std::string& title,
                                          const std::string& source,
                                          const std::vector<bool>& unstable = {},
                                          const std::vector<bool>& visited = {});

// rows x cols flags (s * cols + a) set at the given (state, action) pairs
// (a result's "visited_rewards"); pairs off the table are ignored.
std::vector<bool> VisitedPairFlags(Eigen::Index rows, Eigen::Index cols,
                                   const std::vector<std::pair<int32_t, int32_t>>& pairs);

// The visited pairs as far as a completed table shows them (no result at
// hand, e.g. `plot taxi --table`): a row whose actions all tie is
// unvisited (the completion gave each the penalty, thesis 5.2), and with p
// the value most of those rows share, entries equal to p in the other rows
// are taken as unvisited too (the penalty of their unvisited actions). A
// visited pair that happens to equal p is then left off the scale: with
// the default penalty (the minimum over D) that only moves the scale's
// lower end to the next value.
std::vector<bool> InferVisitedPairs(const Matrix& table);

// One visited pair's bootstrap interval (issue 25), in the table's units.
struct PairInterval {
  int32_t state = 0, action = 0;
  double lower = 0, upper = 0;
};
// Per state of `table`, whether its greedy action (the row's argmax) is
// unsettled: another action's interval (its fixed table value when the pair
// has none) reaches the greedy pair's lower end. False for a state none of
// whose pairs has an interval.
std::vector<bool> UnstableGreedy(const Matrix& table, const std::vector<PairInterval>& pairs);

// One panel of num_states rows x num_actions columns (R(s, a) coloured):
// the picture of a finite reward that is not Taxi's. InvalidArgument for
// an empty table or more than `max_cells` cells.
absl::StatusOr<std::string> StateActionRewardSvg(const Matrix& table, const std::string& title,
                                                 int64_t max_cells = 200000);

// The kNN reward over the 2-D slice (x, y) of the joint (state, action)
// vector ("state_<i>" / "action_<i>"), the other coordinates at the support
// mean, on a resolution x resolution grid over the support's range (5 %
// padding), with `samples` (rows of the joint vector; empty = the model's
// support) overlaid. InvalidArgument naming `x_flag` / `y_flag` for an
// unknown or repeated coordinate.
struct SurfaceRequest {
  std::string x = "state_0", y = "action_0";
  std::string x_flag = "--x", y_flag = "--y";
  int resolution = 60;
  std::string title;
  Matrix samples;  // num_samples x (state_dim + action_dim); empty = support
  // Set: draw the width of the bootstrap interval (upper - lower of
  // EvaluateRewardInterval, core/continuous/continuous_crirl.h) instead of
  // the reward (issue 25). Borrowed.
  const BootstrapIntervals* interval_width = nullptr;
};
absl::StatusOr<std::string> RewardSurfaceSvg(const KnnRewardModel& model,
                                             const SurfaceRequest& request);

// The ECO-Q singular values (log10, Alg. 4.1 step 2) with the rank cut
// drawn after the `rank` largest (rank < 0: no cut), and the Hessian
// eigenvalues of the selected reward, stacked in one SVG. InvalidArgument
// when there is neither.
absl::StatusOr<std::string> DiagnosticsSvg(const std::vector<double>& singular_values, int rank,
                                           const std::vector<double>& hessian_eigenvalues);

// Writes `svg` to `path`: NotFound if it cannot be created, Internal if the
// write fails.
absl::Status WriteSvgFile(const std::string& svg, const std::string& path);

}  // namespace crirl::figures

#endif  // CRIRL_CORE_FIGURES_REWARD_FIGURES_H_
