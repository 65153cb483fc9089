#include "client/cli/plot.h"

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>
#include <vector>

#include <nlohmann/json.hpp>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "client/cli/exit_codes.h"
#include "client/cli/trajectory_input.h"
#include "client/lib/client.h"
#include "core/continuous/knn_reward.h"
#include "core/envs/taxi.h"
#include "core/formats/csv.h"
#include "core/formats/reward_model_json.h"
#include "core/formats/svg_plot.h"
#include "client/cli/remote_flags.h"
#include "core/figures/reward_figures.h"
#include "proto/convert/stored_result.h"

namespace crirl::cli {
namespace {

absl::StatusOr<client::JobResult> FetchResult(const RemoteFlags& remote, const std::string& job) {
  absl::StatusOr<std::unique_ptr<client::Client>> c = Connect(remote);
  if (!c.ok()) return c.status();
  absl::StatusOr<client::JobResult> r = (*c)->GetResult(job);
  if (!r.ok()) {
    const absl::Status st = ExplainTls(r.status(), remote);
    return absl::Status(st.code(), absl::StrCat("--job ", job, ": ", st.message()));
  }
  return r;
}

}  // namespace

absl::Status PlotCurvesCsv(const std::string& csv_path, const std::string& metric, const std::string& title,
                           const std::string& svg_path) {
  std::ifstream in(csv_path);
  if (!in) return absl::NotFoundError(absl::StrCat(csv_path, ": cannot open"));
  std::string line;
  int line_no = 0;
  int mean_col = -1, low_col = -1, high_col = -1;
  io::PlotSeries s;
  s.label = metric;
  std::vector<std::string> metrics;
  while (std::getline(in, line)) {
    ++line_no;
    const std::string text(absl::StripAsciiWhitespace(line));
    if (text.empty() || text[0] == '#') continue;
    std::vector<std::string> fields = absl::StrSplit(text, ',');
    if (mean_col < 0) {
      for (size_t c = 0; c < fields.size(); ++c) {
        if (absl::EndsWith(fields[c], "_mean")) metrics.push_back(fields[c].substr(0, fields[c].size() - 5));
        if (fields[c] == metric + "_mean") mean_col = static_cast<int>(c);
        if (fields[c] == metric + "_ci_low") low_col = static_cast<int>(c);
        if (fields[c] == metric + "_ci_high") high_col = static_cast<int>(c);
      }
      if (fields.empty() || fields[0] != "iteration" || mean_col < 0) {
        return absl::InvalidArgumentError(absl::StrCat(csv_path, ":", line_no, ": no column ", metric,
                                                       "_mean in an eval curves header (metrics: ",
                                                       absl::StrJoin(metrics, ", "), ")"));
      }
      continue;
    }
    double v[4];
    const int cols[4] = {0, mean_col, low_col, high_col};
    for (int k = 0; k < 4; ++k) {
      if (cols[k] < 0) { v[k] = std::nan(""); continue; }
      if (cols[k] >= static_cast<int>(fields.size()) ||
          std::from_chars(fields[cols[k]].data(), fields[cols[k]].data() + fields[cols[k]].size(), v[k]).ec != std::errc() ||
          !std::isfinite(v[k])) {
        return absl::InvalidArgumentError(absl::StrCat(csv_path, ":", line_no, ":", cols[k] + 1, ": not a finite number"));
      }
    }
    s.x.push_back(v[0]);
    s.mean.push_back(v[1]);
    if (low_col >= 0 && high_col >= 0) {
      s.lower.push_back(v[2]);
      s.upper.push_back(v[3]);
    }
  }
  if (s.x.empty()) return absl::InvalidArgumentError(absl::StrCat(csv_path, ": no data rows"));
  io::PlotOptions o;
  o.title = title.empty() ? absl::StrCat("learning curve: ", metric, " (mean, 95% interval)") : title;
  o.x_label = "iteration";
  o.y_label = metric;
  return io::WriteSvgPlot({s}, o, svg_path);
}

struct PlotState final : CommandGroup {
  CLI::App *taxi = nullptr, *surface = nullptr, *curves = nullptr, *diagnostics = nullptr;
  std::string table, model, job, result, curves_csv, trajectories, out, metric = "return", title;
  std::string x = "state_0", y = "action_0";
  RemoteFlags remote;  // --job
  int resolution = 60;
  TrajectoryInputArgs input;

