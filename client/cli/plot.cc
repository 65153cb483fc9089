#include "client/cli/plot.h"

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <optional>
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
  formats::PlotSeries s;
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
  formats::PlotOptions o;
  o.title = title.empty() ? absl::StrCat("learning curve: ", metric, " (mean, 95% interval)") : title;
  o.x_label = "iteration";
  o.y_label = metric;
  return formats::WriteSvgPlot({s}, o, svg_path);
}

struct PlotState final : CommandGroup {
  CLI::App *taxi = nullptr, *surface = nullptr, *curves = nullptr, *diagnostics = nullptr;
  std::string table, model, job, result, curves_csv, trajectories, out, metric = "return", title;
  std::string x = "state_0", y = "action_0";
  RemoteFlags remote;  // --job
  int resolution = 60;
  bool interval_width = false;  // plot surface: the bootstrap interval's width
  TrajectoryInputArgs input;

  void AddJob(CLI::App* app) {
    app->add_option("--job", job, "a finished job's id (with --server)");
    AddRemoteFlags(app, &remote, "crirl_server address");
  }

  int RunTaxi() const {
    if (int(!table.empty()) + int(!job.empty()) + int(!result.empty()) != 1) {
      return Fail(absl::InvalidArgumentError("plot taxi: give exactly one of --table, --job, --result"));
    }
    Matrix r;
    // Bootstrap intervals (issue 25) of the result, in table units (the
    // completion subtracts summary.completion.shift from every entry).
    std::vector<figures::PairInterval> intervals;
    // The pairs the data visit (a result's visited_rewards): they span the
    // colour scale. --table has none; the figure infers them.
    std::vector<std::pair<int32_t, int32_t>> visited;
    if (!table.empty()) {
      // 500 rows (Taxi-v3's Discrete(500)) or 501 (crirl's Taxi).
      absl::StatusOr<Matrix> t = formats::ReadStateFeatures(table);
      if (!t.ok()) return Fail(t.status());
      r = std::move(*t);
    } else if (!result.empty()) {
      std::ifstream in(result);
      if (!in) return Fail(absl::NotFoundError(absl::StrCat(result, ": cannot open")));
      const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
      if (j.is_discarded() || !j.contains("reward_table") || !j["reward_table"].is_array()) {
        return Fail(absl::InvalidArgumentError(absl::StrCat(
            result, ": not a finite crirl result with a \"reward_table\" (solve with --num-states "
                    "and --num-actions)")));
      }
      const nlohmann::json& rows = j["reward_table"];
      r.resize(static_cast<Eigen::Index>(rows.size()),
               rows.empty() || !rows[0].is_array() ? 0 : static_cast<Eigen::Index>(rows[0].size()));
      for (Eigen::Index s = 0; s < r.rows(); ++s) {
        const nlohmann::json& row = rows[static_cast<size_t>(s)];
        for (Eigen::Index a = 0; a < r.cols(); ++a) {
          const nlohmann::json v = row.is_array() && a < static_cast<Eigen::Index>(row.size())
                                       ? row[static_cast<size_t>(a)] : nlohmann::json(nullptr);
          r(s, a) = v.is_number() ? v.get<double>() : std::nan("");
        }
      }
      double shift = 0.0;
      if (j.contains("summary") && j["summary"].contains("completion")) {
        shift = j["summary"]["completion"].value("shift", 0.0);
      }
      if (j.contains("visited_rewards") && j["visited_rewards"].is_array()) {
        for (const nlohmann::json& p : j["visited_rewards"]) {
          if (p.is_object()) visited.push_back({p.value("state", -1), p.value("action", -1)});
        }
      }
      if (j.contains("bootstrap") && j["bootstrap"].contains("pairs")) {
        for (const nlohmann::json& p : j["bootstrap"]["pairs"]) {
          if (!p.value("lower", nlohmann::json()).is_number() ||
              !p.value("upper", nlohmann::json()).is_number()) {
            continue;
          }
          intervals.push_back({p.value("state", -1), p.value("action", -1),
                               p["lower"].get<double>() - shift, p["upper"].get<double>() - shift});
        }
      }
    } else {
      absl::StatusOr<client::JobResult> res = FetchResult(remote, job);
      if (!res.ok()) return Fail(res.status());
      r = std::move(res->table);
      const nlohmann::json summary =
          nlohmann::json::parse(res->header.diagnostics().summary_json(), nullptr, false);
      double shift = 0.0;
      if (!summary.is_discarded() && summary.contains("completion")) {
        shift = summary["completion"].value("shift", 0.0);
      }
      for (const v1::BootstrapInterval& p : res->header.bootstrap().pairs()) {
        intervals.push_back({p.state(), p.action(), p.lower() - shift, p.upper() - shift});
      }
      for (const v1::VisitedReward& v : res->header.visited_rewards()) {
        visited.push_back({v.state(), v.action()});
      }
    }
    const char* what = !table.empty() ? "--table" : !result.empty() ? "--result" : "--job";
    // 500 rows (Taxi-v3's Discrete(500)) get crirl's absorbing row.
    absl::StatusOr<Matrix> full = taxi::FullRewardTable(std::move(r), what);
    if (!full.ok()) return Fail(full.status());
    r = std::move(*full);
    const std::vector<bool> unstable =
        intervals.empty() ? std::vector<bool>() : figures::UnstableGreedy(r, intervals);
    absl::StatusOr<std::string> svg = figures::TaxiRewardSvg(
        r, title, what, unstable,
        visited.empty() ? std::vector<bool>() : figures::VisitedPairFlags(r.rows(), r.cols(), visited));
    if (!svg.ok()) return Fail(svg.status());
    if (absl::Status st = figures::WriteSvgFile(*svg, out); !st.ok()) return Fail(st);
    std::printf("wrote %s\n", out.c_str());
    return 0;
  }

