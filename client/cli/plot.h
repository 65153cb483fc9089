// `crirl plot`: SVG pictures of a result.
//
//   plot taxi        (--table R.csv | --job ID) --out F.svg
//        the Taxi reward as 20 heat maps (5 x 5 grid per passenger location
//        x destination), colour max_a R(s, a), arrows / P / D the greedy
//        action argmax_a R(s, a)
//   plot surface     (--model M.json | --job ID) [--x state_0] [--y action_0]
//                    [--trajectories F] [--resolution 60] --out F.svg
//        a continuous reward over a 2-D slice (the other coordinates at the
//        mean of the model's support), the samples overlaid (the model's
//        support, or the given trajectories)
//   plot curves      --curves DIR/curves.csv [--metric return] --out F.svg
//        learning curves of `crirl eval` with their 95% bands
//   plot diagnostics (--result R.json | --job ID) --out F.svg
//        ECO-Q singular values and reward-Hessian eigenvalues
#ifndef CRIRL_CLIENT_CLI_PLOT_H_
#define CRIRL_CLIENT_CLI_PLOT_H_

#include <memory>
#include <string>

#include <CLI/CLI.hpp>

#include "absl/status/status.h"
#include "client/cli/command_group.h"

namespace crirl::cli {

// Registers the subcommands above on `app` (which must outlive the group).
std::unique_ptr<CommandGroup> AddPlotCommands(CLI::App& app);

// The curves of `metric` in an eval curves.csv (iteration,<m>_mean,
// <m>_ci_low,<m>_ci_high,...) as an SVG line plot with bands. InvalidArgument
// naming the file and line for a malformed file or an absent metric.
absl::Status PlotCurvesCsv(const std::string& csv_path, const std::string& metric,
                           const std::string& title, const std::string& svg_path);

}  // namespace crirl::cli

#endif  // CRIRL_CLIENT_CLI_PLOT_H_