  void AddJob(CLI::App* app) {
    app->add_option("--job", job, "a finished job's id (with --server)");
    AddRemoteFlags(app, &remote, "crirl_server address");
  }

  int RunTaxi() const {
    if (table.empty() == job.empty()) return Fail(absl::InvalidArgumentError("plot taxi: give exactly one of --table, --job"));
    Matrix r;
    if (!table.empty()) {
      absl::StatusOr<Matrix> t = io::ReadStateFeatures(table, taxi::kNumStates);
      if (!t.ok()) return Fail(t.status());
      r = std::move(*t);
    } else {
      absl::StatusOr<client::JobResult> res = FetchResult(remote, job);
      if (!res.ok()) return Fail(res.status());
      r = std::move(res->table);
    }
    absl::StatusOr<std::string> svg =
        figures::TaxiRewardSvg(r, title, table.empty() ? "--job" : "--table");
    if (!svg.ok()) return Fail(svg.status());
    if (absl::Status st = figures::WriteSvgFile(*svg, out); !st.ok()) return Fail(st);
    std::printf("wrote %s\n", out.c_str());
    return 0;
  }

  int RunSurface() const {
    if (model.empty() == job.empty()) return Fail(absl::InvalidArgumentError("plot surface: give exactly one of --model, --job"));
    absl::StatusOr<KnnRewardModel> m = absl::UnknownError("");
    if (!model.empty()) {
      m = io::ReadRewardModelJson(model);
    } else {
      absl::StatusOr<client::JobResult> res = FetchResult(remote, job);
      if (!res.ok()) return Fail(res.status());
      if (!res->header.has_continuous_model()) {
        return Fail(absl::InvalidArgumentError(absl::StrCat("--job ", job, ": a finite job (use plot taxi)")));
      }
      m = convert::ToKnnRewardModel(res->header.continuous_model());
    }
    if (!m.ok()) return Fail(m.status());
    figures::SurfaceRequest request;
    request.x = x;
    request.y = y;
    request.resolution = resolution;
    request.title = title;
    // Samples to overlay: the given trajectories, else the model's support.
    if (!trajectories.empty()) {
      absl::StatusOr<formats::TrajectoryData> data = ReadTrajectoryInput(trajectories, input);
      if (!data.ok()) return Fail(data.status());
      if (formats::IsFinite(*data)) return Fail(absl::InvalidArgumentError("--trajectories: finite data"));
      const auto& c = std::get<ContinuousDataset>(*data);
      const int ds = m->state_dim(), da = m->action_dim();
      if (c.state_dim != ds || c.action_dim != da) {
        return Fail(absl::InvalidArgumentError(absl::StrCat("--trajectories: ", c.state_dim, "+", c.action_dim,
                                                            " dimensions, the model has ", ds, "+", da)));
      }
      request.samples.resize(c.NumSteps(), ds + da);
      request.samples << c.StackedStates(), c.StackedActions();
    }
    absl::StatusOr<std::string> svg = figures::RewardSurfaceSvg(*m, request);
    if (!svg.ok()) return Fail(svg.status());
    if (absl::Status st = figures::WriteSvgFile(*svg, out); !st.ok()) return Fail(st);
    std::printf("wrote %s\n", out.c_str());
    return 0;
  }

  int RunCurves() const {
    if (absl::Status st = PlotCurvesCsv(curves_csv, metric, title, out); !st.ok()) return Fail(st);
    std::printf("wrote %s\n", out.c_str());
    return 0;
  }

