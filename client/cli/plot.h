// `crirl plot`: SVG pictures of a result.
//
// Every subcommand writes --out as --format png | pdf | svg (default: from
// the extension, else svg; core/formats/svg_render.h).
//
//   plot taxi        (--table R.csv | --result R.json | --job ID) --out F.svg
//        the Taxi reward as 20 heat maps (5 x 5 grid per passenger location
//        x destination) on Taxi-v3's map (walls, R/G/Y/B), colour max_a
//        R(s, a) on a scale over the visited pairs, unvisited states hatched,
//        arrows / P / D the greedy action argmax_a R(s, a)
//   plot surface     (--model M.json | --job ID) [--x state_0] [--y action_0]
//                    [--trajectories F [--trajectories-format F]]
//                    [--resolution 60] --out F.svg
//        a continuous reward over a 2-D slice (the other coordinates at the
//        mean of the model's support), round ticks, the samples overlaid
//        as light markers (the model's support, or the given trajectories)
//   plot curves      --curves DIR/curves.csv [--curves DIR2/curves.csv ...]
//                    [--name N ...] [--metric return ...]
//                    [--reference NAME=VALUE ...] [--summary DIR/summary.json]
//                    --out F.svg
//        learning curves of `crirl eval` with their 95% bands, one series
//        per file x metric (or a `crirl experiment` figure CSV's series),
//        reference lines
//   plot diagnostics (--result R.json | --job ID) --out F.svg
//        ECO-Q singular values and reward-Hessian eigenvalues
#ifndef CRIRL_CLIENT_CLI_PLOT_H_
#define CRIRL_CLIENT_CLI_PLOT_H_

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "client/cli/command_group.h"
#include "core/formats/svg_plot.h"

namespace crirl::cli {

// Registers the subcommands above on `app` (which must outlive the group).
std::unique_ptr<CommandGroup> AddPlotCommands(CLI::App& app);

// What `plot curves` draws: each metric of each eval curves.csv, and every
// series of each experiment figure CSV (core/formats/curves_csv.h), as one
// series, named by `names` (one per file; empty: the file's directory),
// and the reference lines.
struct CurvesPlot {
  std::vector<std::string> csv_paths, names, metrics = {"return"};
  std::vector<formats::PlotReference> references;  // identical ones drawn once
  std::string title, x_label, y_label;             // empty: the defaults
};
// The SVG. InvalidArgument naming the file and line for a malformed file or
// an absent metric, naming --name for a count other than the files'.
absl::StatusOr<std::string> CurvesSvg(const CurvesPlot& plot);

// The references among `named` (an eval result's or summary.json's
// "reference") in the units of `metrics`: <who>_<metric> (expert_return for
// return), and optimal_gain for k; labelled with spaces for '_'. Non-finite
// values are left out.
std::vector<formats::PlotReference> ReferencesFor(
    const std::vector<std::pair<std::string, double>>& named, const std::vector<std::string>& metrics);

// The curve of `metric` in one eval curves.csv with `references`, as SVG at
// `svg_path` (what `crirl eval` writes to DIR/curves.svg).
absl::Status PlotCurvesCsv(const std::string& csv_path, const std::string& metric,
                           const std::string& title, const std::string& svg_path,
                           const std::vector<formats::PlotReference>& references = {});

}  // namespace crirl::cli

#endif  // CRIRL_CLIENT_CLI_PLOT_H_
