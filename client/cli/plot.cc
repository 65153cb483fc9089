#include "client/cli/plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "absl/strings/escaping.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_replace.h"
#include "client/cli/exit_codes.h"
#include "client/cli/trajectory_input.h"
#include "client/lib/client.h"
#include "core/continuous/knn_reward.h"
#include "core/envs/taxi.h"
#include "core/formats/csv.h"
#include "core/formats/curves_csv.h"
#include "core/formats/reward_model_json.h"
#include "core/formats/svg_plot.h"
#include "core/formats/svg_render.h"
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

std::vector<formats::PlotReference> ReferencesFor(
    const std::vector<std::pair<std::string, double>>& named, const std::vector<std::string>& metrics) {
  std::vector<formats::PlotReference> out;
  for (const auto& [name, value] : named) {
    if (!std::isfinite(value)) continue;
    for (const std::string& m : metrics) {
      // <who>_<metric> (expert_return ...) is in the metric's units; so is
      // LQG's optimal_gain for the gain k.
      if (absl::EndsWith(name, absl::StrCat("_", m)) || (m == "k" && name == "optimal_gain")) {
        out.push_back({absl::StrReplaceAll(name, {{"_", " "}}), value});
      }
    }
  }
  return out;
}

namespace {

absl::StatusOr<formats::PlotReference> ParseReference(const std::string& text) {
  const size_t eq = text.rfind('=');
  double value = 0;
  if (eq == std::string::npos || eq == 0 ||
      !absl::SimpleAtod(absl::string_view(text).substr(eq + 1), &value) || !std::isfinite(value)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "--reference: \"", absl::CHexEscape(text), "\" is not NAME=VALUE (e.g. expert=-0.6)"));
  }
  return formats::PlotReference{text.substr(0, eq), value};
}

absl::StatusOr<std::vector<formats::PlotReference>> SummaryReferences(
    const std::string& path, const std::vector<std::string>& metrics) {
  std::ifstream in(path);
  if (!in) return absl::NotFoundError(absl::StrCat("--summary: ", path, ": cannot open"));
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded() || !j.is_object() || !j.contains("reference") || !j["reference"].is_object()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "--summary: ", path, ": not a crirl eval summary.json (no \"reference\" object)"));
  }
  std::vector<std::pair<std::string, double>> named;
  std::vector<std::string> names;
  for (const auto& [name, value] : j["reference"].items()) {
    names.push_back(name);
    if (value.is_number()) named.push_back({name, value.get<double>()});  // NaN is written as null
  }
  std::vector<formats::PlotReference> out = ReferencesFor(named, metrics);
  if (out.empty()) {
    return absl::InvalidArgumentError(absl::StrCat("--summary: ", path, " has no reference for ",
                                                   absl::StrJoin(metrics, ", "), " (it has: ",
                                                   absl::StrJoin(names, ", "), ")"));
  }
  return out;
}

}  // namespace