  int RunDiagnostics() const {
    if (result.empty() == job.empty()) return Fail(absl::InvalidArgumentError("plot diagnostics: give exactly one of --result, --job"));
    std::vector<double> singular, eigen;
    if (!result.empty()) {
      std::ifstream in(result);
      if (!in) return Fail(absl::NotFoundError(absl::StrCat(result, ": cannot open")));
      nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
      if (j.is_discarded() || !j.contains("summary")) {
        return Fail(absl::InvalidArgumentError(absl::StrCat(result, ": not a crirl result JSON (no \"summary\")")));
      }
      const nlohmann::json& s = j["summary"];
      auto take = [](const nlohmann::json& a, std::vector<double>* out) {
        if (!a.is_array()) return;
        for (const auto& v : a) out->push_back(v.is_number() ? v.get<double>() : std::nan(""));
      };
      if (s.contains("eco_q")) take(s["eco_q"].value("singular_values", nlohmann::json()), &singular);
      if (s.contains("reward_diagnostics")) take(s["reward_diagnostics"].value("hessian_eigenvalues", nlohmann::json()), &eigen);
    } else {
      absl::StatusOr<client::JobResult> res = FetchResult(remote, job);
      if (!res.ok()) return Fail(res.status());
      const v1::Diagnostics& d = res->header.diagnostics();
      singular.assign(d.singular_values().begin(), d.singular_values().end());
      eigen.assign(d.hessian_eigenvalues().begin(), d.hessian_eigenvalues().end());
    }
    // No rank cut: the result JSON does not carry the policy rank's
    // tolerance cut for every solver, and the file stays as before.
    absl::StatusOr<std::string> svg = figures::DiagnosticsSvg(singular, -1, eigen);
    if (!svg.ok()) return Fail(svg.status());
    if (absl::Status st = figures::WriteSvgFile(*svg, out); !st.ok()) return Fail(st);
    std::printf("wrote %s\n", out.c_str());
    return 0;
  }
};

std::unique_ptr<CommandGroup> AddPlotCommands(CLI::App& app) {
  auto state = std::make_unique<PlotState>();
  PlotState& s = *state;
  CLI::App* plot = app.add_subcommand("plot", "SVG pictures: Taxi reward maps, reward surfaces, learning curves, diagnostics");
  plot->require_subcommand(1);
  s.taxi = s.Runs(plot->add_subcommand("taxi", "Taxi reward heat maps with the greedy policy's arrows"),
                  [&s] { return s.RunTaxi(); });
  s.taxi->add_option("--table", s.table, "reward table CSV (state,a0..a5)");
  s.AddJob(s.taxi);
  s.surface = s.Runs(
      plot->add_subcommand("surface", "a continuous reward over a 2-D slice, samples overlaid"),
      [&s] { return s.RunSurface(); });
  s.surface->add_option("--model", s.model, "kNN reward model or continuous result JSON");
  s.AddJob(s.surface);
  s.surface->add_option("--x", s.x, "horizontal coordinate: state_<i> or action_<i>")->capture_default_str();
  s.surface->add_option("--y", s.y, "vertical coordinate")->capture_default_str();
  s.surface->add_option("--trajectories", s.trajectories, "samples to overlay (default: the model's support)");
  AddTrajectoryInput(s.surface, &s.input);
  s.surface->add_option("--resolution", s.resolution, "grid cells per side")->capture_default_str()->check(CLI::Range(4, 400));
  s.curves = s.Runs(plot->add_subcommand("curves", "learning curves of crirl eval (curves.csv)"),
                    [&s] { return s.RunCurves(); });
  s.curves->add_option("--curves", s.curves_csv, "crirl eval's DIR/curves.csv")->required();
  s.curves->add_option("--metric", s.metric, "metric to plot (return, kl, k, success, ...)")->capture_default_str();
  s.diagnostics = s.Runs(
      plot->add_subcommand("diagnostics", "ECO-Q singular values and Hessian eigenvalues of a result"),
      [&s] { return s.RunDiagnostics(); });
  s.diagnostics->add_option("--result", s.result, "result JSON (crirl solve --out or crirl result)");
  s.AddJob(s.diagnostics);
  for (CLI::App* sub : {s.taxi, s.surface, s.curves, s.diagnostics}) {
    sub->add_option("--out", s.out, "SVG file to write")->required();
    sub->add_option("--title", s.title, "figure title");
  }
  return state;
}


}  // namespace crirl::cli