  int RunSurface() const {
    if (model.empty() == job.empty()) return Fail(absl::InvalidArgumentError("plot surface: give exactly one of --model, --job"));
    absl::StatusOr<KnnRewardModel> m = absl::UnknownError("");
    // --interval-width: the support points' bootstrap ends (issue 25).
    std::optional<BootstrapIntervals> bootstrap;
    if (!model.empty()) {
      m = formats::ReadRewardModelJson(model);
      if (interval_width) {
        std::ifstream in(model);
        const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
        if (!j.is_discarded() && j.contains("bootstrap") && j["bootstrap"].contains("support")) {
          const nlohmann::json& support = j["bootstrap"]["support"];
          BootstrapIntervals b;
          b.lower.resize(static_cast<Eigen::Index>(support.size()));
          b.upper.resize(b.lower.size());
          for (size_t i = 0; i < support.size(); ++i) {
            const nlohmann::json lo = support[i].value("lower", nlohmann::json());
            const nlohmann::json hi = support[i].value("upper", nlohmann::json());
            b.lower(static_cast<Eigen::Index>(i)) = lo.is_number() ? lo.get<double>() : std::nan("");
            b.upper(static_cast<Eigen::Index>(i)) = hi.is_number() ? hi.get<double>() : std::nan("");
          }
          bootstrap = std::move(b);
        }
      }
    } else {
      absl::StatusOr<client::JobResult> res = FetchResult(remote, job);
      if (!res.ok()) return Fail(res.status());
      if (!res->header.has_continuous_model()) {
        return Fail(absl::InvalidArgumentError(absl::StrCat("--job ", job, ": a finite job (use plot taxi)")));
      }
      m = convert::ToKnnRewardModel(res->header.continuous_model());
      if (res->header.has_bootstrap()) bootstrap = convert::FromBootstrapProto(res->header.bootstrap());
    }
    if (!m.ok()) return Fail(m.status());
    if (interval_width && !bootstrap.has_value()) {
      return Fail(absl::InvalidArgumentError(absl::StrCat(
          "--interval-width: ", model.empty() ? "--job " + job : model,
          " has no bootstrap intervals (solve with --bootstrap N)")));
    }
    figures::SurfaceRequest request;
    request.x = x;
    request.y = y;
    request.resolution = resolution;
    request.title = title;
    if (bootstrap.has_value()) request.interval_width = &*bootstrap;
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
  s.taxi->add_option("--result", s.result,
                     "finite result JSON (crirl solve --out); with --bootstrap intervals, cells whose "
                     "greedy action they do not settle are hatched");
  s.AddJob(s.taxi);
  s.surface = s.Runs(
      plot->add_subcommand("surface", "a continuous reward over a 2-D slice, samples overlaid"),
      [&s] { return s.RunSurface(); });
  s.surface->add_option("--model", s.model, "kNN reward model or continuous result JSON");
  s.surface->add_flag("--interval-width", s.interval_width,
                      "draw the bootstrap interval's width (upper - lower of the kNN extension of "
                      "the support intervals) instead of the reward; needs a result with --bootstrap");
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