absl::StatusOr<std::string> CurvesSvg(const CurvesPlot& plot) {
  if (plot.csv_paths.empty()) return absl::InvalidArgumentError("--curves: no file");
  if (plot.metrics.empty()) return absl::InvalidArgumentError("--metric: none");
  if (!plot.names.empty() && plot.names.size() != plot.csv_paths.size()) {
    return absl::InvalidArgumentError(absl::StrCat("--name: ", plot.names.size(), " names for ",
                                                   plot.csv_paths.size(), " --curves files"));
  }
  // Legend names of the files: --name, else the directory crirl eval wrote
  // into (DIR/curves.csv), else the file's stem.
  std::vector<std::string> names = plot.names;
  if (names.empty()) {
    for (const std::string& p : plot.csv_paths) {
      const std::filesystem::path path(p);
      const std::string dir = path.parent_path().filename().string();
      names.push_back(dir.empty() || dir == "." ? path.stem().string() : dir);
    }
  }
  std::vector<formats::PlotSeries> series;
  bool any_figure = false, any_eval = false;
  for (size_t f = 0; f < plot.csv_paths.size(); ++f) {
    absl::StatusOr<bool> figure = formats::IsExperimentFigureCsv(plot.csv_paths[f]);
    if (!figure.ok()) return figure.status();
    if (*figure) {
      // A `crirl experiment` figure: its own series (--metric is eval's).
      any_figure = true;
      absl::StatusOr<std::vector<formats::NamedCurve>> curves =
          formats::ReadExperimentFigure(plot.csv_paths[f]);
      if (!curves.ok()) return curves.status();
      for (formats::NamedCurve& c : *curves) {
        formats::PlotSeries s;
        s.label = plot.csv_paths.size() == 1 ? c.name : absl::StrCat(names[f], ": ", c.name);
        s.x = std::move(c.curve.x);
        s.mean = std::move(c.curve.mean);
        s.lower = std::move(c.curve.lower);
        s.upper = std::move(c.curve.upper);
        series.push_back(std::move(s));
      }
      continue;
    }
    any_eval = true;
    for (const std::string& m : plot.metrics) {
      absl::StatusOr<formats::Curve> c = formats::ReadEvalCurve(plot.csv_paths[f], m);
      if (!c.ok()) return c.status();
      formats::PlotSeries s;
      if (plot.csv_paths.size() == 1 && plot.names.empty()) {
        s.label = m;
      } else if (plot.metrics.size() == 1) {
        s.label = names[f];
      } else {
        s.label = absl::StrCat(names[f], ": ", m);
      }
      s.x = std::move(c->x);
      s.mean = std::move(c->mean);
      s.lower = std::move(c->lower);
      s.upper = std::move(c->upper);
      series.push_back(std::move(s));
    }
  }
  formats::PlotOptions o;
  if (!plot.title.empty()) {
    o.title = plot.title;
  } else if (any_figure) {
    o.title = "curves (mean, 95% interval)";
  } else {
    o.title = plot.metrics.size() == 1
                  ? absl::StrCat("learning curve", series.size() > 1 ? "s" : "", ": ",
                                 plot.metrics[0], " (mean, 95% interval)")
                  : "learning curves (mean, 95% interval)";
  }
  o.x_label = !plot.x_label.empty() ? plot.x_label : any_figure ? "x" : "iteration";
  o.y_label = !plot.y_label.empty()                   ? plot.y_label
              : any_figure && !any_eval               ? "mean"
              : plot.metrics.size() == 1              ? plot.metrics[0]
                                                      : absl::StrJoin(plot.metrics, ", ");
  // The same reference from two summaries (two runs of one environment) once.
  for (const formats::PlotReference& r : plot.references) {
    const bool seen = std::any_of(o.references.begin(), o.references.end(), [&](const auto& q) {
      return q.label == r.label && q.value == r.value;
    });
    if (!seen) o.references.push_back(r);
  }
  return formats::RenderSvgPlot(series, o);
}

absl::Status PlotCurvesCsv(const std::string& csv_path, const std::string& metric, const std::string& title,
                           const std::string& svg_path,
                           const std::vector<formats::PlotReference>& references) {
  CurvesPlot plot;
  plot.csv_paths = {csv_path};
  plot.metrics = {metric};
  plot.title = title;
  plot.references = references;
  absl::StatusOr<std::string> svg = CurvesSvg(plot);
  if (!svg.ok()) return svg.status();
  return figures::WriteSvgFile(*svg, svg_path);
}

struct PlotState final : CommandGroup {
  CLI::App *taxi = nullptr, *surface = nullptr, *curves = nullptr, *diagnostics = nullptr;
  std::string table, model, job, result, trajectories, out, title, format, x_label, y_label;
  std::vector<std::string> curves_csv, names, metrics = {"return"}, references, summaries;
  std::string x = "state_0", y = "action_0";
  RemoteFlags remote;  // --job
  int resolution = 60;
  bool interval_width = false;  // plot surface: the bootstrap interval's width
  TrajectoryInputArgs input;

  // Writes the figure to --out as --format (default: the extension's
  // format, else SVG) and says so.
  int Emit(const std::string& svg) const {
    formats::ImageFormat f = formats::ImageFormatForPath(out);
    if (!format.empty()) {
      absl::StatusOr<formats::ImageFormat> parsed = formats::ParseImageFormat(format);
      if (!parsed.ok()) {
        return Fail(absl::InvalidArgumentError(absl::StrCat("--format: ", parsed.status().message())));
      }
      f = *parsed;
    }
    if (absl::Status st = formats::WriteFigure(svg, out, f); !st.ok()) return Fail(st);
    std::printf("wrote %s\n", out.c_str());
    return 0;
  }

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
    return Emit(*svg);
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
    return Emit(*svg);
  }

  int RunCurves() const {
    CurvesPlot plot;
    plot.csv_paths = curves_csv;
    plot.names = names;
    plot.metrics = metrics;
    plot.title = title;
    plot.x_label = x_label;
    plot.y_label = y_label;
    for (const std::string& r : references) {
      absl::StatusOr<formats::PlotReference> parsed = ParseReference(r);
      if (!parsed.ok()) return Fail(parsed.status());
      plot.references.push_back(*parsed);
    }
    for (const std::string& path : summaries) {
      absl::StatusOr<std::vector<formats::PlotReference>> refs = SummaryReferences(path, metrics);
      if (!refs.ok()) return Fail(refs.status());
      plot.references.insert(plot.references.end(), refs->begin(), refs->end());
    }
    absl::StatusOr<std::string> svg = CurvesSvg(plot);
    if (!svg.ok()) return Fail(svg.status());
    return Emit(*svg);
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
    return Emit(*svg);
  }
};

std::unique_ptr<CommandGroup> AddPlotCommands(CLI::App& app) {
  auto state = std::make_unique<PlotState>();
  PlotState& s = *state;
  CLI::App* plot = app.add_subcommand("plot", "Figures (SVG, PNG, PDF): Taxi reward maps, reward surfaces, learning curves, diagnostics");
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
  // --format is the figure's (png, pdf, svg): the trajectories' one is
  // --trajectories-format here.
  AddTrajectoryInput(s.surface, &s.input, "--trajectories-format");
  s.surface->add_option("--resolution", s.resolution, "grid cells per side")->capture_default_str()->check(CLI::Range(4, 400));
  s.curves = s.Runs(plot->add_subcommand("curves", "learning curves of crirl eval (curves.csv) or crirl experiment figures"),
                    [&s] { return s.RunCurves(); });
  s.curves->add_option("--curves", s.curves_csv,
                       "crirl eval's DIR/curves.csv (one series per --metric, named by DIR), or a crirl "
                       "experiment figure's DIR/<id>.csv (its series); repeatable")
      ->required();
  s.curves->add_option("--x-label", s.x_label, "horizontal axis label (default: iteration; x for experiment figures)");
  s.curves->add_option("--y-label", s.y_label, "vertical axis label (default: the metric)");
  s.curves->add_option("--name", s.names, "legend name of each --curves file, in order (default: its directory)");
  s.curves->add_option("--metric", s.metrics,
                       "metric to plot (return, discounted, kl, k, success, ...); repeat for several")
      ->capture_default_str();
  s.curves->add_option("--reference", s.references,
                       "a horizontal reference line NAME=VALUE (e.g. expert=-0.6); repeatable");
  s.curves->add_option("--summary", s.summaries,
                       "crirl eval's DIR/summary.json: draw its references in the metric's units "
                       "(expert/optimal/uniform return; LQG's optimal gain for k); repeatable");
  s.diagnostics = s.Runs(
      plot->add_subcommand("diagnostics", "ECO-Q singular values and Hessian eigenvalues of a result"),
      [&s] { return s.RunDiagnostics(); });
  s.diagnostics->add_option("--result", s.result, "result JSON (crirl solve --out or crirl result)");
  s.AddJob(s.diagnostics);
  for (CLI::App* sub : {s.taxi, s.surface, s.curves, s.diagnostics}) {
    sub->add_option("--out", s.out, "file to write (.svg, .png or .pdf)")->required();
    sub->add_option("--format", s.format,
                    "png | pdf | svg (default: from --out's extension, else svg); PNG at 2x, PDF in vector");
    sub->add_option("--title", s.title, "figure title");
  }
  return state;
}


}  // namespace crirl::cli
